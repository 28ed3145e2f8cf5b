"""Table I again with the skill's finish (``ScaleTiltSkill``'s ``finish_share``, on by
default for the LSTM since this script): M0 (the committed ``learners/m0.npz``) on paper
002's cup and the five similar containers, the campaign's 15 contexts each, pour by pour
beside the committed campaign's (which ran without it).

The pours run (or resume) into ``OUT/episodes.jsonl``; ``OUT/finish.json`` gives per
container the stats of the committed and of the new pours, and each pour whose result
changed.

    python docs/results/lstm/finish.py docs/results/lstm/first-campaign/episodes.jsonl.gz \
        docs/results/lstm/finish --workers 2

``--finish-share``: another share than the skill's default (0.5), against the ledger given.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from committed import M0, POURS, SEED

from cbmc.runner.evaluation.campaign import read_ledger
from cbmc.runner.evaluation.pours import SIMILAR, mean_over, pour_specs, pour_stats
from cbmc.runner.pour_trial import default_frame
from cbmc.runner.practice import run_series


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("ledger", help="the committed campaign's episodes.jsonl.gz")
    parser.add_argument("out")
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument(
        "--finish-share", type=float, help="the skill's finish_share (default: the LSTM's, 0.5)"
    )
    args = parser.parse_args()
    options = () if args.finish_share is None else (("finish_share", args.finish_share),)
    before = read_ledger(Path(args.ledger))
    out = Path(args.out)
    specs = pour_specs("m0", "lstm", SIMILAR, POURS, SEED, str(M0), default_frame(), options)
    after = {x["name"]: x for x in run_series(specs, out / "episodes.jsonl", args.workers)}
    changed = [
        {
            "name": name,
            "before": {k: before[name][k] for k in ("poured_ml", "ended_by")},
            "after": {k: new[k] for k in ("poured_ml", "ended_by")},
        }
        for name, new in after.items()
        if (before[name]["poured_ml"], before[name]["ended_by"])
        != (new["poured_ml"], new["ended_by"])
    ]
    report = {
        "made_by": f"python docs/results/lstm/finish.py {args.ledger} {args.out} "
        f"--workers {args.workers}"
        + ("" if args.finish_share is None else f" --finish-share {args.finish_share:g}"),
        "finish_share": args.finish_share,
        "weights": str(M0.relative_to(Path(__file__).parents[3])),
        "by_container": {
            c: {
                "committed": pour_stats(
                    [before[s.name] for s in specs if s.context.container == c]
                ),
                "with_finish": pour_stats(
                    [after[s.name] for s in specs if s.context.container == c]
                ),
            }
            for c in SIMILAR
        },
        "changed_pours": changed,
    }
    for key in ("committed", "with_finish"):  # summary.json's headline: every pour counted
        per = {c: block[key] for c, block in report["by_container"].items()}
        report[f"similar_mean_abs_error_ml_{key}"] = mean_over(per, SIMILAR[1:])
    (out / "finish.json").write_text(json.dumps(report, indent=1) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
