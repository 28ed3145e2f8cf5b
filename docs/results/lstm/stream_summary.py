"""Per container of a ledger (``episodes.jsonl``, e.g. ``stream_guard.py``'s): the pours,
the mean |error| and the mean signed error over the pours the skill ended, the mean spill
[ml] and the particles spilled over every pour, the timeouts, how long the stream guard
held the tilt (``stream_limited_s``, mean [s]), and the mean |error| of the similar five
(Table I without paper 002's cup, the headline's ``similar_mean_abs_error_ml``).

    python docs/results/lstm/stream_summary.py \\
        docs/results/lstm/stream-guard/table1-onset-fix/episodes.jsonl \\
        docs/results/lstm/stream-guard/table1-onset-fix/summary.json
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from statistics import mean

from cbmc.robots.liquid import LIQUIDS
from cbmc.runner.evaluation.campaign import read_ledger
from cbmc.runner.evaluation.pours import SIMILAR


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("ledger")
    parser.add_argument("out")
    args = parser.parse_args()
    lines = list(read_ledger(Path(args.ledger)).values())
    particle_ml = LIQUIDS["water"].particle_volume_m3 * 1e6
    by: dict[str, dict[str, float]] = {}
    for c in sorted({line["container"] for line in lines}):
        these = [line for line in lines if line["container"] == c]
        ended = [line for line in these if line["ok"]]
        spilled = sum(line["spilled_ml"] for line in these)
        by[c] = {
            "pours": len(these),
            "mean_abs_error_ml": round(mean(abs(x["error_ml"]) for x in ended), 2),
            "mean_error_ml": round(mean(x["error_ml"] for x in ended), 2),
            "mean_spilled_ml": round(spilled / len(these), 2),
            "spilled_particles": round(spilled / particle_ml),
            "timed_out": len(these) - len(ended),
            "mean_stream_limited_s": round(mean(x.get("stream_limited_s", 0.0) for x in these), 2),
        }
    five = [by[c]["mean_abs_error_ml"] for c in SIMILAR[1:] if c in by]
    summary = {
        "made_by": f"python docs/results/lstm/stream_summary.py {args.ledger} {args.out}",
        "similar_mean_abs_error_ml": round(mean(five), 2) if len(five) == 5 else None,
        "by_container": by,
    }
    Path(args.out).write_text(json.dumps(summary, indent=1) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
