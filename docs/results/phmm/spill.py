"""How much of the drinks campaign's error is spill: for every condition, the error of what
landed in the glass (the campaign's measure) beside the error of what left the cup (landed +
spilled, the quantity the wrist force-torque regulates), per drink index, and how the two
relate; and beside them the spill of the demonstrations the learners are taught from.

A drink's error is what the glass got minus ``DRINK_ML``; what left the cup is that plus
what it spilled (the particles' account, evaluation only). Counted as the campaign counts:
drinks from paper 002's cup whose sequence ran cleanly and whose phase the learner ended.
The demonstrations: every four-drink sequence of ``data/drinks.h5``, its spill per drink.

    python docs/results/phmm/spill.py docs/results/phmm/episodes.jsonl.gz \
        docs/results/phmm/spill.json
"""

from __future__ import annotations

import argparse
import gzip
import json
from collections import defaultdict
from collections.abc import Sequence
from typing import Any

import numpy as np

from cbmc.data import drinks_set
from cbmc.learners.sequence_set import read_sequence_set
from cbmc.runner.evaluation.drinks import COMPARED, DRINK_ML, drink_rows


def _r(v: float) -> float:
    return round(float(v), 2)


def _errors(values: Sequence[float]) -> dict[str, float]:
    """Mean |error|, mean error and SD [ml] of ``values``."""
    x = np.asarray(values, dtype=float)
    return {
        "mean_abs_error_ml": _r(np.mean(np.abs(x))),
        "mean_error_ml": _r(np.mean(x)),
        "sd_error_ml": _r(np.std(x, ddof=1)),
    }


def _split(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The glass's error, the cup's (landed + spilled) and the spill of ``rows``."""
    glass = [r["error_ml"] for r in rows]
    spilled = [r["spilled_ml"] for r in rows]
    left = [g + s for g, s in zip(glass, spilled, strict=True)]
    return {
        "drinks": len(rows),
        "landed_in_glass": _errors(glass),
        "left_the_cup": _errors(left),
        "mean_spilled_ml": _r(np.mean(spilled)),
        "largest_spill_ml": _r(np.max(spilled)),
        "corr_glass_error_spill": (
            _r(np.corrcoef(glass, spilled)[0, 1]) if np.std(glass) and np.std(spilled) else None
        ),
    }


def campaign(lines: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Per condition: all drinks and per drink index (``_split``)."""
    rows = [r for r in drink_rows(lines) if r["ok"] and not r["unseen_container"]]
    out: dict[str, Any] = {}
    for name in COMPARED["phmm"]:
        mine = [r for r in rows if r["learner"] == name]
        if len(mine) < 2:
            continue  # a condition with fewer than two counted drinks has no SD
        out[name] = {
            "all": _split(mine),
            "by_drink": {
                str(k): _split([r for r in mine if r["drink"] == k])
                for k in range(1, 5)
                if sum(r["drink"] == k for r in mine) > 1
            },
        }
    return out


def demonstrations() -> dict[str, Any]:
    """Each demonstrated sequence's spill per drink [ml]; per container how many drinks
    spilled and how much on average."""
    spills: dict[str, list[float]] = defaultdict(list)
    by_container: dict[str, list[float]] = defaultdict(list)
    for pour in read_sequence_set(drinks_set()).pours:
        spilled = _r(pour.attrs["spilled_ml"])
        spills[pour.name.rsplit("_drink", 1)[0]].append(spilled)
        by_container[str(pour.attrs["container"])].append(spilled)
    return {
        "sequences": dict(sorted(spills.items())),
        "by_container": {
            name: {
                "drinks": len(every),
                "spilling_drinks": int(sum(s > 0.0 for s in every)),
                "mean_spilled_ml": _r(np.mean(every)),
            }
            for name, every in sorted(by_container.items())
        },
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("ledger")
    parser.add_argument("out")
    args = parser.parse_args()
    with gzip.open(args.ledger, "rt", encoding="utf-8") as f:
        lines = [json.loads(line) for line in f if line.strip()]
    report = {
        "made_by": f"python docs/results/phmm/spill.py {args.ledger} {args.out}",
        "drink_ml": DRINK_ML,
        "campaign": campaign(lines),
        "demonstrations": demonstrations(),
    }
    with open(args.out, "w", encoding="utf-8") as f:
        json.dump(report, f, indent=1)


if __name__ == "__main__":
    main()
