"""Paper 002's tables and figure from a campaign's ledger and the demonstrations' table.

Table II columns (paper 002): episodes overall; episodes with pouring (the lift < rotation <
leaving pattern seen by the segmentation); episodes with spilling; mean spilled volume of
the spilling episodes; mean poured volume of the episodes with pouring; mean difference of
the poured volume to the target (episodes with pouring); mean (SD) task time. We add the
success rate (pouring and no spill), which the paper quotes in its text (88.63 %, 97 %,
86.5 %).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from cbmc.robots.pouring_task import TARGET_ML

PAPER_TABLE2 = (  # paper 002 Table II, for side-by-side comparison
    {"actor": "Subjects (paper)", "episodes": 211, "with_pouring": 211, "with_spilling": 24,
     "mean_spilled_ml": 9.00, "mean_poured_ml": 58.24, "mean_difference_ml": 3.49,
     "task_time_mean_s": 7.57, "task_time_sd_s": 2.77, "success_rate": 0.8863},
    {"actor": "Controllers learned (paper)", "episodes": 200, "with_pouring": 196,
     "with_spilling": 2, "mean_spilled_ml": 0.73, "mean_poured_ml": 88.93,
     "mean_difference_ml": 34.19, "task_time_mean_s": 10.15, "task_time_sd_s": 1.83,
     "success_rate": 0.97},
    {"actor": "Controllers fixed (paper)", "episodes": 200, "with_pouring": 176,
     "with_spilling": 3, "mean_spilled_ml": 0.73, "mean_poured_ml": 60.45,
     "mean_difference_ml": 5.70, "task_time_mean_s": 11.05, "task_time_sd_s": 1.38,
     "success_rate": 0.865},
)  # fmt: skip


def _mean(values: Sequence[float]) -> float | None:
    return float(np.mean(values)) if len(values) else None


def table2_row(
    actor: str,
    poured_ml: Sequence[float],
    spilled_ml: Sequence[float],
    pouring: Sequence[bool],
    task_time_s: Sequence[float],
    target_ml: float = TARGET_ML,
    ran_cleanly: Sequence[bool] | None = None,
) -> dict[str, Any]:
    """One row of Table II from per-episode values. ``ran_cleanly``: per episode, every phase
    ended in time with a QP solution in every cycle (an episode that did not is no success,
    whatever it poured); None: all did (demonstrations)."""
    poured = np.asarray(poured_ml, dtype=float)
    spilled = np.asarray(spilled_ml, dtype=float)
    pours = np.asarray(pouring, dtype=bool)
    times = np.asarray(task_time_s, dtype=float)
    times = times[np.isfinite(times)]  # a demonstration that did not segment has none
    spills = spilled > 0
    clean = np.ones(len(poured), bool) if ran_cleanly is None else np.asarray(ran_cleanly, bool)
    return {
        "actor": actor,
        "episodes": int(len(poured)),
        "with_pouring": int(pours.sum()),
        "with_spilling": int(spills.sum()),
        "mean_spilled_ml": _mean(spilled[spills]),
        "mean_poured_ml": _mean(poured[pours]),
        "mean_difference_ml": _mean(poured[pours] - target_ml),
        "mean_abs_difference_ml": _mean(np.abs(poured[pours] - target_ml)),
        "sd_poured_ml": float(np.std(poured[pours], ddof=1)) if pours.sum() > 1 else None,
        "within_10ml": int((np.abs(poured[pours] - target_ml) <= 10.0).sum()),
        "task_time_mean_s": _mean(times),
        "task_time_sd_s": float(np.std(times, ddof=1)) if len(times) > 1 else None,
        "success_rate": float(np.mean(pours & ~spills & clean)) if len(poured) else None,
        "episodes_not_ok": int((~clean).sum()),
    }


def campaign_rows(lines: Iterable[Mapping[str, Any]], conditions: Sequence[str]) -> list[dict]:
    """Table II rows of a campaign's ledger lines, one per condition."""
    by_condition: dict[str, list[Mapping[str, Any]]] = {c: [] for c in conditions}
    for line in lines:
        by_condition.setdefault(line["condition"], []).append(line)
    rows = []
    for condition in conditions:
        eps = by_condition[condition]
        rows.append(
            table2_row(
                f"Controllers {condition}",
                [e["poured_ml"] for e in eps],
                [e["spilled_ml"] for e in eps],
                [e["pouring"] for e in eps],
                [e["task_time_s"] for e in eps],
                eps[0]["target_ml"] if eps else TARGET_ML,
                [e.get("ok", True) for e in eps],  # ledgers before 0.2.0 have no "ok"
            )
        )
    return rows


def subjects_row(table_csv: str | Path) -> dict[str, Any]:
    """Table II's subjects row from the demonstrations' feature table."""
    with open(table_csv, newline="", encoding="utf-8") as handle:
        rows = list(csv.DictReader(handle))
    return table2_row(
        "Subjects (demonstrators)",
        [float(r["poured_ml"]) for r in rows],
        [float(r["spilled_ml"]) for r in rows],
        [r["valid"] == "True" for r in rows],
        [float(r.get("task_time_s") or "nan") for r in rows],
    )


def _fmt(value: Any, digits: int = 2, signed: bool = False) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    if isinstance(value, int):
        return str(value)
    return f"{value:+.{digits}f}" if signed else f"{value:.{digits}f}"


def markdown_table(header: Sequence[str], rows: Iterable[Sequence[Any]]) -> str:
    """A Markdown table: the header's cells, then one line per row (a None cell as '-')."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for row in rows:
        lines.append("| " + " | ".join("-" if c is None else str(c) for c in row) + " |")
    return "\n".join(lines) + "\n"


def table2_markdown(rows: Sequence[Mapping[str, Any]]) -> str:
    header = (
        "| Actor | Episodes | With pouring | With spilling | Mean spilled, spilling eps (ml) "
        "| Mean poured, pouring eps (ml) | Mean difference to target (ml) "
        "| Mean (SD) task time (s) | Success without spill |\n"
        "|---|---|---|---|---|---|---|---|---|\n"
    )
    body = []
    for r in rows:
        time_cell = f"{_fmt(r['task_time_mean_s'])} ({_fmt(r['task_time_sd_s'])})"
        success = "-" if r["success_rate"] is None else f"{100 * r['success_rate']:.1f} %"
        body.append(
            f"| {r['actor']} | {r['episodes']} | {r['with_pouring']} | {r['with_spilling']} "
            f"| {_fmt(r['mean_spilled_ml'])} | {_fmt(r['mean_poured_ml'])} "
            f"| {_fmt(r['mean_difference_ml'], signed=True)} | {time_cell} | {success} |"
        )
    not_ok = [f"{r['actor']}: {r['episodes_not_ok']}" for r in rows if r.get("episodes_not_ok")]
    if not_ok:  # no silent failure: a controller that stopped or ran out of time is named
        body.append(
            "\nEpisodes not ok (a phase ran out of time or cycles had no QP solution; "
            f"counted as no success): {', '.join(not_ok)}"
        )
    return header + "\n".join(body) + "\n"


def table3_markdown(report: Sequence[Mapping[str, Any]], threshold: float = 0.3) -> str:
    """Table III: the variables whose R^2_adj exceeded the threshold."""
    lines = [
        "| Motion phase | Constraint variable | R^2_adj | OOB rmse |",
        "|---|---|---|---|",
    ]
    for row in report:
        if row["r2_adj"] is not None and row["r2_adj"] > threshold:
            phase, variable = row["variable"].split("/", 1)
            lines.append(f"| {phase} | {variable} | {row['r2_adj']:.4f} | {row['rmse']:.4g} |")
    return "\n".join(lines) + "\n"


def fig3(
    poured: Mapping[str, Sequence[float]], path: str | Path, target_ml: float = TARGET_ML
) -> None:
    """Histograms of the volume poured onto the target, one panel per actor (Fig. 3)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    actors = list(poured)
    fig, axes = plt.subplots(1, len(actors), figsize=(4 * len(actors), 3.2), sharex=True)
    axes = np.atleast_1d(axes)
    top = max([max(v, default=0.0) for v in poured.values()] + [2 * target_ml])
    bins = np.linspace(0.0, top * 1.05, 30)
    for ax, actor in zip(axes, actors, strict=True):
        ax.hist(poured[actor], bins=bins, color="tab:blue", alpha=0.8)
        ax.axvline(target_ml, color="tab:red", linestyle="--", label=f"target {target_ml} ml")
        ax.set_title(actor)
        ax.set_xlabel("poured onto the target (ml)")
    axes[0].set_ylabel("episodes")
    axes[0].legend(fontsize="small")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
