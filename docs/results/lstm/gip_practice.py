"""Batch GiP in one novel container with more practice: M0 practises ``--practices N`` pours
(the campaign's practice contexts, whose first 12 are the campaign's own), is fine-tuned as
the campaign does (``cbmc.runner.practice.gip_batch``: the paper's learning rate, 10 epochs
a practice pour), and pours the campaign's 15 evaluation contexts; the campaign's committed
fine-tuned model (12 practices, ``gip/<container>/model.npz``) pours the same contexts with
the same code beside it; with ``--finish-share``, the N-practice model with that
``finish_share`` (the share of its largest tilt below which the skill brings the cup upright
itself) too. Each side split at the largest v_initial of M0's training set
(``fill_range.split_by_fill``): the measuring cup's error is a gain in its fill and goal
(``fill-range.json``).

Writes under OUT: ``gip-<N>/`` (``practice.jsonl``, the recordings in ``practice.h5``,
``model.npz``), ``episodes.jsonl`` (both models' pours; resumes) and ``gip-practice.json``.

    python docs/results/lstm/gip_practice.py /tmp/gip36 --container measuring-cup \
        --practices 36 --workers 2 --finish-share 0.9
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from committed import HERE, M0, POURS, SEED
from fill_range import m0_training, split_by_fill
from self_practice import bundle

from cbmc.runner.evaluation.campaign import read_ledger
from cbmc.runner.evaluation.pours import pour_specs
from cbmc.runner.pour_trial import default_frame
from cbmc.runner.practice import gip_batch, run_series


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path)
    parser.add_argument("--container", default="measuring-cup")
    parser.add_argument("--practices", type=int, default=36, help="practice pours (paper's 36)")
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument(
        "--finish-share",
        type=float,
        help="also the N-practice model with this finish_share (PouringLSTM's; default 0.5)",
    )
    args = parser.parse_args()
    committed = HERE / "gip" / args.container / "model.npz"
    if not committed.exists():
        parser.error(f"no committed GiP model for {args.container!r} ({committed})")
    frame = str(default_frame())
    ledger = args.out / "episodes.jsonl"
    where = args.out / f"gip-{args.practices}"
    gip = gip_batch(M0, args.container, args.practices, where, SEED, args.workers)
    bundle(
        list(read_ledger(where / "practice.jsonl").values()),
        where,
        "docs/results/lstm/gip_practice.py",
    )
    largest = m0_training()[1]
    models: dict[str, tuple[str, tuple[tuple[str, float], ...]]] = {
        f"practices_{args.practices}": (gip["model"], ()),
        "practices_12_committed": (str(committed), ()),
    }
    if args.finish_share is not None:
        share = (("finish_share", args.finish_share),)
        models[f"practices_{args.practices}_finish_{args.finish_share:g}"] = (gip["model"], share)
    result: dict[str, object] = {
        "made_by": "python docs/results/lstm/gip_practice.py "
        + " ".join(sys.argv[1:]).replace(str(args.out), "OUT"),
        "container": args.container,
        "training_largest_v_initial_ml": largest,
        "practice": {k: v for k, v in gip.items() if k != "model"},
    }
    for label, (weights, options) in models.items():
        specs = pour_specs(label, "lstm", (args.container,), POURS, SEED, weights, frame, options)
        lines = run_series(specs, ledger, args.workers)
        result[label] = {"weights": weights, **dict(options), **split_by_fill(lines, largest)}
    (args.out / "gip-practice.json").write_text(json.dumps(result, indent=1) + "\n")
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
