"""``cbmc train`` and ``cbmc evaluate``: fit learners on the feature table, run a campaign,
write Table II, Table III, Fig. 3 and a JSON summary."""

from __future__ import annotations

import hashlib
import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from cbmc.errors import CbmcError
from cbmc.runner.evaluation.campaign import (
    CONDITIONS,
    LEARNER_OF,
    Campaign,
    campaign_lock,
    keep_settings,
    print_progress,
)
from cbmc.runner.evaluation.report import (
    PAPER_TABLE2,
    campaign_rows,
    fig3,
    subjects_row,
    table2_markdown,
    table3_markdown,
)


def default_table() -> Path:
    """The shipped feature table of the 6-participant demonstrations (package data)."""
    from cbmc.data import demos_table

    return demos_table()


def default_frame() -> Path:
    """The shipped pouring motion frame, ``pour.yaml`` (package data)."""
    from cbmc import motionframes

    return Path(str(motionframes.directory() / "pour.yaml"))


def train(learner: str, table: str | Path, out: str | Path | None = None) -> Any:
    """Fit ``learner`` on ``table``; save it (joblib) to ``out`` if given."""
    from cbmc.learners.base import save_learner
    from cbmc.learners.registry import make_learner
    from cbmc.learners.table import TableError, read_table

    try:
        fitted = make_learner(learner).fit(read_table(table))
    except (TableError, ValueError) as exc:
        raise CbmcError(str(exc)) from exc
    if out is not None:
        Path(out).parent.mkdir(parents=True, exist_ok=True)
        save_learner(fitted, out)
    return fitted


def _sha256(path: str | Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _fitted(name: str, table: Path, path: Path) -> None:
    """Fit learner ``name`` into ``path`` unless one loads from there. A file that does not
    load (a save cut short by a kill, another file) is refitted, and that is said on stderr."""
    from cbmc.learners.base import load_learner

    for partial in path.parent.glob(f".{path.name}.*.tmp"):  # a save a kill interrupted
        partial.unlink()
    if path.exists():
        try:
            load_learner(path)
            return
        except ValueError as exc:
            print(f"cbmc: {path} did not load ({exc}); refitted it", file=sys.stderr)
    train(name, table, path)


def evaluate(
    out: str | Path,
    conditions: Sequence[str],
    episodes: int,
    workers: int = 1,
    executor: str = "process",
    learner: str = "rf",
    table: str | Path | None = None,
    frame: str | Path | None = None,
    seed: int = 1,
    record: bool = True,
    progress: bool = True,
) -> dict[str, Any]:
    """Run (or resume) the campaign under ``out`` and write its reports; the summary. Holds
    the folder's lock throughout: a second evaluation of ``out`` is refused up front."""
    unknown = [c for c in conditions if c not in CONDITIONS]
    if unknown or not conditions:
        raise CbmcError(
            f"conditions {', '.join(unknown) or '(none)'}: allowed {', '.join(CONDITIONS)}"
        )
    if episodes < 1 or workers < 1:
        raise CbmcError(f"--episodes ({episodes}) and --workers ({workers}) must be >= 1")
    out = Path(out)
    table = Path(table or default_table())
    frame = Path(frame or default_frame())
    if not table.exists():
        raise CbmcError(f"{table}: no feature table (make one with `cbmc demos features`)")
    settings = {
        "learner": learner,
        "table": str(table),
        "table_sha256": _sha256(table),
        "frame": str(frame),
        "frame_sha256": _sha256(frame),
        "seed": seed,
        "record": record,
    }
    with campaign_lock(out):
        keep_settings(out, settings)
        learner_paths: dict[str, Path] = {}  # slot ("learner", "fixed") -> fitted learner file
        for slot in sorted({LEARNER_OF[c] for c in conditions}):
            name = learner if slot == "learner" else "fixed"
            path = out / "learners" / f"{name}.joblib"
            _fitted(name, table, path)  # fitted once; a resumed campaign reuses it
            learner_paths[slot] = path
        campaign = Campaign(
            out, frame, learner_paths, conditions, episodes, seed=seed, record=record
        )
        started = time.perf_counter()
        todo = len(campaign.todo())
        lines = campaign.run(
            workers, executor, progress=print_progress(started) if progress and todo else None
        )
        wall = time.perf_counter() - started
        return write_reports(
            out,
            lines,
            conditions,
            table,
            learner_paths,
            episodes,
            wall,
            settings,
            campaign.failed(),
        )


def write_reports(
    out: Path,
    lines: list[dict[str, Any]],
    conditions: Sequence[str],
    table: Path,
    learner_paths: dict[str, Path],
    episodes: int,
    wall_s: float,
    settings: dict[str, Any],
    failed: Sequence[str] = (),
) -> dict[str, Any]:
    """Table II, Table III, Fig. 3 and ``summary.json``; ``failed``: the episodes still
    failing (``Campaign.failed``), which ``errors.jsonl``'s history may outnumber."""
    from cbmc.learners.base import load_learner

    rows = [subjects_row(table), *campaign_rows(lines, conditions)]
    (out / "table2.md").write_text(
        "Ours:\n\n"
        + table2_markdown(rows)
        + "\nPaper 002, Table II:\n\n"
        + table2_markdown(PAPER_TABLE2),
        encoding="utf-8",
    )
    report: list[dict[str, Any]] = []
    if "learner" in learner_paths:
        report = load_learner(learner_paths["learner"]).fit_report()
        (out / "table3.md").write_text(table3_markdown(report), encoding="utf-8")
    import csv

    with open(table, newline="", encoding="utf-8") as handle:
        subjects = [float(r["poured_ml"]) for r in csv.DictReader(handle) if r["valid"] == "True"]
    poured = {"Subjects": subjects}
    for condition in conditions:
        poured[condition] = [e["poured_ml"] for e in lines if e["condition"] == condition]
    fig3(poured, out / "fig3.png")
    headline = {  # the key figures per condition, beside the paper's Table II
        f"{row['actor'].removeprefix('Controllers ')}_{key}": row[key]
        for row in rows[1:]
        for key in ("success_rate", "mean_difference_ml", "mean_abs_difference_ml")
    }
    summary = {
        "headline": headline,
        "settings": settings,
        "episodes_per_condition": episodes,
        "finished_episodes": len(lines),
        "failed_episodes": len(failed),
        "failed_episode_names": list(failed),
        "wall_time_s_this_run": round(wall_s, 1),
        "table2": rows,
        "paper_table2": list(PAPER_TABLE2),
        "table3": [r for r in report if r["r2_adj"] is not None and r["r2_adj"] > 0.3],
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2), encoding="utf-8")
    return summary
