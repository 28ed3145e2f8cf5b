"""Benchmark of one online GMR update on a PHMM (paper 004): ``StreamedGMR.step`` (the
forward variable advanced with the F/T, then the regression of the command), what the
streamed PHMM learner does every update. A model of 5 states over [F/T (6); command (1)]
fitted on synthetic left-right demonstrations; the step replays one held-out demonstration.
Then the whole update of a drinks learner (``cbmc.learners.tilt_gmr``: filter, features,
forward variable, regression, the bounds it streams) of the campaign's ``--condition``
(default ``phmm``, the paper's), fitted as ``cbmc evaluate --learner phmm`` fits it and fed
the F/T of its own demonstrations. Prints one JSON object (median and p99 [us]).

    python benchmarks/gmr.py [--steps 20000] [--states 5] [--condition phmm]
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import numpy as np

from cbmc.learners.phmm import PHMM


def _demonstrations(n: int, states: int, rng: np.random.Generator) -> tuple[list, list]:
    centres = rng.normal(size=(states, 7))
    slopes = rng.normal(size=(states, 7, 1))
    sequences, thetas = [], []
    for _ in range(n):
        theta = rng.uniform(-1.0, 1.0, 1)
        parts = [
            centres[i] + slopes[i] @ theta + 0.1 * rng.normal(size=(rng.integers(30, 60), 7))
            for i in range(states)
        ]
        sequences.append(np.vstack(parts))
        thetas.append(theta)
    return sequences, thetas


def _learner_update_us(steps: int, condition: str) -> np.ndarray:
    """[us] per ``TiltRateGMR.update`` of the campaign condition's learner over its
    demonstrations' F/T."""
    from cbmc.learners.tilt_gmr import FT_CHANNELS
    from cbmc.runner.evaluation.drinks import fit_learner

    learner = fit_learner(condition)
    pours = [p for p in _drinks() if p.name in set(learner.demonstrations_)]
    ft = np.vstack([np.column_stack([p.channel(c) for c in FT_CHANNELS]) for p in pours])
    learner.reset({"cup_height_m": 0.108, "lip_radius_m": 0.05})
    learner.begin_phase("drink-1", {"drink-1/wait": "tilt", "drink-1/cup-top-above-bottom": "tilt"})
    upright = np.eye(3)
    times = np.empty(steps)
    for k in range(steps):
        sample = {"wrist_ft": ft[k % len(ft)], "cup_rotation": upright}
        start = time.perf_counter_ns()
        learner.update(sample)
        times[k] = (time.perf_counter_ns() - start) / 1000.0
    return times


def _drinks() -> list:
    from cbmc.data import drinks_set
    from cbmc.learners.sequence_set import read_sequence_set

    return read_sequence_set(drinks_set()).pours


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--states", type=int, default=5)
    parser.add_argument(
        "--condition", default="phmm", help="the drinks campaign's condition whose learner runs"
    )
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    sequences, thetas = _demonstrations(6, args.states, rng)
    model = PHMM(args.states, n_params=1).fit(sequences, thetas)
    regressor = model.regressor(thetas[0], inputs=range(6), outputs=[6])
    inputs = sequences[0][:, :6]
    times = np.empty(args.steps)
    for k in range(args.steps):
        if k % len(inputs) == 0:
            regressor.reset()
        x = inputs[k % len(inputs)]
        start = time.perf_counter_ns()
        regressor.step(x)
        times[k] = (time.perf_counter_ns() - start) / 1000.0
    learner_times = _learner_update_us(args.steps, args.condition)
    print(
        json.dumps(
            {
                "benchmark": "streamed GMR step (PHMM, paper 004)",
                "states": args.states,
                "inputs": 6,
                "outputs": 1,
                "steps": args.steps,
                "median_us": round(float(np.median(times)), 2),
                "p99_us": round(float(np.percentile(times, 99)), 2),
                "learner_condition": args.condition,
                "learner_update_median_us": round(float(np.median(learner_times)), 2),
                "learner_update_p99_us": round(float(np.percentile(learner_times, 99)), 2),
                "machine": platform.processor() or platform.machine(),
            }
        )
    )


if __name__ == "__main__":
    main()
