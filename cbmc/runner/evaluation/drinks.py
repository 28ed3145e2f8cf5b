"""``cbmc evaluate --learner phmm`` (or ``hmm-gmr``): paper 004's experiment as a resumable
campaign of four-drink sequences into the glass (``cbmc.runner.drinks``).

The learners are fitted once from the shipped four-drink demonstrations (``data/drinks.h5``,
each drink in a fresh glass): the PHMM (states by BIC) from the best one (a sequence of four
drinks: four pours, four thetas), the classic HMM (5 states) from the best three
(``chosen_demonstrations``), as the paper compares them. Sequence i draws a context no
demonstration had (a fill in ``FILL_RANGE`` of paper 002's cup, a random reachable start),
the same for every learner of the campaign; a last sequence pours from a container no
demonstration used (``UNSEEN``). Every drink's account comes from the particles; the ledger
``episodes.jsonl`` holds one line per finished sequence (resumed as paper 002's campaign is:
``cbmc.runner.evaluation.campaign``).
"""

from __future__ import annotations

import json
import time
import traceback
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cbmc.errors import CbmcError
from cbmc.learners.base import atomic_path
from cbmc.runner.evaluation.campaign import (
    campaign_lock,
    keep_settings,
    read_errors,
    run_resumable,
)
from cbmc.runner.evaluation.report import markdown_table

COMPARED = {
    "phmm": (
        "phmm",
        "phmm-3demos",
        "hmm-gmr",
        "phmm-force-aligned",
        "phmm-force-aligned-3demos",
        "phmm-force-aligned-3demos-7states",
    ),
    "hmm-gmr": ("hmm-gmr",),
}
"""The conditions a campaign runs for ``--learner``: the PHMM from one demonstration, from
three, and the classic HMM on the same contexts; ours beside them: ``phmm-force-aligned``
from one and from three (``OPTIONS``)."""
LEARNER_OF = {
    "phmm": "phmm",
    "phmm-3demos": "phmm",
    "hmm-gmr": "hmm-gmr",
    "phmm-force-aligned": "phmm",
    "phmm-force-aligned-3demos": "phmm",
    "phmm-force-aligned-3demos-7states": "phmm",
}
"""Each condition's learner (``cbmc.learners.registry.STREAMED_LEARNERS``)."""
DEMOS = {
    "phmm": 1,
    "phmm-3demos": 3,
    "hmm-gmr": 3,
    "phmm-force-aligned": 1,
    "phmm-force-aligned-3demos": 3,
    "phmm-force-aligned-3demos-7states": 3,
}
"""How many demonstrations (four-drink sequences) each condition is taught from: paper 004
compares the PHMM from one with the classic HMM from three."""
_FORCE_ALIGNED = {"features": ("force_n",), "align_back": True, "clip_inputs": True}
OPTIONS: dict[str, dict[str, Any]] = {
    "phmm-force-aligned": _FORCE_ALIGNED,
    "phmm-force-aligned-3demos": _FORCE_ALIGNED,
    "phmm-force-aligned-3demos-7states": {**_FORCE_ALIGNED, "n_states": (2, 3, 4, 5, 6, 7)},
}
"""A condition's settings of its learner beside the defaults. ``phmm-force-aligned`` (ours,
beyond the paper; docs/results.md, "Paper 004", says why): the force's magnitude alone as
the perception (the cup's own tilt as a feature keeps the forward variable in the hold, as
the robot's tilt follows the hold's command), EM started with the tilt back as a state of its
own (the state before it then holds instead of tilting back slowly), and the forward
variable's inputs clipped to the states' range (a weight fallen past the demonstrated one
reaches the tilt back). From three demonstrations (``-3demos``: fills of 55, 65 and 90 %)
its thetas span most of the evaluation's fills (60-95 %) instead of extrapolating one's;
``-7states``: BIC chooses among 2-7 states instead of 2-5 (it kept falling at 5; chosen after
a screen on the campaign's sequences 0-7, so docs/results.md gives its result on the others
apart)."""
CONTAINER = "paper002-cup"
UNSEEN = ("similar-cup", 0.8)  # a container no demonstration used, and its fill
FILL_RANGE = (0.6, 0.95)  # of paper 002's cup (817 ml): 490-776 ml, four 100 ml drinks
DRINK_ML = 100.0
_STREAM = 0xD814  # evaluation contexts apart from the demonstrations' random streams


@dataclass(frozen=True)
class DrinksSpec:
    """One sequence of a campaign; everything a worker needs, picklable."""

    learner: str
    index: int
    container: str
    fill: float
    cup_xy: tuple[float, float]
    scene_seed: int
    frame_path: str
    learner_path: str

    @property
    def name(self) -> str:
        return f"{self.learner}_{self.index:04d}"


def default_frame() -> Path:
    from cbmc import motionframes

    return Path(str(motionframes.directory() / "pour-drinks.yaml"))


def sequence_score_ml(pours: Sequence[Any]) -> float:
    """How well one demonstration (a sequence of drinks) did its task [ml]: mean |poured -
    desired| plus mean spilled over its drinks (lower is better)."""
    return float(
        np.mean([abs(p.attrs["poured_ml"] - p.attrs["v_desired_ml"]) for p in pours])
        + np.mean([p.attrs["spilled_ml"] for p in pours])
    )


def chosen_demonstrations(data: Any, count: int, container: str = CONTAINER) -> list[str]:
    """The ``count`` best four-drink demonstrations of ``container`` (``sequence_score_ml``):
    as paper 004 teaches from demonstrations that did the task, the PHMM from one, the
    classic HMM from three."""
    by_episode: dict[str, list[Any]] = {}
    for pour in data.pours:
        if pour.attrs.get("container") == container and int(pour.attrs.get("drinks", 1)) == 4:
            by_episode.setdefault(str(pour.attrs["episode"]), []).append(pour)
    complete = {name: p for name, p in by_episode.items() if len(p) == 4}
    if len(complete) < count:
        raise CbmcError(
            f"{data.path}: {len(complete)} four-drink demonstrations of {container}, {count} needed"
        )
    return sorted(complete, key=lambda name: (sequence_score_ml(complete[name]), name))[:count]


def fit_learner(name: str, sequences: str | Path | None = None) -> Any:
    """The learner of condition ``name`` fitted on its chosen demonstrations (``DEMOS`` of
    them) of the drinks data set (default: the shipped ``data/drinks.h5``)."""
    from cbmc.learners.registry import learner_class
    from cbmc.learners.sequence_set import read_sequence_set

    if sequences is None:
        from cbmc.data import drinks_set

        sequences = drinks_set()
    data = read_sequence_set(sequences)
    chosen = chosen_demonstrations(data, DEMOS[name])
    pours = [p for p in data.pours if p.attrs.get("episode") in chosen]
    learner = learner_class(LEARNER_OF[name])(rate_hz=data.rate_hz, **OPTIONS.get(name, {}))
    return learner.fit(pours)


def draw_drinks_context(seed: int, index: int) -> tuple[float, tuple[float, float]]:
    """Fill (fraction) and cup start (x, y) [m] of sequence ``index``."""
    from cbmc.robots.scene import random_cup_xy

    rng = np.random.default_rng([seed, index, _STREAM])
    return float(rng.uniform(*FILL_RANGE)), random_cup_xy(rng)


def campaign_specs(
    learners: Sequence[str], sequences: int, seed: int, frame: Path, paths: dict[str, Path]
) -> list[DrinksSpec]:
    """``sequences`` drawn contexts on paper 002's cup plus one on the unseen container,
    for each learner (the same contexts for all)."""
    specs = []
    for index in range(sequences + 1):
        fill, cup_xy = draw_drinks_context(seed, index)
        container = CONTAINER
        if index == sequences:
            container, fill = UNSEEN
        for learner in learners:
            specs.append(
                DrinksSpec(
                    learner,
                    index,
                    container,
                    fill,
                    cup_xy,
                    seed * 100_000 + index,
                    str(frame),
                    str(paths[learner]),
                )
            )
    return specs


_LOADED: dict[str, Any] = {}


def run_drinks_spec(spec: DrinksSpec) -> dict[str, Any]:
    """One sequence; {"name", "line"} or {"name", "error": traceback} (never raises)."""
    try:
        from cbmc.learners.base import load_learner
        from cbmc.motion_frame import load_motion_frame
        from cbmc.robots.scene import SceneConfig
        from cbmc.runner.drinks import learner_context, run_drinks

        if spec.learner_path not in _LOADED:
            _LOADED[spec.learner_path] = load_learner(spec.learner_path)
        frame = load_motion_frame(spec.frame_path).bind({}, use_defaults=True)
        config = SceneConfig(
            kind="glass",
            fill=spec.fill,
            container=spec.container,
            cup_xy=spec.cup_xy,
            seed=spec.scene_seed,
        )
        result = run_drinks(frame, config, _LOADED[spec.learner_path])
        line = {
            "name": spec.name,
            "learner": spec.learner,
            "index": spec.index,
            "container": spec.container,
            "fill": spec.fill,
            "volume_ml": learner_context(config)["volume_ml"],
            "cup_start_xy_m": list(spec.cup_xy),
            "unseen_container": spec.container != CONTAINER,
            **result.to_dict(),
        }
        return {"name": spec.name, "line": line}
    except Exception:  # a sequence that breaks must not take the campaign with it
        return {"name": spec.name, "error": traceback.format_exc()}


def drink_rows(lines: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Every drink of every finished sequence: learner, sequence, container, its account
    and its error [ml] against ``DRINK_ML``. A drink counts only if its sequence ran
    cleanly (``ok``: every phase ended, no failed cycle) and the learner ended it (its phase
    converged, not timed out); otherwise it is a failed drink."""
    rows = []
    for line in lines:
        for drink in line["drinks"]:
            rows.append(
                {
                    "learner": line["learner"],
                    "sequence": line["index"],
                    "container": line["container"],
                    "unseen_container": line["unseen_container"],
                    **drink,
                    "ok": line["ok"] and drink.get("ended_by") == "converged",
                    "error_ml": drink["poured_ml"] - DRINK_ML,
                }
            )
    return rows


def _stats(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The drinks that count (``ok``), and beside them the error over every drink, failed
    ones included (what the glass really got)."""
    errors = np.array([r["error_ml"] for r in rows if r["ok"]], dtype=float)
    spilled = np.array([r["spilled_ml"] for r in rows if r["ok"]], dtype=float)
    every = np.array([r["error_ml"] for r in rows], dtype=float)

    def r(v: float) -> float:
        return round(float(v), 2)

    with_failed = r(np.mean(np.abs(every))) if every.size else None
    if not errors.size:
        return {
            "drinks": 0,
            "failed_drinks": len(rows),
            "mean_abs_error_with_failed_ml": with_failed,
        }
    return {
        "mean_abs_error_with_failed_ml": with_failed,
        "drinks": int(errors.size),
        "failed_drinks": len(rows) - int(errors.size),
        "mean_abs_error_ml": r(np.mean(np.abs(errors))),
        "mean_error_ml": r(np.mean(errors)),
        "sd_error_ml": r(np.std(errors, ddof=1)) if errors.size > 1 else 0.0,
        "spilled_drinks": int(np.sum(spilled > 0.0)),
        "mean_spilled_ml": r(np.mean(spilled)),
        "within_5ml": int(np.sum(np.abs(errors) <= 5.0)),
    }


def summarise(lines: Sequence[dict[str, Any]], learners: Sequence[str]) -> dict[str, Any]:
    """Per learner: all drinks on paper 002's cup, per drink index, and the unseen
    container's; the headline for the first learner against the classic HMM."""
    rows = drink_rows(lines)
    out: dict[str, Any] = {"by_learner": {}}
    for learner in learners:
        mine = [r for r in rows if r["learner"] == learner]
        seen = [r for r in mine if not r["unseen_container"]]
        out["by_learner"][learner] = {
            "all": _stats(seen),
            "by_drink": {str(k): _stats([r for r in seen if r["drink"] == k]) for k in range(1, 5)},
            "unseen_container": _stats([r for r in mine if r["unseen_container"]]),
            "sequences": len({r["sequence"] for r in mine}),
        }
    first = out["by_learner"][learners[0]]["all"]
    hmm = out["by_learner"].get("hmm-gmr", {}).get("all", {})
    out["headline"] = {
        "mean_abs_error_ml": first.get("mean_abs_error_ml"),
        "sd_error_ml": first.get("sd_error_ml"),
        "hmm_gmr_mean_abs_error_ml": hmm.get("mean_abs_error_ml"),
        "drinks": first.get("drinks", 0),
        "spilled_drinks": first.get("spilled_drinks"),
    }
    for name in learners[1:]:
        if name in OPTIONS:  # ours, beside the paper's
            stats = out["by_learner"][name]["all"]
            out.setdefault("headline_ours", {})[name] = {
                "mean_abs_error_ml": stats.get("mean_abs_error_ml"),
                "sd_error_ml": stats.get("sd_error_ml"),
                "drinks": stats.get("drinks", 0),
                "failed_drinks": stats.get("failed_drinks"),
                "spilled_drinks": stats.get("spilled_drinks"),
            }
    return out


def drinks_markdown(summary: dict[str, Any]) -> str:
    """The table per drink index (1st-4th) for each learner."""
    header = (
        "learner",
        "drink",
        "drinks",
        "failed",
        "mean abs error [ml]",
        "mean error [ml]",
        "SD [ml]",
        "spilled drinks",
        "mean spilled [ml]",
        "mean abs error, failed included [ml]",
    )
    keys = (
        "mean_abs_error_ml",
        "mean_error_ml",
        "sd_error_ml",
        "spilled_drinks",
        "mean_spilled_ml",
        "mean_abs_error_with_failed_ml",
    )
    rows = [
        (learner, label, stats.get("drinks", 0), stats.get("failed_drinks", 0))
        + tuple(stats.get(k, "-") for k in keys)
        for learner, block in summary["by_learner"].items()
        for label, stats in [
            *block["by_drink"].items(),
            ("all", block["all"]),
            ("unseen container", block["unseen_container"]),
        ]
    ]
    return markdown_table(header, rows)


def evaluate_drinks(
    out: str | Path,
    learner: str,
    sequences: int = 25,
    workers: int = 1,
    executor: str = "process",
    seed: int = 1,
    frame: str | Path | None = None,
    progress: bool = True,
) -> dict[str, Any]:
    """Run (or resume) the drinks campaign under ``out``; write ``summary.json`` and
    ``drinks.md``; returns the summary."""
    from cbmc.learners.base import save_learner

    if learner not in COMPARED:
        raise CbmcError(f"unknown drinks learner {learner!r}; known: {', '.join(COMPARED)}")
    if sequences < 1 or workers < 1:
        raise CbmcError(f"--episodes ({sequences}) and --workers ({workers}) must be >= 1")
    out, frame = Path(out), Path(frame or default_frame())
    learners = COMPARED[learner]
    settings = {"learner": learner, "sequences": sequences, "seed": seed, "frame": str(frame)}
    ledger, errors = out / "episodes.jsonl", out / "errors.jsonl"
    with campaign_lock(out):
        keep_settings(out, settings)
        paths, reports = {}, {}
        for name in learners:
            path = out / "learners" / f"{name}.joblib"
            if not path.exists():
                path.parent.mkdir(parents=True, exist_ok=True)
                save_learner(fit_learner(name), path)
            paths[name] = path
            from cbmc.learners.base import load_learner

            reports[name] = load_learner(path).fit_report()
        specs = campaign_specs(learners, sequences, seed, frame, paths)
        started = time.perf_counter()
        done = run_resumable(specs, ledger, errors, run_drinks_spec, workers, executor, progress)
        lines = [done[s.name] for s in specs if s.name in done]
        summary = {
            "made_by": f"cbmc evaluate --learner {learner} --episodes {sequences} --out {out}",
            "settings": settings,
            "learners": reports,
            "sequences_done": len(lines),
            "sequences_failed": sorted(
                s.name for s in specs if s.name in read_errors(errors) and s.name not in done
            ),
            "run_wall_time_s": round(time.perf_counter() - started, 1),  # this run's
            "sequences_wall_time_s": round(sum(line["wall_time_s"] for line in lines), 1),
            **summarise(lines, learners),
        }
        with atomic_path(out / "summary.json") as tmp:
            tmp.write_text(json.dumps(summary, indent=1), encoding="utf-8")
        with atomic_path(out / "drinks.md") as tmp:
            tmp.write_text(drinks_markdown(summary), encoding="utf-8")
        return summary
