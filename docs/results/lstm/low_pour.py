"""The campaign with the low pour (``cbmc.learners.lip_height``) beside the pours it repeats:
per container and model, the mean |error|, spill and timeouts of the same contexts.

Table I's pours are set beside ``finish/episodes.jsonl`` (the same M0 and code but for the
height: the only difference is the low pour); the rest beside the committed campaign
(``episodes.jsonl.gz``, which also ran without the finish: two differences).

    python docs/results/lstm/low_pour.py docs/results/lstm/low-pour/episodes.jsonl.gz \
        docs/results/lstm/low-pour/against-height.json
"""

from __future__ import annotations

import argparse
import gzip
import json
from collections import defaultdict
from pathlib import Path
from statistics import mean
from typing import Any

HERE = Path(__file__).parent


def _read(path: Path) -> dict[str, dict[str, Any]]:
    opener = gzip.open if path.suffix == ".gz" else open
    with opener(path, "rt", encoding="utf-8") as f:
        return {x["name"]: x for x in (json.loads(line) for line in f if line.strip())}


def _stats(lines: list[dict[str, Any]]) -> dict[str, float]:
    return {
        "pours": len(lines),
        "mean_abs_error_ml": round(mean(abs(x["error_ml"]) for x in lines), 2),
        "mean_spilled_ml": round(mean(x["spilled_ml"] for x in lines), 2),
        "timed_out": sum(x["ended_by"] != "converged" for x in lines),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("ledger", help="the low pour's campaign episodes (.jsonl or .jsonl.gz)")
    parser.add_argument("out")
    args = parser.parse_args()
    new = _read(Path(args.ledger))
    finish = _read(HERE / "finish" / "episodes.jsonl")
    committed = _read(HERE / "episodes.jsonl.gz")
    groups: dict[str, dict[str, list[tuple[dict[str, Any], dict[str, Any]]]]] = defaultdict(
        lambda: defaultdict(list)
    )
    for name, line in new.items():
        model = name.rsplit("_", 2)[0]  # m0, a baseline, gip-<container>
        before, against = (finish, "finish") if name in finish else (committed, "committed")
        if name in before:
            groups[f"{model} vs {against}"][line["container"]].append((before[name], line))
    report: dict[str, Any] = {
        "made_by": f"python docs/results/lstm/low_pour.py {args.ledger} {args.out}",
        "by_model": {
            key: {
                c: {"before": _stats([b for b, _ in p]), "low": _stats([n for _, n in p])}
                for c, p in sorted(per.items())
            }
            for key, per in sorted(groups.items())
        },
    }
    Path(args.out).write_text(json.dumps(report, indent=1) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
