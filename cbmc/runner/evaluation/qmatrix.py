"""Paper 001's experiment (issue 18): large pours into the glass in discrete tilt steps, the
Q-matrix learning online from the scale from trial to trial, against Gaussian-process
regression of the tilt trajectory.

The campaign under ``out``:

1. **Demonstrations** (``demo-<deg>``): seven pours from ``CONTAINER``, one per tilt step of
   ``ACTIONS_DEG``, each by a modelled demonstrator who probes for the onset (tilts slowly
   until the scale sees liquid: ``TiltStepSkill(onset_rad=None)``) and then steps by that
   one size, waiting for the scale after each, until ``DEMO_GOAL_ML`` is in the glass. Their
   fills scatter by +-``DEMO_FILL_JITTER`` about ``DEMO_FILL`` (paper 001 Sec. 14: a user
   cannot refill the bottle alike each time); water.
2. **Models** (``learners/models.joblib``) from them: the states are the amounts in the glass
   before each step of the 2-degree demonstration (one state per 2-degree step, as paper
   001's Tables 1-4); ``qmatrix-7``'s reward matrix averages all seven demonstrations' steps
   (``reward_matrix``), ``qmatrix-2``'s is Approach II from the 2- and 3-degree ones
   (``estimated_reward_matrix``); the onset tilt is a line in the volume through the seven
   demonstrations' onsets; the GP regresses the tilt on the share poured from the 2- and
   3-degree demonstrations (paper 001's GP did best from two).
3. **Series**: per condition ``series`` contexts no demonstration had (fill in
   ``FILL_RANGE``, goal in ``GOAL_RANGE_ML``; the same contexts for every condition), each
   poured ``trials`` times in a row, the Q-matrix carried from trial to trial (its online
   updates are paper 001's learning; each series starts from the demonstrations' matrix).
   ``qmatrix-7-batter``: the water-trained ``qmatrix-7`` on batter (paper 001's soft-drink
   experiment ran a second liquid). ``gp``: one trial per context (it does not learn).
   ``qmatrix-7-fine`` (ours, beyond the paper): ``qmatrix-7`` with up to ``FINE_STEPS``
   last steps finer than 2 degrees, sized by the Q-matrix to pour what is left
   (``TiltStepSkill(fine_steps=...)``). ``gp-onset`` (ours): the GP of the tilt past each
   demonstration's onset, poured from the onset line's tilt for the fill (paper 001's GP
   does not know the fill, and from a less full bottle it never reaches the onset).
   ``qmatrix-7-topup`` (ours): ``qmatrix-7`` ending its pour by a slow tilt watched on the
   scale, back at the goal less the lag learned from the last trial
   (``TiltStepSkill(top_up=True)``).

A trial's error is what the particles put in the glass minus the goal [ml]: those inside it
at the end, at rest or still moving (``PouringPlant.in_target_ml``: a batter's spheres can
still move in the glass when the episode ends, on the scale but not yet counted at rest);
the scale's reading is kept beside it, the learners only see the scale. Resumable: a
ledger line per demonstration and per series.
"""

from __future__ import annotations

import json
import math
import time
import traceback
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from cbmc.errors import CbmcError
from cbmc.learners.base import atomic_path
from cbmc.learners.gp_tilt import GPTiltSkill, GPTiltTrajectory
from cbmc.learners.qmatrix import (
    ACTIONS_DEG,
    QMatrixPolicy,
    estimated_reward_matrix,
    onset_tilt_rad,
    reward_matrix,
)
from cbmc.learners.sequence_set import CHANNELS
from cbmc.learners.tilt_steps import TiltStepSkill
from cbmc.runner.evaluation.campaign import (
    campaign_lock,
    keep_settings,
    read_errors,
    run_resumable,
)
from cbmc.runner.evaluation.report import markdown_table
from cbmc.runner.pour_trial import POUR_PHASE, PourContext, default_frame, run_pour

CONTAINER = "mug"  # 475 ml, 8.2 cm opening: small steps, little spill at 2 degrees
DEMO_FILL, DEMO_FILL_JITTER = 0.88, 0.03
DEMO_GOAL_ML = 320.0
FILL_RANGE = (0.84, 0.92)  # 399-437 ml in the mug
GOAL_RANGE_ML = (250.0, 320.0)
POUR_TIMEOUT_S = 90.0  # pour-stream.yaml's 40 s leave too little room for 20+ steps
CONDITIONS = (
    "qmatrix-7",
    "qmatrix-2",
    "qmatrix-7-batter",
    "gp",
    "qmatrix-7-fine",
    "gp-onset",
    "qmatrix-7-topup",
)
STEP_POLICIES = {
    "qmatrix-7": ("qmatrix-7", None),
    "qmatrix-2": ("qmatrix-2", None),
    "qmatrix-7-batter": ("qmatrix-7", None),
    "qmatrix-7-fine": ("qmatrix-7", "fine"),
    "qmatrix-7-topup": ("qmatrix-7", "topup"),
}
"""The Q-matrix conditions: the reward matrix each starts from, and how its pour ends."""
MODEL_KEYS = ("edges", "qmatrix-7", "qmatrix-2", "onset", "gp", "gp-onset")
FINE_STEPS = 3  # qmatrix-7-fine's finer last steps at most
DEMO_STREAM, EVAL_STREAM = 0x001D, 0x001E
TRACE_EVERY = 6  # a demonstration's trace kept at 10 Hz (of the 60 Hz recording)
DEMO_KEYS = ("fill", "v_initial_ml", "poured_ml", "spilled_ml", "onset_rad")
_TILT, _SCALE = CHANNELS.index("tilt_rad"), CHANNELS.index("scale_ml")


def step_frame(path: str | Path | None = None) -> Any:
    """The single-pour frame (default ``pour-stream.yaml``) with the pour phase's timeout
    raised to ``POUR_TIMEOUT_S``, bound with its defaults."""
    from cbmc.motion_frame import load_motion_frame

    spec = load_motion_frame(path or default_frame())
    if POUR_PHASE not in [p.name for p in spec.phases]:
        raise CbmcError(f"{path}: the frame has no {POUR_PHASE!r} phase to pour in")
    phases = tuple(
        replace(p, end=replace(p.end, timeout=POUR_TIMEOUT_S)) if p.name == POUR_PHASE else p
        for p in spec.phases
    )
    return replace(spec, phases=phases).bind({}, use_defaults=True)


@dataclass(frozen=True)
class StepPourSpec:
    """A demonstration (``action`` set) or a series of trials of one condition."""

    name: str
    condition: str
    contexts: tuple[PourContext, ...]
    action: int | None = None
    models: str = ""
    frame_path: str = ""


def _context(rng: np.random.Generator, fill: float, goal: float, seed: int, liquid: str | None):
    from cbmc.robots.scene import random_cup_xy

    return PourContext(CONTAINER, round(fill, 4), round(goal, 1), random_cup_xy(rng), seed, liquid)


def demo_specs(seed: int, frame: str) -> list[StepPourSpec]:
    """The seven demonstrations, one per step size."""
    specs = []
    for action, deg in enumerate(ACTIONS_DEG):
        rng = np.random.default_rng([seed, action, DEMO_STREAM])
        fill = DEMO_FILL + rng.uniform(-DEMO_FILL_JITTER, DEMO_FILL_JITTER)
        context = _context(rng, fill, DEMO_GOAL_ML, seed * 1000 + action, None)
        specs.append(StepPourSpec(f"demo-{deg}", "demo", (context,), action, "", frame))
    return specs


def series_contexts(seed: int, index: int, trials: int, liquid: str | None) -> tuple:
    """Series ``index``: one fill and goal, a new cup start and scene seed per trial."""
    rng = np.random.default_rng([seed, index, EVAL_STREAM])
    fill, goal = rng.uniform(*FILL_RANGE), rng.uniform(*GOAL_RANGE_ML)
    return tuple(
        _context(rng, fill, goal, seed * 100_000 + index * 100 + t, liquid) for t in range(trials)
    )


def series_specs(
    series: int, trials: int, seed: int, models: str, frame: str
) -> list[StepPourSpec]:
    specs = []
    for condition in CONDITIONS:
        liquid = "batter" if condition.endswith("-batter") else None
        n = 1 if condition.startswith("gp") else trials
        for i in range(series):
            contexts = series_contexts(seed, i, n, liquid)
            specs.append(
                StepPourSpec(f"{condition}_{i:03d}", condition, contexts, None, models, frame)
            )
    return specs


def pour_once(
    frame: Any, context: PourContext, skill: Any, name: str
) -> tuple[dict[str, Any], Any]:
    """One pour: its account (particles, the truth, and the scale, what the robot read) and
    its recording. ``in_glass_ml``: the particles inside the glass at the end, at rest or
    not (a batter's can still move there; ``poured_ml`` counts the resting only); the error
    is its."""
    plants: list[Any] = []

    def keep_plant(plant: Any) -> list[Any]:
        plants.append(plant)
        return []

    result, pour = run_pour(frame, context, skill, name, watchers=keep_plant)
    drink = pour.attrs
    in_glass = plants[0].in_target_ml()
    line = {
        "fill": context.fill,
        "liquid": context.liquid or "water",
        "v_initial_ml": round(drink["v_initial_ml"], 2),
        "v_desired_ml": context.v_desired_ml,
        "poured_ml": round(drink["poured_ml"], 2),
        "spilled_ml": round(drink["spilled_ml"], 2),
        "scale_ml": round(drink["scale_ml"], 2),
        "in_glass_ml": round(in_glass, 2),
        "error_ml": round(in_glass - context.v_desired_ml, 2),
        "ended_by": drink["ended_by"],
        "ok": bool(result.episode.ok and drink["ended_by"] == "converged"),
        "wall_time_s": round(result.episode.wall_time_s, 2),
    }
    if isinstance(skill, TiltStepSkill):
        line["steps"] = [[round(a, 2), int(k), round(p, 2)] for a, k, p in skill.steps]
        line["actions_deg"] = [ACTIONS_DEG[k] for _, k, _ in skill.steps]
        line["fine_steps"] = [
            [round(a, 2), round(f, 4), round(p, 2)] for a, f, p in skill.fine_steps
        ]
        line["top_ups"] = [[round(v, 2) for v in top] for top in skill.top_ups]
    return line, pour


def run_step_spec(spec: StepPourSpec) -> dict[str, Any]:
    """One demonstration or series; {"name", "line"} or {"name", "error"} (never raises)."""
    try:
        import joblib

        frame = step_frame(spec.frame_path or None)
        if spec.action is not None:
            skill = TiltStepSkill(onset_rad=None, fixed_action=spec.action)
            line, pour = pour_once(frame, spec.contexts[0], skill, spec.name)
            trace = pour.steps[::TRACE_EVERY]
            line.update(
                action=spec.action,
                onset_rad=skill.onset_found_rad,
                scale_trace_ml=np.round(trace[:, _SCALE], 2).tolist(),
                tilt_trace_rad=np.round(trace[:, _TILT], 4).tolist(),
            )
            return {"name": spec.name, "line": {"name": spec.name, "condition": "demo", **line}}
        models = joblib.load(spec.models)
        trials = []
        if spec.condition == "gp":
            skill: Any = GPTiltSkill(models["gp"])
        elif spec.condition == "gp-onset":
            skill = GPTiltSkill(models["gp-onset"], onset_rad=models["onset"])
        else:
            matrix, variant = STEP_POLICIES[spec.condition]
            policy = QMatrixPolicy(models[matrix], models["edges"])
            fine = FINE_STEPS if variant == "fine" else 0
            skill = TiltStepSkill(
                policy, onset_rad=models["onset"], fine_steps=fine, top_up=variant == "topup"
            )
        for t, context in enumerate(spec.contexts):
            before = len(skill.policy.updates) if isinstance(skill, TiltStepSkill) else 0
            line, _ = pour_once(frame, context, skill, f"{spec.name}_trial{t + 1}")
            if isinstance(skill, TiltStepSkill):
                line["updates"] = len(skill.policy.updates) - before
            trials.append({"trial": t + 1, **line})
        line = {
            "name": spec.name,
            "condition": spec.condition,
            "series": spec.name,
            "trials": trials,
        }
        return {"name": spec.name, "line": line}
    except Exception:  # one broken series must not take the campaign with it
        return {"name": spec.name, "error": traceback.format_exc()}


def fit_models(demos: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """The states, both reward matrices, the onset line and the GP from the demonstrations."""
    by_deg = {ACTIONS_DEG[d["action"]]: d for d in demos.values()}
    missing = [deg for deg in ACTIONS_DEG if deg not in by_deg]
    if missing:
        raise CbmcError(f"the demonstrations of {missing} degrees did not run: see errors.jsonl")
    two, three = by_deg[2]["steps"], by_deg[3]["steps"]
    if len(two) < 2 or len(three) < 1:
        raise CbmcError("the 2- and 3-degree demonstrations took too few steps to learn from")
    edges = np.array([s[0] for s in two[1:]] + [math.inf])
    steps = [[tuple(s) for s in by_deg[deg]["steps"]] for deg in ACTIONS_DEG]
    onsets = [(by_deg[deg]["v_initial_ml"], by_deg[deg]["onset_rad"]) for deg in ACTIONS_DEG]
    traces = [(by_deg[deg]["scale_trace_ml"], by_deg[deg]["tilt_trace_rad"]) for deg in (2, 3)]
    gp = GPTiltTrajectory().fit(traces)
    gp_onset = GPTiltTrajectory().fit(traces, [by_deg[deg]["onset_rad"] for deg in (2, 3)])
    return {
        "edges": edges,
        "qmatrix-7": reward_matrix(steps, edges),
        "qmatrix-2": estimated_reward_matrix([s[2] for s in two], [s[2] for s in three]),
        "onset": onset_tilt_rad(*zip(*onsets, strict=True)),
        "gp": gp,
        "gp-onset": gp_onset,
    }


def models_report(models: dict[str, Any]) -> dict[str, Any]:
    """The fitted models as JSON: states, both matrices, the onset line, the GP."""
    slope, intercept = models["onset"].coeffs
    return {
        "state_edges_ml": [round(e, 2) for e in models["edges"][:-1]],
        "reward_matrix_7": np.round(models["qmatrix-7"], 2).tolist(),
        "reward_matrix_2": np.round(models["qmatrix-2"], 2).tolist(),
        "onset_line": {"deg_per_ml": math.degrees(slope), "deg_at_0_ml": math.degrees(intercept)},
        "gp": models["gp"].fit_report(),
        "gp-onset": models["gp-onset"].fit_report(),
    }


def _stats(trials: Sequence[dict[str, Any]]) -> dict[str, Any]:
    counted = [t for t in trials if t["ok"]]
    errors = np.array([t["error_ml"] for t in counted], dtype=float)
    out: dict[str, Any] = {"trials": len(counted), "failed": len(trials) - len(counted)}
    if trials:  # what the glass got, failed trials included with what they poured
        out["mean_abs_error_with_failed_ml"] = round(
            float(np.mean([abs(t["error_ml"]) for t in trials])), 2
        )
    if errors.size:
        spilled = np.array([t["spilled_ml"] for t in counted])
        out.update(
            mean_abs_error_ml=round(float(np.mean(np.abs(errors))), 2),
            mean_error_ml=round(float(np.mean(errors)), 2),
            sd_error_ml=round(float(np.std(errors, ddof=1)), 2) if errors.size > 1 else 0.0,
            spilled_trials=int(np.sum(spilled > 0.0)),
            mean_spilled_ml=round(float(np.mean(spilled)), 2),
            mean_abs_scale_error_ml=round(  # what the robot read against the goal
                float(np.mean([abs(t["scale_ml"] - t["v_desired_ml"]) for t in counted])), 2
            ),
            mean_abs_scale_minus_in_glass_ml=round(
                float(np.mean([abs(t["scale_ml"] - t["in_glass_ml"]) for t in counted])), 2
            ),
        )
        if "steps" in counted[0]:
            out["mean_steps"] = round(float(np.mean([len(t["steps"]) for t in counted])), 2)
            out["mean_updates"] = round(float(np.mean([t["updates"] for t in counted])), 2)
    return out


def summarise(lines: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Per condition and trial index (1st, 2nd, ...) the error statistics."""
    out: dict[str, Any] = {}
    for condition in CONDITIONS:
        series = [line for line in lines if line["condition"] == condition]
        n = max((len(s["trials"]) for s in series), default=0)
        out[condition] = {
            f"trial_{t}": _stats([s["trials"][t - 1] for s in series if len(s["trials"]) >= t])
            for t in range(1, n + 1)
        }
        out[condition]["all"] = _stats([t for s in series for t in s["trials"]])
    return out


def qmatrix_markdown(summary: dict[str, Any]) -> str:
    """The table per condition and trial index."""
    header = (
        "condition",
        "trial",
        "trials",
        "failed",
        "mean abs error [ml]",
        "mean error [ml]",
        "SD [ml]",
        "spilled trials",
        "mean spilled [ml]",
        "mean steps",
        "mean updates",
    )
    keys = (
        "mean_abs_error_ml",
        "mean_error_ml",
        "sd_error_ml",
        "spilled_trials",
        "mean_spilled_ml",
        "mean_steps",
        "mean_updates",
    )
    rows = [
        (condition, label.removeprefix("trial_"), s["trials"], s["failed"])
        + tuple(s.get(k) for k in keys)
        for condition, by_trial in summary["by_condition"].items()
        for label, s in by_trial.items()
    ]
    return markdown_table(header, rows)


def evaluate_qmatrix(
    out: str | Path,
    series: int = 4,
    trials: int = 4,
    workers: int = 1,
    executor: str = "process",
    seed: int = 1,
    frame: str | Path | None = None,
    progress: bool = True,
) -> dict[str, Any]:
    """Run (or resume) the campaign under ``out``; write ``summary.json`` and ``qmatrix.md``."""
    import joblib

    if series < 1 or trials < 1 or workers < 1:
        raise CbmcError(f"--episodes ({series}), --tries ({trials}), --workers must be >= 1")
    out = Path(out)
    frame_path = str(frame or default_frame())
    step_frame(frame_path)  # a bad frame fails here, before any pour
    settings = {
        "series": series,
        "trials": trials,
        "seed": seed,
        "frame": frame_path,
        "container": CONTAINER,
    }
    ledger, errors = out / "episodes.jsonl", out / "errors.jsonl"
    with campaign_lock(out):
        keep_settings(out, settings)
        started = time.perf_counter()
        demos = demo_specs(seed, frame_path)
        done = run_resumable(demos, ledger, errors, run_step_spec, workers, executor, progress)
        demo_lines = {s.name: done[s.name] for s in demos if s.name in done}
        path = out / "learners" / "models.joblib"
        if not path.exists() or set(MODEL_KEYS) - set(joblib.load(path)):
            models = fit_models(demo_lines)  # deterministic: a refit keeps what was there
            path.parent.mkdir(parents=True, exist_ok=True)
            with atomic_path(path) as tmp:
                joblib.dump(models, tmp, compress=3)
        models = joblib.load(path)
        specs = series_specs(series, trials, seed, str(path), frame_path)
        done = run_resumable(specs, ledger, errors, run_step_spec, workers, executor, progress)
        lines = [done[s.name] for s in specs if s.name in done]
        by_condition = summarise(lines)
        summary: dict[str, Any] = {
            "made_by": f"cbmc evaluate --learner qmatrix --episodes {series} --tries {trials} "
            f"--seed {seed} --out {out}",
            "settings": settings,
            "demonstrations": {
                name: {k: d[k] for k in DEMO_KEYS} | {"steps": len(d["steps"])}
                for name, d in demo_lines.items()
            },
            "models": models_report(models),
            "series_done": len(lines),
            "series_failed": sorted(
                s.name for s in specs if s.name in read_errors(errors) and s.name not in done
            ),
            "run_wall_time_s": round(time.perf_counter() - started, 1),
            "pours_wall_time_s": round(
                sum(t["wall_time_s"] for line in lines for t in line["trials"]), 1
            ),
            "by_condition": by_condition,
        }

        def error(condition: str, trial: str) -> float | None:
            """Mean |poured - goal| [ml], failed trials included with what they poured."""
            return by_condition[condition].get(trial, {}).get("mean_abs_error_with_failed_ml")

        last = f"trial_{trials}"
        summary["headline"] = {
            "first_trial_mean_abs_error_ml": error("qmatrix-7", "trial_1"),
            "after_updates_mean_abs_error_ml": error("qmatrix-7", last),
            "gp_mean_abs_error_ml": error("gp", "trial_1"),
            "other_liquid_first_trial_mean_abs_error_ml": error("qmatrix-7-batter", "trial_1"),
        }
        summary["headline_ours"] = {
            "fine_first_trial_mean_abs_error_ml": error("qmatrix-7-fine", "trial_1"),
            "fine_after_updates_mean_abs_error_ml": error("qmatrix-7-fine", last),
            "gp_onset_mean_abs_error_ml": error("gp-onset", "trial_1"),
            "topup_first_trial_mean_abs_error_ml": error("qmatrix-7-topup", "trial_1"),
            "topup_after_updates_mean_abs_error_ml": error("qmatrix-7-topup", last),
        }
        summary["headline_note"] = (
            f"qmatrix-7 (seven demonstrations); after updates = its trial {trials} of each "
            "series; other liquid = qmatrix-7 (water-trained) on batter; failed trials count "
            "with what they poured; headline_ours: qmatrix-7 with finer last steps, the GP "
            "past the onset line, qmatrix-7 ending with a top-up on the scale"
        )
        with atomic_path(out / "summary.json") as tmp:
            tmp.write_text(json.dumps(summary, indent=1), encoding="utf-8")
        with atomic_path(out / "qmatrix.md") as tmp:
            tmp.write_text(qmatrix_markdown(summary), encoding="utf-8")
        return summary
