"""Benchmark of the MuJoCo plant: plant-only against closed-loop steps per second.

Closed loop is ``cbmc.runner.episode.run_episode`` on the three pouring phases of
``motionframes/pour.yaml`` (default bounds), a half-full cup of the scene's default liquid
(batter) unless told otherwise: each step = observe + sequencer/controller +
plant step (1 ms) with particle bookkeeping and event detection. Plant-only replays the very
commands the closed loop sent, open loop, on a fresh copy of the same scene, so both see the
same motion and contacts and the ratio isolates what control costs (a constant command would
pour nothing and step faster). Both run in this process, ``--rounds`` times each; the fastest
run of each gives the steps/s; ``overhead_ratio`` is the median over rounds of closed-loop
steps/s / plant-only steps/s within a round. Prints one JSON object.

    python benchmarks/plant.py --json --fill 0.5 [--solver daqp]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from cbmc import load_motion_frame, motionframes
from cbmc.qp import DEFAULT_SOLVER
from cbmc.robots.plant import PouringPlant
from cbmc.robots.scene import SceneConfig, build_scene
from cbmc.runner.episode import run_episode


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--fill", type=float, default=0.5, help="liquid volume / capacity")
    parser.add_argument("--seconds", type=float, default=12.0, help="simulated time")
    parser.add_argument("--solver", default=DEFAULT_SOLVER)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()

    config = SceneConfig(fill=args.fill, cup_xy=(0.45, -0.2))
    frame = load_motion_frame(motionframes.directory() / "pour.yaml").bind({}, use_defaults=True)
    # warm-up, untimed: the cup's level-surface table and the compiled kernels are made once
    # per process, not per episode
    run_episode(frame, config, solver=args.solver, max_time_s=0.2, settle_s=0.0)

    # each round: the closed loop, then its commands replayed on the plant alone; the ratio
    # of a round compares two runs seconds apart (the machine's load drifts between rounds)
    closed_runs: list[float] = []
    plant_runs: list[float] = []
    for _ in range(args.rounds):
        commands: list[np.ndarray] = []
        start = time.perf_counter()
        result = run_episode(
            frame,
            config,
            solver=args.solver,
            max_time_s=args.seconds,
            settle_s=0.0,
            recorder=lambda plant, c, log=commands: log.append(c.copy()),
        )
        closed_runs.append(time.perf_counter() - start)
        replay = PouringPlant(build_scene(config))
        start = time.perf_counter()
        for c_dot in commands:
            replay.step(c_dot)
        plant_runs.append(time.perf_counter() - start)
    closed_s, plant_s = min(closed_runs), min(plant_runs)
    ratios = [p / c for c, p in zip(closed_runs, plant_runs, strict=True)]

    steps = len(commands)
    closed, plant_only = steps / closed_s, steps / plant_s
    print(
        json.dumps(
            {
                "fill": args.fill,
                "liquid": config.liquid_spec.name,
                "particles": result.particles.total,
                "solver": args.solver,
                "steps": steps,
                "plant_steps_per_s": round(plant_only, 1),
                "closed_loop_steps_per_s": round(closed, 1),
                "overhead_ratio": round(float(np.median(ratios)), 3),
                "overhead_ratio_rounds": [round(r, 3) for r in ratios],
                "overhead_ratio_fastest": round(closed / plant_only, 3),
                "control_us_per_step": round((closed_s - plant_s) / steps * 1e6, 1),
                "phases_reached": [r.name for r in result.timeline],
                "poured_particles": result.particles.poured,
                "poured_particles_replay": replay.counts().poured,
            },
            indent=None if args.json else 2,
        )
    )


if __name__ == "__main__":
    main()
