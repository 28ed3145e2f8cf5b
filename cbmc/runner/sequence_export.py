"""``cbmc demos sequences``: recorded glass demonstrations -> the sequence data set.

Each episode of the store (``cbmc demos generate --protocol glass``) is resampled at the data
set's rate (``cbmc.learners.sequences.load_sequence``, sample-and-hold: what a controller at
that rate would have read) and cut into its pours: one per drink, from ``LEAD_S`` before the
demonstrator began to tilt until ``SETTLE_S`` after the cup was back upright (the stream in
the air has landed and the scale settled), or until the next drink, or until a fresh glass
is served (``fresh_glass_s``: a pour then starts no earlier than its glass). The scale and
the counted volumes are taken relative to the pour's first sample (a glass tared for each
drink); v_initial is what the container held then. Format: ``cbmc.learners.sequence_set``.
"""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from cbmc.learners.sequence_set import CHANNELS, Pour, write_sequence_set
from cbmc.learners.sequences import SequenceData, load_sequence
from cbmc.robots.containers import container
from cbmc.robots.recording import EpisodeStore

LEAD_S = 0.5
"""A pour starts this long before the tilt begins [s]."""
SETTLE_S = 1.5
"""... and ends this long after the cup is back upright [s]."""
UPRIGHT_RAD = 0.05
"""The cup counts as back upright under this tilt [rad]."""


def episode_pours(seq: SequenceData) -> list[Pour]:
    """The pours of one resampled episode (none if the demonstrator never tilted)."""
    context = seq.context
    starts = [float(s) for s in np.atleast_1d(context.get("drink_starts_s", []))]
    goals = [float(g) for g in np.atleast_1d(context["goals_ml"])]
    cup = container(str(context["container"]))
    swaps = [float(s) for s in np.atleast_1d(context.get("fresh_glass_s", []))]
    s, truth = seq.sensors, seq.truth
    t, tilt = s.time_s, s.tilt_rad
    if s.volume_in_glass_ml is None:
        raise ValueError(f"{seq.path}: episode {seq.episode!r} has no scale (not a glass scene)")
    pours = []
    for k, start in enumerate(starts):
        following = starts[k + 1] - LEAD_S if k + 1 < len(starts) else float(t[-1])
        # a fresh glass served between drinks: the pour before it ends at the swap, the one
        # after starts no earlier (each glass weighed on its own)
        following = min([following] + [s for s in swaps if s > start])
        served = [s for s in swaps if s <= start]
        i0 = int(np.searchsorted(t, max([start - LEAD_S] + served)))
        i_served = int(np.searchsorted(t, served[-1])) if served else 0
        stop = int(np.searchsorted(t, following, side="right"))
        begin = int(np.searchsorted(t, start))
        peak = begin + int(np.argmax(tilt[begin:stop]))
        back = np.flatnonzero(tilt[peak:stop] < UPRIGHT_RAD)
        if back.size:
            stop = min(stop, int(np.searchsorted(t, t[peak + back[0]] + SETTLE_S)) + 1)
        window = slice(i0, stop)
        scale = s.volume_in_glass_ml[window] - s.volume_in_glass_ml[i0]
        poured = truth.poured_ml[window] - truth.poured_ml[i0]
        spilled = truth.spilled_ml[window] - truth.spilled_ml[i0]
        steps = np.column_stack(
            [t[window] - t[i0], tilt[window], s.tilt_rate_rad_s[window], s.wrist_ft[window], scale]
        )
        assert steps.shape[1] == len(CHANNELS)
        per_step_truth = np.column_stack(
            [poured, spilled, truth.in_cup_ml[window], truth.in_flight_ml[window]]
        )
        name = seq.episode if len(starts) == 1 else f"{seq.episode}_drink{k + 1}"
        attrs: dict[str, Any] = {
            "container": cup.name,
            "h_m": cup.height_m,
            "kappa_1_m": 2.0 / cup.diameter_m,
            "v_initial_ml": float(truth.in_cup_ml[i0]),
            "v_desired_ml": goals[k],
            # what earlier drinks left in this glass (since it was served)
            "glass_before_ml": float(truth.poured_ml[i0] - truth.poured_ml[i_served])
            if served
            else float(truth.poured_ml[i0]),
            "drink": k + 1,
            "drinks": len(goals),
            "participant": str(context.get("participant", "")),
            "style": str(context.get("style", "")),
            "episode": seq.episode,
            "fill": float(context["fill"]),
            "seed": int(context["seed"]),
            "poured_ml": float(poured[-1]),
            "spilled_ml": float(spilled[-1]),
            "scale_ml": float(scale[-1]),
        }
        pours.append(Pour(name, attrs, steps, per_step_truth))
    return pours


def export_sequence_set(
    store_path: str | Path, out: str | Path, rate_hz: float = 60.0, progress: bool = True
) -> dict[str, Any]:
    """Write the sequence data set of every episode in the store; returns a summary."""
    store = EpisodeStore(store_path)
    names = store.episodes()
    if not names:
        raise ValueError(f"{store_path}: no episodes")
    skipped: list[str] = []
    first = load_sequence(store, names[0], rate_hz=rate_hz)

    def pours() -> Iterator[Pour]:
        for i, name in enumerate(names):
            seq = first if i == 0 else load_sequence(store, name, rate_hz=rate_hz)
            found = episode_pours(seq)
            if not found:
                skipped.append(name)
            yield from found
            if progress:
                print(f"\r[{i + 1}/{len(names)}] episodes", end="", file=sys.stderr, flush=True)

    attrs = {
        "rate_hz": float(rate_hz),
        "source": Path(store_path).name,
        "density_kg_m3": first.density_kg_m3,
        "made_by": f"cbmc demos sequences {Path(store_path).name} --rate {rate_hz:g}",
        "code_commit": _commit(),
    }
    count = write_sequence_set(out, pours(), attrs)
    if progress:
        print(file=sys.stderr)
    return {"pours": count, "episodes": len(names), "skipped": skipped, "out": str(out)}


def _commit() -> str | None:
    try:
        result = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            check=True,
            cwd=Path(__file__).parent,
        )
    except (OSError, subprocess.CalledProcessError):
        return None
    return result.stdout.strip() or None
