"""Paper 003's demonstrations onto the turntable: successes and failures, each failure with
its penalty and the parameter its demonstrator would change, and their retries.

``turntable_protocol`` draws the tasks: p uniform in ``P_RANGE_ML``, the table's speed in
``V_RANGE_RAD_S``, the fill of paper 002's cup in ``FILL_RANGE``, the participant in turn.
``run_demo_task`` lets the participant (``cbmc.robots.profile_demonstrator``) pour it
through the robot (``cbmc.runner.turntable.run_turntable_pour``) and, after a failure, name
a parameter and try again, up to ``ATTEMPTS`` pours per task; every pour is kept as it went.
``generate_turntable`` runs a protocol resumably (a JSON-lines ledger beside the table) and
writes the feature table: a CSV row per pour (``COLUMNS``), like ``data/demos.csv``.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cbmc.learners.tilt_profile import PARAMETERS, TiltProfile
from cbmc.robots.containers import container
from cbmc.robots.level_surface import LevelSurface
from cbmc.robots.profile_demonstrator import PROFILE_PARTICIPANTS, ProfileDemonstrator
from cbmc.runner.turntable import (
    CONTEXT,
    SPILL_TOLERANCE_ML,
    TurntableTask,
    default_frame,
    run_turntable_pour,
)

P_RANGE_ML = (80.0, 250.0)
V_RANGE_RAD_S = (0.15, 0.45)
FILL_RANGE = (0.5, 0.95)
ATTEMPTS = 3
"""Pours per task at most: the first try and two retries after failures."""
COLUMNS = (
    "name",
    "participant",
    "task",
    "attempt",
    *CONTEXT,
    "fill",
    *PARAMETERS,
    "success",
    "penalty_ml",
    "poured_ml",
    "spilled_ml",
    "sensed_out_ml",
    "cut_short",
    "changed",
    "seed",
)
"""The feature table's columns: ``changed`` is the parameter the demonstrator named after a
failed pour (empty after a success)."""


@dataclass(frozen=True)
class DemoTask:
    """One task of the protocol for one participant."""

    name: str
    participant: int
    task: TurntableTask


def draw_task(seed: int, index: int, stream: int) -> TurntableTask:
    """Task ``index`` of a series (``stream`` keeps demonstrations and evaluation apart)."""
    rng = np.random.default_rng([seed, index, stream])
    return TurntableTask(
        p_ml=round(float(rng.uniform(*P_RANGE_ML)), 1),
        v_rad_s=round(float(rng.uniform(*V_RANGE_RAD_S)), 3),
        fill=round(float(rng.uniform(*FILL_RANGE)), 3),
        seed=seed * 100_000 + index,
    )


def turntable_protocol(tasks: int = 60, seed: int = 0) -> list[DemoTask]:
    """``tasks`` tasks, the participants in turn."""
    return [
        DemoTask(f"t{i:03d}", i % len(PROFILE_PARTICIPANTS), draw_task(seed, i, stream=3))
        for i in range(tasks)
    ]


def run_demo_task(spec: DemoTask) -> dict[str, Any]:
    """The participant's pours of one task (see the module): {"name", "line"} for the
    ledger, the line holding one row per pour."""
    from cbmc.motion_frame import load_motion_frame

    frame = load_motion_frame(default_frame()).bind({}, use_defaults=True)
    task = spec.task
    cup = container(task.container)
    who = ProfileDemonstrator(
        PROFILE_PARTICIPANTS[spec.participant],
        LevelSurface.of(cup.profile()),
        np.random.default_rng([task.seed, 0x7A3]),
    )
    choice = who.choose(task.p_ml, task.v_rad_s, task.f_ml, task.window_s)
    rows: list[dict[str, Any]] = []
    for attempt in range(ATTEMPTS):
        profile = TiltProfile.of(choice.values())
        tried = task.attempt(attempt)
        outcome = run_turntable_pour(frame, tried, profile)
        row: dict[str, Any] = {
            "name": f"{spec.name}_a{attempt + 1}",
            "participant": PROFILE_PARTICIPANTS[spec.participant].name,
            "task": spec.name,
            "attempt": attempt + 1,
            **dict(zip(CONTEXT, task.context(), strict=True)),
            "fill": task.fill,
            **profile.to_dict(),
            "success": outcome.success,
            "penalty_ml": outcome.penalty_ml,
            "poured_ml": outcome.poured_ml,
            "spilled_ml": outcome.spilled_ml,
            "sensed_out_ml": outcome.sensed_out_ml,
            "cut_short": outcome.cut_short,
            "changed": "",
            "seed": tried.seed,
        }
        rows.append(row)
        if outcome.success:
            break
        row["changed"], choice = who.retry(choice, task.p_ml, outcome.penalty_ml, outcome.cut_short)
    return {"name": spec.name, "line": {"name": spec.name, "condition": spec.name, "rows": rows}}


def _run(spec: DemoTask) -> dict[str, Any]:
    try:
        return run_demo_task(spec)
    except Exception as exc:  # kept in the errors file, the other tasks go on
        return {"name": spec.name, "error": f"{type(exc).__name__}: {exc}"}


def generate_turntable(
    out: str | Path, tasks: int = 60, seed: int = 0, workers: int = 1, executor: str = "process"
) -> int:
    """Run the protocol (resumable: ``<out>.ledger.jsonl`` keeps every finished task) and
    write the table to ``out`` (CSV); the number of pours in it."""
    from cbmc.runner.evaluation.campaign import run_resumable

    out = Path(out)
    ledger = out.with_name(out.name + ".ledger.jsonl")
    errors = out.with_name(out.name + ".errors.jsonl")
    done = run_resumable(turntable_protocol(tasks, seed), ledger, errors, _run, workers, executor)
    rows = [row for name in sorted(done) for row in done[name]["rows"]]
    write_rows(rows, out)
    return len(rows)


def write_rows(rows: list[dict[str, Any]], path: str | Path) -> None:
    """The feature table as CSV (``COLUMNS``; floats as written, booleans as 0/1)."""
    with open(path, "w", newline="", encoding="utf-8") as f:
        writer = csv.DictWriter(f, fieldnames=list(COLUMNS))
        writer.writeheader()
        for row in rows:
            writer.writerow(
                {k: int(v) if isinstance(v, bool) else v for k, v in row.items() if k in COLUMNS}
            )


def read_rows(path: str | Path) -> list[dict[str, Any]]:
    """The feature table back: numbers as floats, ``success``/``cut_short`` as booleans.
    A file that is not such a table raises ValueError in one line."""
    path = Path(path)
    try:
        with open(path, newline="", encoding="utf-8") as f:
            reader = csv.DictReader(f)
            missing = [c for c in COLUMNS if c not in (reader.fieldnames or [])]
            if missing:
                raise ValueError(f"{path}: not a turntable table (no {', '.join(missing)})")
            rows = list(reader)
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: cannot read the turntable table ({exc})") from None
    numeric = (*CONTEXT, "fill", *PARAMETERS, "penalty_ml", "poured_ml", "spilled_ml")
    out = []
    for i, row in enumerate(rows, 2):
        try:
            values = {k: float(row[k]) for k in (*numeric, "sensed_out_ml")}
        except ValueError as exc:
            raise ValueError(f"{path}:{i}: {exc}") from None
        if not all(math.isfinite(v) for v in values.values()):
            raise ValueError(f"{path}:{i}: a number is not finite")
        out.append(
            {
                **row,
                **values,
                "attempt": int(row["attempt"]),
                "success": row["success"] == "1",
                "cut_short": row["cut_short"] == "1",
            }
        )
    return out


def demonstration_stats(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """What a turntable table holds: pours, tasks, successes (first try and within the
    tries), the failures by kind and the parameters named after them."""
    tasks: dict[str, list[dict[str, Any]]] = {}
    for row in rows:
        tasks.setdefault(row["task"], []).append(row)
    failed = [r for r in rows if not r["success"]]
    named: dict[str, int] = {}
    for r in failed:
        named[r["changed"]] = named.get(r["changed"], 0) + 1
    return {
        "pours": len(rows),
        "tasks": len(tasks),
        "successes": sum(r["success"] for r in rows),
        "failures": len(failed),
        "first_try_successes": sum(t[0]["success"] for t in tasks.values()),
        "tasks_succeeded": sum(any(r["success"] for r in t) for t in tasks.values()),
        "over_pours": sum(r["penalty_ml"] > 0 for r in failed),
        "under_pours": sum(r["penalty_ml"] < 0 for r in failed),
        "cut_short": sum(bool(r["cut_short"]) for r in rows),
        "spilled_over_tolerance": sum(r["spilled_ml"] > SPILL_TOLERANCE_ML for r in rows),
        "failures_mean_abs_penalty_ml": round(
            float(np.mean([abs(r["penalty_ml"]) for r in failed])), 2
        )
        if failed
        else None,
        "changed": dict(sorted(named.items())),
    }
