"""Benchmark of one online GMR update on a PHMM (paper 004): ``StreamedGMR.step`` (the
forward variable advanced with the F/T, then the regression of the command), what the
streamed PHMM learner does every control cycle. A model of 5 states over [F/T (6); command
(1)] fitted on synthetic left-right demonstrations; the step replays one held-out
demonstration. Prints one JSON object (median and p99 [us]).

    python benchmarks/gmr.py [--steps 20000] [--states 5]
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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--states", type=int, default=5)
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
                "machine": platform.processor() or platform.machine(),
            }
        )
    )


if __name__ == "__main__":
    main()
