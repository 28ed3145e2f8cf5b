"""Why the PHMM pours too little: its demonstration replayed through the model, and one
sequence of the campaign poured in closed loop with the learner's inner state logged.

For each drink of the demonstration: theta, the volume poured (particles) when the forward
variable first puts >= 0.5 on the tilt-back state, and when the demonstrator began to tilt
back (tilt rate below -1 rad/s). For each drink of the closed-loop sequence (campaign
sequence ``--index``, seed 1, the committed model): theta, how long each state held the
largest weight [s] and the tilt rate it commanded there, the largest tilt, the commanded
tilt rate when the first liquid landed, the volume poured
when the tilt back began, what landed and what spilled, and where the spilled particles
crossed the glass's rim height (sideways, along y, and along x from the glass's axis [m]).
Ground truth (the particles) is read for this diagnosis only, never by the learner.

    python docs/results/phmm/diagnose.py docs/results/phmm/learners/phmm.joblib \
        docs/results/phmm/diagnosis.json --index 0
"""

from __future__ import annotations

import argparse
import json
import math
from typing import Any

import numpy as np

from cbmc.data import drinks_set
from cbmc.learners.base import load_learner
from cbmc.learners.sequence_set import read_sequence_set
from cbmc.learners.tilt_gmr import BACK_RAD_S, COMMAND
from cbmc.motion_frame import load_motion_frame
from cbmc.robots.liquid import ParticleState
from cbmc.robots.scene import SceneConfig
from cbmc.runner.drinks import DRINK, run_drinks
from cbmc.runner.evaluation.drinks import CONTAINER, default_frame, draw_drinks_context

LOG_STEPS = 10  # the probe logs every 10th control cycle
LOG_EVERY_S = 0.01  # ... of 1 ms


def replay(learner: Any) -> list[dict[str, Any]]:
    """The demonstration's drinks through the model: where its tilt-back state is reached."""
    names = set(learner.demonstrations_)
    out = []
    for pour in [p for p in read_sequence_set(drinks_set()).pours if p.name in names]:
        data, theta = learner.encode(pour)
        start = len(pour.channel(COMMAND)) - len(data)
        n = len(learner.features)
        gmr = learner.model_.regressor(theta, range(n), [n])
        back = [gmr.weights(x[:n])[learner.back_state_] for x in data]
        reached = int(np.argmax(np.array(back) >= 0.5))
        poured = pour.channel("poured_ml")[start:]
        demo_back = int(np.flatnonzero(pour.channel(COMMAND)[start:] < BACK_RAD_S)[0])
        out.append(
            {
                "drink": pour.name,
                "theta_n": round(float(theta[0]), 3),
                "poured_when_model_reaches_back_state_ml": round(float(poured[reached]), 1),
                "poured_when_demonstrator_tilts_back_ml": round(float(poured[demo_back]), 1),
                "poured_ml": round(float(pour.attrs["poured_ml"]), 1),
            }
        )
    return out


class _Probe:
    """Per control cycle (evaluation side): what the learner commanded and the particles."""

    def __init__(self, plant: Any, learner: Any) -> None:
        self.plant, self.learner = plant, learner
        self.rows: list[dict[str, Any]] = []
        self.crossing: dict[int, dict[str, np.ndarray]] = {}
        self.spills: dict[int, dict[str, list[float]] | None] = {}
        self._spilled = np.zeros(0, dtype=int)
        self._phase: str | None = None

    def __call__(self, sensors: Any, bounds: Any) -> frozenset[str]:
        phase = bounds.phase if bounds is not None else None
        learner, plant = self.learner, self.plant
        if phase is not None and phase.startswith(DRINK):
            drink = int(phase.removeprefix(DRINK))
            if phase != self._phase:
                n = len(plant.particle_positions())
                self.crossing[drink] = {"r": np.full(n, np.inf), "xy": np.zeros((n, 2))}
            if learner.weights_.size and sensors.step % LOG_STEPS == 0:
                rotation = np.asarray(sensors.cup_rotation)
                self.rows.append(
                    {
                        "drink": drink,
                        "t": sensors.time_s,
                        "state": int(np.argmax(learner.weights_)),
                        "omega": learner._stream.omega_rad_s,
                        "tilt_deg": math.degrees(math.acos(min(1.0, rotation[2, 2]))),
                        "landed_ml": plant.ml(plant.counts().poured),
                    }
                )
                self._crossings(self.crossing[drink])
        if self._phase is not None and self._phase.startswith(DRINK) and phase != self._phase:
            self._close(int(self._phase.removeprefix(DRINK)))
        self._phase = phase
        return frozenset()

    def _close(self, drink: int) -> None:
        """A drink ended: where the particles it spilled crossed the rim's height."""
        spilled = np.flatnonzero(self.plant.classifier.state == ParticleState.SPILLED)
        new, self._spilled = np.setdiff1d(spilled, self._spilled), spilled
        seen = self.crossing[drink]
        new = new[np.isfinite(seen["r"][new])]
        self.spills[drink] = (
            {
                "abs_y_m": _percentiles(np.abs(seen["xy"][new, 1])),
                "x_m": _percentiles(seen["xy"][new, 0]),
            }
            if len(new)
            else None
        )

    def _crossings(self, seen: dict[str, np.ndarray]) -> None:
        """Where each particle in flight came nearest the glass's axis at its rim height."""
        xyz = self.plant.particle_positions()
        _, rim = self.plant.target_pose()
        flying = self.plant.classifier.state == ParticleState.IN_FLIGHT
        near = flying & (np.abs(xyz[:, 2] - rim[2]) < 0.01)
        r = np.hypot(xyz[:, 0] - rim[0], xyz[:, 1] - rim[1])
        closer = near & (r < seen["r"])
        seen["r"][closer] = r[closer]
        seen["xy"][closer] = xyz[closer, :2] - rim[:2]


def _percentiles(values: np.ndarray) -> list[float]:
    """10th, 50th and 90th percentiles, rounded to the millimetre."""
    return [round(float(v), 3) for v in np.percentile(values, [10, 50, 90])]


def closed_loop(learner: Any, index: int) -> dict[str, Any]:
    """Campaign sequence ``index`` (seed 1) with the learner's states logged."""
    fill, cup_xy = draw_drinks_context(1, index)
    config = SceneConfig(
        kind="glass", fill=fill, container=CONTAINER, cup_xy=cup_xy, seed=100_000 + index
    )
    frame = load_motion_frame(str(default_frame())).bind({}, use_defaults=True)
    probes: list[_Probe] = []

    def watchers(plant: Any) -> list[_Probe]:
        probes.append(_Probe(plant, learner))
        return probes

    thetas: list[float] = []
    start = learner._start_regression

    def noting_theta() -> None:
        start()
        thetas.append(float(learner.theta_[0]))

    learner._start_regression = noting_theta
    result = run_drinks(frame, config, learner, watchers=watchers)
    probe = probes[0]
    drinks = []
    for drink, theta in zip(result.drinks, thetas, strict=False):
        rows = [r for r in probe.rows if r["drink"] == drink.index]
        landed0 = rows[0]["landed_ml"]
        back = next((r for r in rows if r["omega"] < BACK_RAD_S), rows[-1])
        onset = next((r for r in rows if r["landed_ml"] > landed0), rows[-1])
        states = {}
        for state in sorted({r["state"] for r in rows}):
            mine = [r for r in rows if r["state"] == state]
            states[str(state)] = {
                "held_s": round(len(mine) * LOG_EVERY_S, 2),
                "mean_omega_rad_s": round(float(np.mean([r["omega"] for r in mine])), 3),
            }
        drinks.append(
            {
                "drink": drink.index,
                "theta_n": round(theta, 3),
                "largest_tilt_deg": round(max(r["tilt_deg"] for r in rows), 1),
                "omega_when_liquid_first_landed_rad_s": round(onset["omega"], 3),
                "states": states,
                "landed_when_tilt_back_began_ml": round(back["landed_ml"] - landed0, 1),
                "poured_ml": round(drink.poured_ml, 1),
                "spilled_ml": round(drink.spilled_ml, 1),
                "ended_by": drink.ended_by,
                "spill_rim_crossing": probe.spills.get(drink.index),
            }
        )
    return {"index": index, "fill": round(fill, 3), "drinks": drinks}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("model")
    parser.add_argument("out")
    parser.add_argument("--index", type=int, default=0)
    args = parser.parse_args()
    learner = load_learner(args.model)
    report = {
        "made_by": f"python docs/results/phmm/diagnose.py {args.model} {args.out} "
        f"--index {args.index}",
        "back_state": learner.back_state_,
        "state_means_at_theta": {
            f"{theta:.2f}": np.round(learner.model_.means(np.array([theta])), 3).tolist()
            for theta in (5.58, 8.25)
        },
        "state_mean_columns": [*learner.features, COMMAND],
        "demonstration_replayed": replay(learner),
        "closed_loop": closed_loop(learner, args.index),
    }
    with open(args.out, "w", encoding="utf-8") as f:
        json.dump(report, f, indent=1)


if __name__ == "__main__":
    main()
