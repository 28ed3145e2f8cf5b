"""A campaign beside the pours it repeats: per container and model, the mean |error|, spill
and timeouts of the same contexts (the same pour names), ``before`` and ``after``.

By default (the campaign with the low pour, ``cbmc.learners.lip_height``) Table I's pours
are set beside ``finish/episodes.jsonl`` (the same M0 and code but for the height: the only
difference is the low pour) and the rest beside the first campaign
(``first-campaign/episodes.jsonl.gz``, which also ran without the finish: two
differences). With ``--against LEDGER`` every pour is set beside that ledger's. Pours with
no pour of the same name there are summed up ``alone``.

    python docs/results/lstm/low_pour.py docs/results/lstm/low-pour/episodes.jsonl.gz \
        docs/results/lstm/low-pour/against-height.json
    python docs/results/lstm/low_pour.py docs/results/lstm/episodes.jsonl.gz \
        docs/results/lstm/against-lip-short.json \
        --against docs/results/lstm/low-pour/episodes.jsonl.gz
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict
from pathlib import Path
from statistics import mean
from typing import Any

from cbmc.runner.evaluation.campaign import read_ledger

HERE = Path(__file__).parent


def _stats(lines: list[dict[str, Any]]) -> dict[str, float]:
    return {
        "pours": len(lines),
        "mean_abs_error_ml": round(mean(abs(x["error_ml"]) for x in lines), 2),
        "mean_spilled_ml": round(mean(x["spilled_ml"] for x in lines), 2),
        "timed_out": sum(x["ended_by"] != "converged" for x in lines),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("ledger", help="the campaign's episodes (.jsonl or .jsonl.gz)")
    parser.add_argument("out")
    parser.add_argument("--against", help="a ledger to set every pour beside")
    args = parser.parse_args()
    new = read_ledger(Path(args.ledger))
    if args.against:
        finish, rest, label = {}, read_ledger(Path(args.against)), "against"
    else:
        finish = read_ledger(HERE / "finish" / "episodes.jsonl")
        rest, label = read_ledger(HERE / "first-campaign" / "episodes.jsonl.gz"), "first campaign"
    groups: dict[str, dict[str, list[tuple[dict[str, Any], dict[str, Any]]]]] = defaultdict(
        lambda: defaultdict(list)
    )
    alone: dict[str, dict[str, list[dict[str, Any]]]] = defaultdict(lambda: defaultdict(list))
    for name, line in new.items():
        model = name.rsplit("_", 2)[0]  # m0, a baseline, gip-<container>
        before, against = (finish, "finish") if name in finish else (rest, label)
        if name in before:
            groups[f"{model} vs {against}"][line["container"]].append((before[name], line))
        else:
            alone[model][line["container"]].append(line)
    report: dict[str, Any] = {
        "made_by": f"python docs/results/lstm/low_pour.py {args.ledger} {args.out}"
        + (f" --against {args.against}" if args.against else ""),
        "by_model": {
            key: {
                c: {"before": _stats([b for b, _ in p]), "after": _stats([n for _, n in p])}
                for c, p in sorted(per.items())
            }
            for key, per in sorted(groups.items())
        },
        "alone": {  # pours the other ledger has no pour of the same name for
            model: {c: _stats(lines) for c, lines in sorted(per.items())}
            for model, per in sorted(alone.items())
        },
    }
    Path(args.out).write_text(json.dumps(report, indent=1) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
