"""Paper 003's evaluation on the turntable: the SVM search with failure refinement against
paper 002's random forest trained on the successes only, on the same tasks.

Per table speed of ``SPEEDS`` (rad/s) ``tasks`` tasks no demonstration had: p and the fill
drawn as the demonstrations drew them (``cbmc.runner.turntable_demos``), on another seed.

- ``svm``: ``cbmc.learners.svm_search.SVMSearch`` fitted on every demonstration (successes
  and failures). First try: Algorithm 1's parameters. After a try the robot judges by its
  sensors (the wrist F/T's volume out of the cup against p, and whether the window cut the
  pour: ``PourOutcome.sensed_penalty_ml``); if it judges a failure it refines by Algorithm
  2 with that penalty and tries again, up to ``tries`` pours (paper 003 stopped after one
  refinement and names repeating it as future work).
- ``svm-recovery`` (ours, beyond the paper): Algorithm 1's first try, then refinements
  that aim at p itself: the second try changes the parameter by the demonstrators' own
  recoveries (``SVMSearch.recover``: the outcome's sensitivity to it, measured between
  their consecutive pours of a task, against the robot's measured error, volume out - p);
  the pour time may grow only as far as the window leaves (``PourOutcome.pour_time_left_s``:
  the robot measured its carry), and a pour the window cut short is first shortened to fit
  it (what was cut is what it poured) and then mended by another parameter; from the third
  try on the robot learns from its own two last tries: if they differ in one parameter and
  neither was cut short, it is set where the line through their errors crosses zero (a
  secant step, kept within the demonstrated range and the window), else the recovery rule
  again.
- ``svm-volume`` (ours, beyond the paper): the failures used for what else they hold, how
  much each pour moved, and each pour chosen when it begins, from the time the window
  leaves then (``volume_tries``). ``SVMSearch.plan_volume``: Algorithm 1's omega (a faster
  one where that cannot reach p in the window), and alpha, t_p, alpha_f aimed at p by a
  Gaussian-process model of the volume out of the cup
  (``cbmc.learners.svm_search.VolumeModel``, fitted on every demonstration the window did
  not cut short), inside the window, no faster than the demonstrators' typical rate where
  that can reach p; after a miss ``recover_volume``: the model shifted by the miss the
  robot measured, aimed again.
- ``rf``: ``RandomForestBounds`` (paper 002's learner: 100 trees, R^2_adj rule) on the
  successful demonstrations, context (p, v, f) -> each parameter; the try pours the centre
  of its bounds. One try (it has no rule for a failure).

Every try is a fresh pour of the same task (the cup refilled, a new scene seed); success is
judged from the particles (``cbmc.runner.turntable.score``). Resumable: a ledger line per
task and learner.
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
from cbmc.learners.tilt_profile import PARAMETERS, TiltProfile
from cbmc.runner.evaluation.campaign import (
    campaign_lock,
    keep_settings,
    read_errors,
    run_resumable,
)
from cbmc.runner.evaluation.report import markdown_table
from cbmc.runner.turntable import (
    CONTEXT,
    SPILL_TOLERANCE_ML,
    TurntableTask,
    default_frame,
    run_turntable_pour,
)
from cbmc.runner.turntable_demos import FILL_RANGE, P_RANGE_ML, demonstration_stats, read_rows

SPEEDS = (0.2, 0.3, 0.4)
"""The table speeds of the evaluation [rad/s] (the demonstrations: 0.15-0.45)."""
LEARNERS = ("svm", "svm-recovery", "rf", "svm-volume")
SEARCHES = ("svm", "svm-recovery", "svm-volume")


class SuccessForest:
    """Paper 002's random forest on the successful demonstrations only: context (p, v, f)
    -> each of the four parameters; a plan is the centre of its bounds."""

    def fit(self, rows: Sequence[dict[str, Any]]) -> SuccessForest:
        from cbmc.learners.random_forest import RandomForestBounds
        from cbmc.learners.table import FeatureTable

        good = [r for r in rows if r["success"]]
        table = FeatureTable(
            CONTEXT,
            PARAMETERS,
            np.array([[r[c] for c in CONTEXT] for r in good], dtype=float),
            np.array([[r[c] for c in PARAMETERS] for r in good], dtype=float),
        )
        self.forest_ = RandomForestBounds().fit(table)
        return self

    def plan(self, context: Sequence[float]) -> np.ndarray:
        bounds = self.forest_.predict_bounds(dict(zip(CONTEXT, context, strict=True)))
        return np.array([0.5 * (bounds[p][0] + bounds[p][1]) for p in PARAMETERS])

    def fit_report(self) -> list[dict[str, Any]]:
        return self.forest_.fit_report()


def fit_planners(table: Path) -> dict[str, Any]:
    """Both learners fitted on the demonstration table."""
    from cbmc.learners.svm_search import SVMSearch

    try:
        rows = read_rows(table)
    except ValueError as exc:
        raise CbmcError(str(exc)) from None
    return {"svm": SVMSearch().fit(rows, CONTEXT, PARAMETERS), "rf": SuccessForest().fit(rows)}


def eval_task(seed: int, speed_index: int, index: int) -> TurntableTask:
    """Task ``index`` at ``SPEEDS[speed_index]``: p and the fill drawn as the
    demonstrations', on the evaluation's own stream."""
    rng = np.random.default_rng([seed, speed_index, index, 17])
    return TurntableTask(
        p_ml=round(float(rng.uniform(*P_RANGE_ML)), 1),
        v_rad_s=SPEEDS[speed_index],
        fill=round(float(rng.uniform(*FILL_RANGE)), 3),
        seed=1_000_000 + seed * 10_000 + speed_index * 1000 + index,
    )


@dataclass(frozen=True)
class TrialSpec:
    """One task for one learner."""

    learner: str
    speed_index: int
    index: int
    task: TurntableTask
    tries: int
    planners: str  # the joblib file of the fitted planners
    frame: str

    @property
    def name(self) -> str:
        return f"{self.learner}-v{self.task.v_rad_s:.2f}-{self.index:03d}"


def run_trial(spec: TrialSpec) -> dict[str, Any]:
    """The tries of one task (see the module): {"name", "line"} or {"name", "error"}."""
    import joblib

    from cbmc.motion_frame import load_motion_frame

    try:
        planner = joblib.load(spec.planners)["svm" if spec.learner in SEARCHES else "rf"]
        frame = load_motion_frame(spec.frame).bind({}, use_defaults=True)
        task = spec.task
        if spec.learner == "svm-volume":
            tries = volume_tries(planner, frame, task, spec.tries)
        else:
            tries = profile_tries(spec, planner, frame)
        line = {
            "name": spec.name,
            "condition": spec.name,
            "learner": spec.learner,
            "speed_rad_s": task.v_rad_s,
            "index": spec.index,
            "p_ml": task.p_ml,
            "fill": task.fill,
            "f_ml": task.f_ml,
            "tries": tries,
            "wall_time_s": round(sum(t["wall_time_s"] for t in tries), 2),
        }
        return {"name": spec.name, "line": line}
    except Exception:  # a task that breaks must not take the campaign with it
        return {"name": spec.name, "error": traceback.format_exc()}


def profile_tries(spec: TrialSpec, planner: Any, frame: Any) -> list[dict[str, Any]]:
    """The tries of ``svm``, ``svm-recovery`` (up to ``spec.tries``) and ``rf`` (one), each
    profile chosen before its pour (see the module)."""
    task, context = spec.task, spec.task.context()
    params = planner.plan(context)
    tries: list[dict[str, Any]] = []
    for k in range(spec.tries if spec.learner in SEARCHES else 1):
        profile = TiltProfile.of(params)
        tried = task.attempt(k)
        outcome = run_turntable_pour(frame, tried, profile)
        sensed = outcome.sensed_penalty_ml(task.p_ml)
        tries.append({**profile.to_dict(), **outcome.to_dict(), "sensed_penalty_ml": sensed})
        if sensed == 0.0 or spec.learner not in SEARCHES:
            break
        state = [*context, *profile.array()]
        if spec.learner == "svm":
            params = planner.refine(state, sensed)
        else:
            # the robot's own two tries, where neither was cut short by the window
            ours = k and not (tries[-2]["cut_short"] or tries[-1]["cut_short"])
            step = secant_step(tries[-2], tries[-1], task.p_ml, planner) if ours else None
            error = outcome.sensed_out_ml - task.p_ml
            left = max(outcome.pour_time_left_s(profile), 0.0)
            if step is not None:  # nor may a secant step outlast the window
                i = PARAMETERS.index("pour_time_s")
                step[i] = min(step[i], max(left, profile.pour_time_s))
                params = step
            else:
                if outcome.cut_short:  # the pour first fits the window, then is mended
                    i = len(CONTEXT) + PARAMETERS.index("pour_time_s")
                    state[i] = min(state[i], left)
                params = planner.recover(state, error, {"pour_time_s": left})
    return tries


def volume_tries(planner: Any, frame: Any, task: TurntableTask, tries: int) -> list[dict[str, Any]]:
    """``svm-volume``'s tries of ``task`` (see the module): each pour's profile chosen when
    the pour begins, from the time the window leaves then, the first by ``plan_volume``,
    the next after a miss by ``recover_volume``. A try's record holds what the robot knew
    when it chose: ``time_left_s``, and the volume model's ``predicted_ml`` and
    ``predicted_sd_ml`` for the profile (a prediction short of p says the window cannot
    hold the pour)."""
    context = task.context()
    done: list[dict[str, Any]] = []
    chosen: list[tuple[dict[str, float], TiltProfile]] = []  # what the robot knew, the profile

    def plan(left_s: float) -> TiltProfile:
        if not done:
            values = planner.plan_volume(context, left_s)
        else:
            last = done[-1]
            state = [*context, *(last[n] for n in PARAMETERS)]
            values = planner.recover_volume(state, last["sensed_out_ml"], last["cut_short"], left_s)
        profile = TiltProfile.of(values)
        mean, sd = planner.volume_.predict_std(np.array([*context, *profile.array()]))
        known = {"time_left_s": left_s, "predicted_ml": float(mean), "predicted_sd_ml": float(sd)}
        chosen.append(({k: round(v, 3) for k, v in known.items()}, profile))
        return profile

    for k in range(tries):
        tried = task.attempt(k)
        outcome = run_turntable_pour(frame, tried, None, plan=plan)
        if len(chosen) != k + 1:
            raise RuntimeError(f"{tried}: the pour phase never began, so nothing was planned")
        known, profile = chosen[k]
        sensed = outcome.sensed_penalty_ml(task.p_ml)
        done.append(
            {**profile.to_dict(), **outcome.to_dict(), "sensed_penalty_ml": sensed, **known}
        )
        if sensed == 0.0:
            break
    return done


def secant_step(
    before: dict[str, Any], last: dict[str, Any], p_ml: float, planner: Any
) -> np.ndarray | None:
    """The next parameters from two tries that differ in one parameter: that parameter
    where the line through their sensed errors (sensed out - p [ml]) crosses zero, within
    the demonstrated range; None if they differ in none or several, or the errors are
    equal."""
    x0 = np.array([before[k] for k in PARAMETERS])
    x1 = np.array([last[k] for k in PARAMETERS])
    moved = np.flatnonzero(np.abs(x1 - x0) > 1e-9)
    e0, e1 = before["sensed_out_ml"] - p_ml, last["sensed_out_ml"] - p_ml
    if len(moved) != 1 or abs(e1 - e0) < 1e-6:
        return None
    j = int(moved[0])
    column = planner.states_[:, len(CONTEXT) + j]
    out = x1.copy()
    out[j] = float(np.clip(x1[j] - e1 * (x1[j] - x0[j]) / (e1 - e0), column.min(), column.max()))
    return out


def _rate(hits: int, n: int) -> float | None:
    return round(hits / n, 4) if n else None


def task_stats(lines: Sequence[dict[str, Any]], tries: int) -> dict[str, Any]:
    """First-try success, success within ``tries`` pours, the pours the robot made, how
    often its sensors misjudged a pour, the first try's mean |penalty| [ml]."""
    first = [bool(line["tries"]) and line["tries"][0]["success"] for line in lines]
    within = [any(t["success"] for t in line["tries"][:tries]) for line in lines]
    made = [len(line["tries"]) for line in lines]
    pours = [t for line in lines for t in line["tries"]]
    misjudged = sum((t["sensed_penalty_ml"] == 0.0) != t["success"] for t in pours)
    penalty = [abs(line["tries"][0]["penalty_ml"]) for line in lines if line["tries"]]
    return {
        "tasks": len(lines),
        "first_try_success_rate": _rate(sum(first), len(lines)),
        "success_rate_within_tries": _rate(sum(within), len(lines)),
        "mean_tries": round(float(np.mean(made)), 3) if made else None,
        "pours": len(pours),
        "pours_misjudged_by_sensors": int(misjudged),
        "max_abs_sensed_minus_out_ml": round(
            max(
                (abs(t["sensed_out_ml"] - t["poured_ml"] - t["spilled_ml"]) for t in pours),
                default=0.0,
            ),
            2,
        ),
        "cut_short_pours": int(sum(t["cut_short"] for t in pours)),
        "spilled_pours": int(sum(t["spilled_ml"] > 0.0 for t in pours)),
        "pours_over_spill_tolerance": int(sum(t["spilled_ml"] > SPILL_TOLERANCE_ML for t in pours)),
        "first_try_mean_abs_penalty_ml": round(float(np.mean(penalty)), 2) if penalty else None,
    }


def summarise(lines: Sequence[dict[str, Any]], tries: int) -> dict[str, Any]:
    out: dict[str, Any] = {"by_learner": {}}
    for learner in LEARNERS:
        mine = [line for line in lines if line["learner"] == learner]
        speeds = sorted({line["speed_rad_s"] for line in mine})
        out["by_learner"][learner] = {
            "all": task_stats(mine, tries),
            "by_speed": {
                f"{v:.2f}": task_stats([x for x in mine if x["speed_rad_s"] == v], tries)
                for v in speeds
            },
        }
    return out


def condition_headline(
    summary: dict[str, Any], lines: Sequence[dict[str, Any]], learner: str, first_try: bool = True
) -> dict[str, Any]:
    """One learner's headline: its first-try success (unless not asked), its success within
    3 tries and its mean tries."""
    block = summary["by_learner"][learner]["all"]
    within = task_stats([line for line in lines if line["learner"] == learner], 3)
    head = {"first_try_success_rate": block["first_try_success_rate"]} if first_try else {}
    return {
        **head,
        "success_rate_within_3_tries": within["success_rate_within_tries"],
        "mean_tries": block["mean_tries"],
    }


def svm_markdown(summary: dict[str, Any]) -> str:
    """The table per table speed for both learners."""
    tries = summary["settings"]["tries"]
    header = (
        "learner",
        "table speed [rad/s]",
        "tasks",
        "first-try success",
        f"success within {tries} tries",
        "mean tries",
        "first try mean abs penalty [ml]",
        "cut short pours",
        "pours misjudged by sensors",
        "pours spilling over 3 ml",
    )
    keys = (
        "tasks",
        "first_try_success_rate",
        "success_rate_within_tries",
        "mean_tries",
        "first_try_mean_abs_penalty_ml",
        "cut_short_pours",
        "pours_misjudged_by_sensors",
        "pours_over_spill_tolerance",
    )
    rows = [
        (learner, label, *(s[k] for k in keys))
        for learner, block in summary["by_learner"].items()
        for label, s in [*block["by_speed"].items(), ("all", block["all"])]
    ]
    return markdown_table(header, rows)


def evaluate_svm(
    out: str | Path,
    tasks: int = 8,
    tries: int = 3,
    workers: int = 1,
    executor: str = "process",
    seed: int = 1,
    table: str | Path | None = None,
    frame: str | Path | None = None,
    progress: bool = True,
) -> dict[str, Any]:
    """Run (or resume) the campaign under ``out``; write ``summary.json`` and ``svm.md``."""
    import joblib

    from cbmc.data import turntable_table

    if tasks < 1 or tries < 1 or workers < 1:
        raise CbmcError(f"--episodes ({tasks}), --tries ({tries}), --workers must be >= 1")
    out = Path(out)
    table, frame = Path(table or turntable_table()), Path(frame or default_frame())
    settings = {
        "tasks_per_speed": tasks,
        "speeds_rad_s": list(SPEEDS),
        "tries": tries,
        "seed": seed,
        "table": str(table),
        "frame": str(frame),
    }
    ledger, errors = out / "episodes.jsonl", out / "errors.jsonl"
    with campaign_lock(out):
        keep_settings(out, settings)
        path = out / "learners" / "planners.joblib"
        if not path.exists():
            planners = fit_planners(table)
            path.parent.mkdir(parents=True, exist_ok=True)
            with atomic_path(path) as tmp:
                joblib.dump(planners, tmp, compress=3)
        planners = joblib.load(path)
        if not planners["svm"].has_volume_model():  # a campaign begun before it
            planners["svm"].fit_volume(read_rows(table))
            with atomic_path(path) as tmp:
                joblib.dump(planners, tmp, compress=3)
        specs = [
            TrialSpec(learner, s, i, eval_task(seed, s, i), tries, str(path), str(frame))
            for s in range(len(SPEEDS))
            for i in range(tasks)
            for learner in LEARNERS
        ]
        started = time.perf_counter()
        done = run_resumable(specs, ledger, errors, run_trial, workers, executor, progress)
        lines = [done[s.name] for s in specs if s.name in done]
        summary: dict[str, Any] = {
            "made_by": f"cbmc evaluate --learner svm --episodes {tasks} --tries {tries} "
            f"--seed {seed} --out {out}",
            "settings": settings,
            "demonstrations": demonstration_stats(read_rows(table)),
            "learners": {name: p.fit_report() for name, p in planners.items()},
            "tasks_done": len(lines),
            "tasks_failed": sorted(
                s.name for s in specs if s.name in read_errors(errors) and s.name not in done
            ),
            "run_wall_time_s": round(time.perf_counter() - started, 1),
            "pours_wall_time_s": round(sum(line["wall_time_s"] for line in lines), 1),
            **summarise(lines, tries),
        }
        rf = summary["by_learner"]["rf"]["all"]
        summary["headline"] = {
            **condition_headline(summary, lines, "svm"),
            "cv_accuracy": round(planners["svm"].svm_.cv_accuracy_, 4),
            "rf_success_rate": rf["first_try_success_rate"],
        }
        summary["headline_volume"] = condition_headline(summary, lines, "svm-volume")
        summary["headline_recovery"] = condition_headline(
            summary, lines, "svm-recovery", first_try=False
        )
        with atomic_path(out / "summary.json") as tmp:
            tmp.write_text(json.dumps(summary, indent=1), encoding="utf-8")
        with atomic_path(out / "svm.md") as tmp:
            tmp.write_text(svm_markdown(summary), encoding="utf-8")
        return summary
