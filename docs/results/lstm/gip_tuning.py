"""Batch GiP's fine-tuning at other learning rates, on practice pours already run: M0
fine-tuned on the relabelled recordings of ``PRACTICE`` (a ``practice.h5``, e.g.
``gip_practice.py``'s 36 measuring-cup practices) with ``cbmc.runner.practice.fine_tune``
at each ``--learning-rates`` (the paper's 1e-4 among them reproduces that run's model), the
epochs the paper's 10 a practice pour unless told; each model pours the campaign's 15
evaluation contexts of ``--container`` (with ``--finish-share``, the skill's finish at that
share), split at the largest v_initial of M0's training set (``fill_range.split_by_fill``).
With ``--verify N`` each model also practises N practice contexts it did not train on (the
next N of the practice stream) and the robot weighs them: mean |scale - goal| [ml], as
gradual GiP verifies a model (``cbmc.runner.practice.series_error_ml``), a choice of the
rate that does not look at the evaluation's pours.
Why: at the paper's rate the 36 practices turned the error's slope in the goal over but left
its slope in the fill (gip-practice.json).

Writes under OUT: ``lr-<rate>/model.npz`` (and ``lr-<rate>/verify.jsonl``),
``episodes.jsonl`` (every model's pours; resumes) and ``gip-tuning.json``.

    python docs/results/lstm/gip_tuning.py \
        docs/results/lstm/gip-practice/measuring-cup/gip-36/practice.h5 /tmp/tuning \
        --container measuring-cup --learning-rates 1e-4,3e-4,1e-3 --finish-share 0.9 --workers 2 \
        --verify 12
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace
from pathlib import Path
from statistics import mean

from committed import M0, POURS, SEED
from fill_range import m0_training, split_by_fill

from cbmc.arguments import share
from cbmc.learners.sequence_set import read_sequence_set
from cbmc.runner.evaluation.pours import pour_specs
from cbmc.runner.pour_trial import default_frame
from cbmc.runner.practice import (
    EPOCHS_PER_POUR,
    fine_tune,
    practice_specs,
    run_series,
    series_error_ml,
    sha256,
)

FRAME = str(default_frame())


def rates(text: str) -> list[float]:
    """``--learning-rates``: comma-separated positive numbers."""
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"not numbers: {text!r}") from None
    if not values or min(values) <= 0.0:
        raise argparse.ArgumentTypeError(f"learning rates must be > 0: {text!r}")
    return values


def evaluate(
    label: str,
    model: Path,
    container: str,
    out: Path,
    workers: int,
    options: tuple[tuple[str, object], ...],
    largest_ml: float,
) -> dict[str, object]:
    """``model`` pours the campaign's ``POURS`` evaluation contexts of ``container`` (ledger
    ``out/episodes.jsonl``, pours named ``label``_...), split at M0's largest fill."""
    specs = pour_specs(label, "lstm", (container,), POURS, SEED, str(model), FRAME, options)
    return split_by_fill(run_series(specs, out / "episodes.jsonl", workers), largest_ml)


def verify(
    model: Path,
    container: str,
    where: Path,
    first: int,
    pours: int,
    workers: int,
    options: tuple[tuple[str, object], ...],
) -> dict[str, object]:
    """``model`` practises practice contexts ``first`` .. ``first + pours - 1`` (not kept;
    ledger ``where/verify.jsonl``); what the robot weighs of them and the glass's error."""
    specs = practice_specs(container, pours, str(model), where, SEED, first)
    specs = [replace(s, frame_path=FRAME, options=options, record=None) for s in specs]
    done = run_series(specs, where / "verify.jsonl", workers)
    return {
        "contexts": [first, first + pours - 1],
        "pours": len(done),
        "scale_error_ml": round(series_error_ml(done), 2) if done else None,
        "mean_abs_error_ml": round(mean(abs(x["error_ml"]) for x in done), 2) if done else None,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("practice", type=Path, help="the practice pours' recordings (.h5)")
    parser.add_argument("out", type=Path)
    parser.add_argument("--container", default="measuring-cup")
    parser.add_argument("--learning-rates", type=rates, default=[1e-4, 3e-4, 1e-3])
    parser.add_argument("--epochs", type=int, help="default: 10 a practice pour (the paper's)")
    parser.add_argument("--finish-share", type=share, help="the skill's finish (default 0.5)")
    parser.add_argument("--verify", type=int, default=0, help="practice pours weighed a model")
    parser.add_argument("--workers", type=int, default=1)
    args = parser.parse_args()
    if not args.practice.is_file():
        parser.error(f"no practice recordings at {args.practice}")
    if args.epochs is not None and args.epochs < 1:
        parser.error(f"--epochs must be >= 1, not {args.epochs}")
    if args.verify < 0:
        parser.error(f"--verify must be >= 0, not {args.verify}")
    pours = read_sequence_set(args.practice).pours
    epochs = args.epochs or EPOCHS_PER_POUR * len(pours)
    options = () if args.finish_share is None else (("finish_share", args.finish_share),)
    largest = m0_training()[1]
    result: dict[str, object] = {
        "made_by": "python docs/results/lstm/gip_tuning.py "
        + " ".join(sys.argv[1:]).replace(str(args.out), "OUT"),
        "container": args.container,
        "practice": {"path": str(args.practice), "sha256": sha256(args.practice)},
        "practice_pours": len(pours),
        "epochs": epochs,
        "training_largest_v_initial_ml": largest,
        **dict(options),
    }
    for rate in args.learning_rates:
        label = f"lr-{rate:g}"
        model = args.out / label / "model.npz"
        if not model.exists():
            print(f"{label}: fine-tuning M0 on {len(pours)} pours, {epochs} epochs", flush=True)
            provenance = {"gip": "batch", "container": args.container, "seed": SEED}
            fine_tune(M0, pours, model, provenance, rate, epochs, SEED)  # as gip_practice.py
        result[label] = {
            "learning_rate": rate,
            **evaluate(label, model, args.container, args.out, args.workers, options, largest),
        }
        if args.verify:
            where = args.out / label
            first = len(pours)  # the practice contexts after the ones it was tuned on
            result[label]["verify"] = verify(
                model, args.container, where, first, args.verify, args.workers, options
            )
        (args.out / "gip-tuning.json").write_text(json.dumps(result, indent=1) + "\n")
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
