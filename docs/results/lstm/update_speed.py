"""The 60 Hz update before and after a change, measured in one run: ``benchmarks/lstm.py``
run in turn with a copy of the package from before (``--before``: a folder on
PYTHONPATH, e.g. ``pip install --no-deps --target /tmp/before .`` at the older commit) and
with the package imported as it is installed now, ``--runs`` times each, interleaved (the
machine's load falls on both alike). Writes OUT: each run's medians and their medians.

    python docs/results/lstm/update_speed.py /tmp/before docs/results/lstm/update-speed.json
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).parent
BENCHMARK = HERE.parents[2] / "benchmarks" / "lstm.py"
FIGURES = ("cell_step", "skill_update", "skill_update_frame_height")


def cpu_model() -> str:
    """The machine's CPU as /proc/cpuinfo names it (Linux), else ``platform.processor()``."""
    info = Path("/proc/cpuinfo")
    if info.is_file():
        for line in info.read_text(encoding="utf-8").splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    return platform.processor()


def run_once(pythonpath: str | None) -> dict[str, float]:
    env = dict(os.environ)
    env.pop("PYTHONPATH", None)
    if pythonpath:
        env["PYTHONPATH"] = pythonpath
    done = subprocess.run(
        [sys.executable, str(BENCHMARK), "--weights", str(HERE / "learners" / "m0.npz")],
        capture_output=True,
        text=True,
        env=env,
        check=True,
    )
    report = json.loads(done.stdout)
    return {f: report[f]["median_us"] for f in FIGURES}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("before", help="a folder holding the older package (cbmc/)")
    parser.add_argument("out")
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--before-commit", default="", help="the older package's commit")
    parser.add_argument("--after-commit", default="", help="the package's commit now")
    args = parser.parse_args()
    if not (Path(args.before) / "cbmc").is_dir():
        sys.exit(f"update_speed.py: {args.before} holds no cbmc package")
    runs: dict[str, list[dict[str, float]]] = {"before": [], "after": []}
    for k in range(args.runs):
        runs["before"].append(run_once(args.before))
        runs["after"].append(run_once(None))
        print(f"run {k + 1}/{args.runs}: {runs['before'][-1]} -> {runs['after'][-1]}", flush=True)
    medians = {
        side: {f: round(statistics.median(r[f] for r in rs), 2) for f in FIGURES}
        for side, rs in runs.items()
    }
    report = {
        "made_by": "python docs/results/lstm/update_speed.py BEFORE OUT"
        " --before-commit B --after-commit A",
        "benchmark": "benchmarks/lstm.py --weights docs/results/lstm/learners/m0.npz",
        "before_commit": args.before_commit,
        "after_commit": args.after_commit,
        "cpu": cpu_model(),
        "cpus": os.cpu_count(),
        "unit": "us, the median of each run's median",
        "median": medians,
        "after_over_before": {
            f: round(medians["after"][f] / medians["before"][f], 3) for f in FIGURES
        },
        "runs": runs,
    }
    Path(args.out).write_text(json.dumps(report, indent=1) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
