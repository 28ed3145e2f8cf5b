"""``cbmc evaluate --learner lstm``: paper 000's experiments as one resumable campaign of
single pours into the glass (``cbmc.runner.pour_trial``, ``cbmc.runner.practice``).

1. M0: the peephole LSTM trained on the single pours of the shipped sequence data set
   (``data/sequences.h5``, the 9 training containers), relabelled (what was poured is the
   goal: ``cbmc.learners.lstm_training``), kept as ``learners/m0.npz`` with its training
   curve (``learners/m0-training.json``).
2. Table I: ``pours`` pours with M0 per container of ``SIMILAR`` (paper 002's cup, which
   was trained on, as the paper's Red Cup, and the five similar containers).
3. Table II: the constant-velocity baselines (omega_1 20 / -30 deg/s, omega_2 5 / -7.5
   deg/s) on ``BASELINE_CONTAINERS`` (paper 002's cup and the similar bubble cup, as the
   paper's Red Cup and Bubble Cup), on the same contexts as M0's.
4. Table III: M0 on the ``NOVEL`` containers; then batch GiP in each (``practice`` pours,
   one fine-tuning) and the fine-tuned model on the same contexts as M0's.
5. Table IV: gradual GiP in the wine bottle (rounds of ``round_pours`` practices, at most
   ``rounds`` fine-tunings, until the round's scale error is under 5 ml).

Every pour's account comes from the particles (the learner sees the scale); a pour counts
only if the skill ended its phase (converged, not timed out) and the episode ran cleanly.
Contexts: fill 40-85 %, goal 10-70 % of it (``draw_pour_context``), the same per container
and pour index for every model. ``summary.json`` has the headline; ``tables.md`` tables
I-IV beside the paper's.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from cbmc.errors import CbmcError
from cbmc.learners.lstm_skill import FINISH_SHARE
from cbmc.robots.scene import DEFAULT_GRASP, GRASPS
from cbmc.runner.evaluation.campaign import campaign_lock, keep_settings
from cbmc.runner.pour_trial import default_frame, draw_pour_context
from cbmc.runner.practice import (
    FINE_TUNE_LEARNING_RATE,
    PourSpec,
    calibrate,
    gip_batch,
    gip_gradual,
    run_series,
    sha256,
    skill_options,
    write_json,
)

SIMILAR = (
    "paper002-cup",
    "similar-cup",
    "similar-tumbler",
    "similar-mug",
    "similar-tapered-cup",
    "similar-bubble-cup",
)
NOVEL = ("wine-bottle", "narrow-neck-bottle", "measuring-cup")
BASELINES = ("constant-velocity", "constant-velocity-slow")
BASELINE_CONTAINERS = ("paper002-cup", "similar-bubble-cup")
GRADUAL_CONTAINER = "wine-bottle"
SETTINGS_BEFORE = {
    "surge_guard": False,
    "stream_guard": False,
    "finish_share": FINISH_SHARE,
    "gip_learning_rate": FINE_TUNE_LEARNING_RATE,
    "calibrate_pours": 0,
    "grasp": DEFAULT_GRASP,
    "novel_grasp": None,
}
"""What a campaign written before these settings existed ran with (it resumes as such)."""
EVAL_STREAM = 0x0E7A  # evaluation contexts apart from the practices' and demonstrations'
M0_LEARNING_RATE = 3e-3
"""M0's learning rate: the paper trains 2000 epochs at 1e-3; this machine affords about 150
(6 min on 2 cores), so they run at 3e-3 with clipped gradients (the epoch of least
validation loss is kept)."""
PAPER = {
    "table1": {
        "Red Cup": (4.78, 3.56),
        "Water Bottle": (4.12, 4.29),
        "Bubble Cup": (6.77, 5.76),
        "Glass": (7.32, 8.24),
        "Tall Bottle": (12.35, 8.88),
        "Measuring Cup": (13.13, 8.04),
    },
    "table2": {
        "Red Cup omega_1": (33.50, 7.76),
        "Red Cup omega_2": (4.50, 1.87),
        "Bubble Cup omega_1": (56.25, 5.85),
        "Bubble Cup omega_2": (22.25, 4.29),
    },
    "table3": {"Wine Bottle": 51.22, "Blue Bottle": 55.85, "Measuring Cup": 13.13},
    "after_gip": {"Wine Bottle": 15.78, "Blue Bottle": 14.35, "Measuring Cup": 8.38},
}
"""Paper 000's numbers (Tables I-IV, Sec. IV) [ml]: mean and SD of |error| where given."""


def train_m0(out: Path, epochs: int, seed: int, sequences: str | Path | None = None) -> Path:
    """M0 from the single pours of the sequence data set, written to ``out`` (and its
    training curve beside it). Needs torch."""
    from cbmc.learners.lstm import save_weights
    from cbmc.learners.lstm_training import TrainingSettings, pour_arrays, train
    from cbmc.learners.sequence_set import read_sequence_set

    if sequences is None:
        from cbmc.data import sequence_set

        sequences = sequence_set()
    data = read_sequence_set(sequences)
    pours = [p for p in data.pours if p.attrs.get("style") == "paper000"]
    settings = TrainingSettings(epochs=epochs, learning_rate=M0_LEARNING_RATE, seed=seed)
    started = time.perf_counter()
    weights, report = train([pour_arrays(p) for p in pours], settings)
    provenance = {
        "model": "M0",
        "data": str(sequences),
        "data_sha256": sha256(sequences),
        "pours": len(pours),
        "relabelled": True,
        **{k: v for k, v in report.items() if k != "history"},
        "training_wall_time_s": round(time.perf_counter() - started, 1),
    }
    out.parent.mkdir(parents=True, exist_ok=True)
    save_weights(replace(weights, provenance=provenance), out)
    write_json(
        out.with_name(out.stem + "-training.json"), {**provenance, "history": report["history"]}
    )
    return out


def pour_specs(
    name: str,
    learner: str,
    containers: Sequence[str],
    pours: int,
    seed: int,
    weights: str | None,
    frame: str,
    options: tuple[tuple[str, Any], ...] = (),
    grasp: str = DEFAULT_GRASP,
) -> list[PourSpec]:
    """``pours`` evaluation pours per container (the same contexts for every model;
    ``options``: the skill's, ``PourSpec``; ``grasp``: where the hand holds the container
    from, ``cbmc.robots.scene.GRASPS``)."""
    return [
        PourSpec(
            f"{name}_{c}_{i:03d}",
            learner,
            replace(draw_pour_context(c, seed, i, EVAL_STREAM), grasp=grasp),
            weights,
            frame,
            options=options,
        )
        for c in containers
        for i in range(pours)
    ]


def pour_stats(lines: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Mean and SD of |error| over the pours that count (the skill ended them), what failed
    or spilled, and beside them the mean |error| over every pour, failed ones included with
    what they poured (what the glass really got: ``mean_abs_error_with_failed_ml``)."""
    counted = [line for line in lines if line["ok"]]
    errors = np.array([line["error_ml"] for line in counted], dtype=float)
    spilled = np.array([line["spilled_ml"] for line in counted], dtype=float)

    def r(v: float) -> float:
        return round(float(v), 2)

    out: dict[str, Any] = {"pours": len(counted), "failed_pours": len(lines) - len(counted)}
    if lines:
        out["mean_abs_error_with_failed_ml"] = r(np.mean([abs(x["error_ml"]) for x in lines]))
        out["timed_out_pours"] = sum(x["ended_by"] == "timeout" for x in lines)
    if errors.size:
        out.update(
            mean_abs_error_ml=r(np.mean(np.abs(errors))),
            sd_abs_error_ml=r(np.std(np.abs(errors), ddof=1)) if errors.size > 1 else 0.0,
            mean_error_ml=r(np.mean(errors)),
            spilled_pours=int(np.sum(spilled > 0.0)),
            mean_spilled_ml=r(np.mean(spilled)),
            mean_abs_scale_minus_poured_ml=r(
                np.mean([abs(line["scale_ml"] - line["poured_ml"]) for line in counted])
            ),
        )
    return out


def by_container(lines: Sequence[dict[str, Any]], prefix: str) -> dict[str, Any]:
    mine = [line for line in lines if line["name"].startswith(prefix + "_")]
    return {
        c: pour_stats([x for x in mine if x["container"] == c])
        for c in sorted({x["container"] for x in mine})
    }


def mean_over(
    block: dict[str, Any], containers: Sequence[str], key: str = "mean_abs_error_with_failed_ml"
) -> float | None:
    """The mean over containers of one statistic (None unless every container has it)."""
    values = [block[c][key] for c in containers if key in block.get(c, {})]
    return round(float(np.mean(values)), 2) if len(values) == len(containers) else None


def _paper_line(title: str, numbers: dict[str, tuple[float, float]]) -> str:
    """One line of the paper's mean (SD) errors [ml]."""
    return f"{title}: " + ", ".join(f"{k} {m} ({sd})" for k, (m, sd) in numbers.items()) + " ml."


def tables_markdown(summary: dict[str, Any]) -> str:
    """Tables I-IV beside the paper's."""

    def row(label: str, s: dict[str, Any], paper: str) -> str:
        return (
            f"| {label} | {s.get('pours', 0)} | {s.get('failed_pours', 0)} | "
            f"{s.get('mean_abs_error_ml', '-')} | {s.get('sd_abs_error_ml', '-')} | "
            f"{s.get('mean_error_ml', '-')} | {s.get('spilled_pours', '-')} | "
            f"{s.get('mean_spilled_ml', '-')} | {s.get('mean_abs_error_with_failed_ml', '-')} | "
            f"{paper} |"
        )

    head = (
        "| container | pours | failed | mean abs error [ml] | SD [ml] | mean error [ml] | "
        "spilled pours | mean spilled [ml] | mean abs error, failed included [ml] | paper 000 |\n"
        "|---|---|---|---|---|---|---|---|---|---|"
    )
    t1 = PAPER["table1"]
    out = ["## Table I: M0 on paper 002's cup (trained on) and the similar containers", "", head]
    for c, s in summary["table1"].items():
        paper = f"{t1['Red Cup'][0]} ({t1['Red Cup'][1]}) Red Cup" if c == "paper002-cup" else "-"
        out.append(row(c, s, paper))
    others = {k: v for k, v in t1.items() if k != "Red Cup"}
    out += ["", _paper_line("Paper 000's Table I (other containers)", others), ""]
    out += [
        "## Table II: constant-velocity baselines",
        "",
        head.replace("container", "baseline, container", 1),
    ]
    for key, s in summary["table2"].items():
        out.append(row(key, s, "-"))
    out += ["", _paper_line("Paper 000's Table II", PAPER["table2"]), ""]
    out += [
        "## Table III: novel containers, M0 and after batch GiP",
        "",
        head.replace("container", "model, container", 1),
    ]
    for c in summary["table3"]["before"]:
        out.append(row(f"M0, {c}", summary["table3"]["before"][c], "-"))
        if c in summary["table3"]["after"]:
            out.append(row(f"after GiP, {c}", summary["table3"]["after"][c], "-"))
    out += [
        "",
        "Paper 000: before GiP "
        + ", ".join(f"{k} {v}" for k, v in PAPER["table3"].items())
        + " ml; after batch GiP "
        + ", ".join(f"{k} {v}" for k, v in PAPER["after_gip"].items())
        + " ml.",
        "",
    ]
    out += [
        "## Table IV: gradual GiP in the wine bottle",
        "",
        "| round | model | practice pours | mean abs scale error [ml] | "
        "mean abs error, particles, failed included [ml] | timed out |",
        "|---|---|---|---|---|---|",
    ]
    for r in summary.get("table4", {}).get("rounds", []):
        out.append(
            f"| {r['round']} | {Path(r['model']).name} | {r['practice_pours']} | "
            f"{r['scale_error_ml']} | {r.get('mean_abs_error_with_failed_ml', '-')} | "
            f"{r.get('timed_out_pours', '-')} |"
        )
    return "\n".join(out) + "\n"


def evaluate_lstm(
    out: str | Path,
    pours: int = 15,
    practice: int = 36,
    round_pours: int = 10,
    rounds: int = 3,
    epochs: int = 150,
    workers: int = 1,
    seed: int = 1,
    progress: bool = True,
    weights: str | Path | None = None,
    frame: str | Path | None = None,
    executor: str = "process",
    surge_guard: bool = False,
    finish_share: float | None = None,
    gip_learning_rate: float = FINE_TUNE_LEARNING_RATE,
    calibrate_pours: int = 0,
    grasp: str = DEFAULT_GRASP,
    novel_grasp: str | None = None,
    stream_guard: bool = False,
) -> dict[str, Any]:
    """Run (or resume) the campaign under ``out``; write ``summary.json`` and ``tables.md``.
    ``frame``: the pours' motion frame (default ``motionframes/pour-stream.yaml``);
    ``surge_guard``: the LSTM's pours and practices run with the surge guard
    (``cbmc.learners.surge_guard``, ours, not paper 000's); ``stream_guard``: with the
    stream guard (``cbmc.learners.stream_guard``, ours); ``finish_share``: the LSTM
    skill's (None: ``PouringLSTM``'s default, ``FINISH_SHARE``); the constant-velocity
    baselines stay the paper's rules, without either; ``gip_learning_rate``: every GiP
    fine-tuning's (default the paper's 1e-4); ``calibrate_pours`` > 0: each batch GiP's
    model is calibrated on that many more practices (``cbmc.runner.practice.calibrate``;
    ours) and Table III's after-GiP pours run the calibrated model (gradual GiP, Table IV,
    stays the paper's); ``grasp``: where the hand holds every container from, in every pour
    and practice (``cbmc.robots.scene.GRASPS``; ours: paper 000 holds each one way);
    ``novel_grasp``: the novel containers' instead (their pours before and after GiP, every
    practice and calibration, gradual GiP; None: ``grasp``), so the bottles can be held from
    the side that tilts them by the flange while the cups keep theirs."""
    for given in (grasp, novel_grasp):
        if given is not None and given not in GRASPS:
            raise CbmcError(f"unknown grasp {given!r}: one of {', '.join(sorted(GRASPS))}")
    novel_grasp = None if novel_grasp == grasp else novel_grasp
    held_novel = grasp if novel_grasp is None else novel_grasp
    if min(pours, practice, round_pours, epochs, workers) < 1 or min(rounds, calibrate_pours) < 0:
        raise CbmcError(
            "--episodes, --practice, --round-pours, --epochs and --workers must be >= 1, "
            "--rounds and --calibrate >= 0"
        )
    out = Path(out)
    settings = {
        "learner": "lstm",
        "pours": pours,
        "practice": practice,
        "round_pours": round_pours,
        "rounds": rounds,
        "epochs": epochs,
        "seed": seed,
        "weights": None if weights is None else str(weights),
        "frame": None if frame is None else str(frame),
        "surge_guard": surge_guard,
        "stream_guard": stream_guard,
        "finish_share": FINISH_SHARE if finish_share is None else float(finish_share),
        "gip_learning_rate": float(gip_learning_rate),
        "calibrate_pours": int(calibrate_pours),
        "grasp": grasp,
        "novel_grasp": novel_grasp,
    }
    options = skill_options(surge_guard, finish_share, stream_guard)
    frame_path = str(frame or default_frame())
    started = time.perf_counter()
    with campaign_lock(out):
        keep_settings(out, settings, defaults=SETTINGS_BEFORE)
        m0 = out / "learners" / "m0.npz"
        if weights is not None:
            m0 = Path(weights)
        elif not m0.exists():
            train_m0(m0, epochs, seed)
        ledger = out / "episodes.jsonl"
        specs = pour_specs("m0", "lstm", SIMILAR, pours, seed, str(m0), frame_path, options, grasp)
        specs += pour_specs(
            "m0", "lstm", NOVEL, pours, seed, str(m0), frame_path, options, held_novel
        )
        for b in BASELINES:
            specs += pour_specs(
                b, b, BASELINE_CONTAINERS, pours, seed, None, frame_path, grasp=grasp
            )
        lines = run_series(specs, ledger, workers, progress, executor)
        gip = {}
        run = {
            "frame": frame_path,
            "executor": executor,
            "options": options,
            "learning_rate": gip_learning_rate,
            "grasp": held_novel,
        }
        for c in NOVEL:
            gip[c] = gip_batch(m0, c, practice, out / "gip" / c, seed, workers, progress, **run)
            model = gip[c]["model"]
            if calibrate_pours:  # on the practice contexts after the batch's
                gip[c]["calibration"] = calibrate(
                    model,
                    c,
                    practice,
                    calibrate_pours,
                    out / "gip" / c,
                    seed,
                    workers,
                    progress,
                    frame_path,
                    executor,
                    options,
                    held_novel,
                )
                model = gip[c]["calibration"]["model"]
            specs += pour_specs(
                f"gip-{c}", "lstm", (c,), pours, seed, model, frame_path, options, held_novel
            )
        lines = run_series(specs, ledger, workers, progress, executor)
        gradual = gip_gradual(
            m0,
            GRADUAL_CONTAINER,
            round_pours,
            out / "gip-gradual",
            5.0,
            rounds,
            seed,
            workers,
            progress,
            **run,
        )
        for r in gradual["rounds"]:
            from cbmc.runner.evaluation.campaign import read_ledger

            done = read_ledger(out / "gip-gradual" / f"round-{r['round']}" / "practice.jsonl")
            r.update(pour_stats(list(done.values())))
        m0_lines = by_container(lines, "m0")
        table2 = {}
        for b in BASELINES:
            for c, s in by_container(lines, b).items():
                table2[f"{b}, {c}"] = s
        after = {c: by_container(lines, f"gip-{c}").get(c, {}) for c in NOVEL}
        summary = {
            "made_by": (
                f"cbmc evaluate --learner lstm --episodes {pours} --practice {practice} "
                f"--round-pours {round_pours} --rounds {rounds} --epochs {epochs} --seed {seed}"
                + (f" --weights {weights}" if weights is not None else "")
                + (f" --frame {frame}" if frame is not None else "")
                + f" --out {out}"
                + (" --surge-guard" if surge_guard else "")
                + (" --stream-guard" if stream_guard else "")
                + (f" --finish-share {finish_share:g}" if finish_share is not None else "")
                + (
                    f" --gip-learning-rate {gip_learning_rate:g}"
                    if gip_learning_rate != FINE_TUNE_LEARNING_RATE
                    else ""
                )
                + (f" --calibrate {calibrate_pours}" if calibrate_pours else "")
                + (f" --grasp {grasp}" if grasp != DEFAULT_GRASP else "")
                + (f" --novel-grasp {novel_grasp}" if novel_grasp is not None else "")
            ),
            "settings": settings,
            "model": str(m0),
            "pours_done": len(lines),
            "pours_failed_to_run": len(specs) - len(lines),
            "run_wall_time_s": round(time.perf_counter() - started, 1),
            "pours_wall_time_s": round(sum(line["wall_time_s"] for line in lines), 1),
            "table1": {c: m0_lines.get(c, {}) for c in SIMILAR},
            "table2": table2,
            "table3": {"before": {c: m0_lines.get(c, {}) for c in NOVEL}, "after": after},
            "gip_batch": gip,
            "table4": gradual,
            "paper": PAPER,
        }
        cv_keys = [f"{b}, {c}" for b in BASELINES for c in BASELINE_CONTAINERS]
        # every pour counts in the headline, failed ones with what they poured (paper 000
        # reports every pour); the tables give the counted pours beside them
        summary["headline"] = {
            "similar_mean_abs_error_ml": mean_over(summary["table1"], SIMILAR[1:]),
            "novel_before_gip_mean_abs_error_ml": mean_over(summary["table3"]["before"], NOVEL),
            "novel_after_gip_mean_abs_error_ml": mean_over(after, NOVEL),
            "constant_velocity_mean_abs_error_ml": mean_over(table2, cv_keys),
            "trained_container_mean_abs_error_ml": summary["table1"]["paper002-cup"].get(
                "mean_abs_error_with_failed_ml"
            ),
            "failed_pours": sum(
                x["failed_pours"]
                for block in (summary["table1"], table2, summary["table3"]["before"], after)
                for x in block.values()
                if x
            ),
            "counts": "every pour, failed (timed-out) ones with what they poured",
        }
        write_json(out / "summary.json", summary)
        from cbmc.learners.base import atomic_path

        with atomic_path(out / "tables.md") as tmp:
            tmp.write_text(tables_markdown(summary), encoding="utf-8")
        return summary
