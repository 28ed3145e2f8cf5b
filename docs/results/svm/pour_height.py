"""How high the cup pours over the maker, against what the large pours spill: the
evaluation's tasks of ``--seeds`` with p of at least ``--min-p`` ml, each poured by
``svm-volume``'s first choice (the committed planners) from the shipped frame with the cup's
bottom held at each height band over the maker (the frame's ``cup-bottom-above-maker`` rows
of the carry and the pour), on ``--pours`` scene seeds per task (the campaign's tries'
scenes). Spill is counted from the particles, as the campaign does.

    python docs/results/svm/pour_height.py docs/results/svm/pour-height.json --workers 2
"""

from __future__ import annotations

import argparse
import itertools
import json
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

HEIGHTS_M = ((0.10, 0.12), (0.08, 0.10))
"""The bands of the cup bottom's height over the maker's top [m]: before, and shipped."""
SHIPPED_ROW = "bounds: {learn: [0.08, 0.10]}"
PLANNERS = Path(__file__).with_name("learners") / "planners.joblib"


def frame_text(height: tuple[float, float]) -> str:
    """The shipped turntable frame with the cup's bottom held in ``height`` [m]."""
    from cbmc.runner.turntable import default_frame

    text = default_frame().read_text(encoding="utf-8")
    if text.count(SHIPPED_ROW) != 2:
        raise SystemExit(f"the shipped frame no longer holds two rows {SHIPPED_ROW!r}")
    return text.replace(SHIPPED_ROW, f"bounds: {{learn: [{height[0]:.2f}, {height[1]:.2f}]}}")


def pour(job: tuple[tuple[int, int, int], tuple[float, float], int]) -> dict[str, Any]:
    import joblib

    from cbmc.learners.tilt_profile import TiltProfile
    from cbmc.motion_frame import parse_motion_frame
    from cbmc.runner.evaluation.svm import eval_task
    from cbmc.runner.turntable import run_turntable_pour

    (seed, speed_index, index), height, k = job
    planner = joblib.load(PLANNERS)["svm"]
    frame = parse_motion_frame(frame_text(height)).bind({}, use_defaults=True)
    task = eval_task(seed, speed_index, index)
    context = task.context()
    outcome = run_turntable_pour(
        frame,
        task.attempt(k),
        None,
        plan=lambda left_s: TiltProfile.of(planner.plan_volume(context, left_s)),
    )
    return {
        "task": [seed, speed_index, index],
        "p_ml": task.p_ml,
        "v_rad_s": task.v_rad_s,
        "fill": task.fill,
        "height_m": list(height),
        "scene": k,
        **outcome.to_dict(),
    }


def main() -> None:
    from cbmc.runner.evaluation.svm import SPEEDS, eval_task
    from cbmc.runner.turntable import SPILL_TOLERANCE_ML

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out")
    parser.add_argument("--seeds", default="2,3")
    parser.add_argument("--tasks", type=int, default=10, help="per speed, as the campaign")
    parser.add_argument("--min-p", type=float, default=230.0)
    parser.add_argument("--pours", type=int, default=2)
    parser.add_argument("--workers", type=int, default=1)
    args = parser.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    tasks = [
        (seed, si, i)
        for seed in seeds
        for si in range(len(SPEEDS))
        for i in range(args.tasks)
        if eval_task(seed, si, i).p_ml >= args.min_p
    ]
    jobs = list(itertools.product(tasks, HEIGHTS_M, range(args.pours)))
    with ProcessPoolExecutor(args.workers) as pool:
        pours = list(pool.map(pour, jobs))
    by_height = []
    for height in HEIGHTS_M:
        mine = [p for p in pours if tuple(p["height_m"]) == height]
        by_height.append(
            {
                "height_m": list(height),
                "pours": len(mine),
                "successes": sum(p["success"] for p in mine),
                "spilling_over_tolerance": sum(p["spilled_ml"] > SPILL_TOLERANCE_ML for p in mine),
                "mean_spilled_ml": round(sum(p["spilled_ml"] for p in mine) / len(mine), 2),
                "max_spilled_ml": max(p["spilled_ml"] for p in mine),
            }
        )
    result = {
        "made_by": "python docs/results/svm/pour_height.py "
        + " ".join(
            [
                args.out,
                "--seeds",
                args.seeds,
                "--min-p",
                str(args.min_p),
                "--pours",
                str(args.pours),
                "--workers",
                str(args.workers),
            ]
        ),
        "tasks": len(tasks),
        "by_height": by_height,
        "pours": pours,
    }
    Path(args.out).write_text(json.dumps(result, indent=1) + "\n", encoding="utf-8")
    print(json.dumps(by_height))


if __name__ == "__main__":
    main()
