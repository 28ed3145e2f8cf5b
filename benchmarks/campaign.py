"""Benchmark of evaluation campaigns: episodes per minute with 1 and with 2 workers.

Runs the ``learned`` condition (random forest fitted on the shipped table, recording on, as
``cbmc evaluate`` does) on the evaluation's own contexts (``"fills": "mixed"``: each episode's
fill drawn from 20-100 % as in ``cbmc evaluate``; ``--fill F`` fixes it instead), first with
``--workers 1`` then with ``--workers 2``, in one run, each in a fresh temporary folder; both
start from the same first context (2 workers run twice as many episodes). Prints one JSON
object with episodes/min per worker count and the projected wall time of 200 episodes
(target: within 15 minutes on 2 cores).

    python benchmarks/campaign.py --json [--episodes 4] [--fill 0.5]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from cbmc.runner.evaluation.campaign import Campaign
from cbmc.runner.evaluation.evaluate import default_frame, default_table, train


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=4, help="episodes per worker count")
    parser.add_argument(
        "--fill", type=float, default=None, help="one fill for every episode (default: mixed)"
    )
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    fill = args.fill
    results: dict[str, object] = {"fills": "mixed" if fill is None else fill}
    with tempfile.TemporaryDirectory() as tmp:
        model = Path(tmp) / "rf.joblib"
        train("rf", default_table(), model)
        for workers in (1, 2):
            out = Path(tmp) / f"w{workers}"
            campaign = Campaign(
                out,
                default_frame(),
                {"learner": model},
                ["learned"],
                episodes=args.episodes * workers,
                fill=fill,
            )
            start = time.perf_counter()
            lines = campaign.run(workers=workers)
            wall = time.perf_counter() - start
            rate = len(lines) / wall * 60.0
            results[f"workers_{workers}"] = {
                "episodes": len(lines),
                "wall_s": round(wall, 1),
                "episodes_per_min": round(rate, 2),
                "mean_task_time_s": round(sum(x["task_time_s"] for x in lines) / len(lines), 2),
                "mean_fill": round(sum(x["fill"] for x in lines) / len(lines), 3),
                "projected_200_episodes_min": round(200 / rate, 1),
            }
    print(json.dumps(results, indent=None if args.json else 2))


if __name__ == "__main__":
    main()
