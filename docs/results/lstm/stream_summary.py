"""Per container of a ledger (``episodes.jsonl``, e.g. ``stream_guard.py``'s): the campaign's
own statistics (``cbmc.runner.evaluation.pours.pour_stats``: mean |error|, mean signed error,
timeouts over the pours the skill ended) and beside them the mean spill [ml] and the
particles spilled over every pour and how long the stream guard held the tilt
(``stream_limited_s``, mean [s]); and the similar five's mean |error| (Table I without
paper 002's cup, the headline's ``similar_mean_abs_error_ml``, ``mean_over``).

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
from cbmc.runner.evaluation.pours import SIMILAR, by_container, mean_over


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("ledger")
    parser.add_argument("out")
    args = parser.parse_args()
    lines = list(read_ledger(Path(args.ledger)).values())
    particle_ml = LIQUIDS["water"].particle_volume_m3 * 1e6
    model = lines[0]["name"].rsplit("_", 2)[0]  # the pours' model name (m0)
    by = by_container(lines, model)
    for c, stats in by.items():
        these = [line for line in lines if line["container"] == c]
        spilled = sum(line["spilled_ml"] for line in these)
        stats.update(
            mean_spilled_every_pour_ml=round(spilled / len(these), 2),
            spilled_particles=round(spilled / particle_ml),
            mean_stream_limited_s=round(mean(x.get("stream_limited_s", 0.0) for x in these), 2),
        )
    summary = {
        "made_by": f"python docs/results/lstm/stream_summary.py {args.ledger} {args.out}",
        "similar_mean_abs_error_ml": mean_over(by, SIMILAR[1:], "mean_abs_error_ml"),
        "by_container": by,
    }
    Path(args.out).write_text(json.dumps(summary, indent=1) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
