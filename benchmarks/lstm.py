"""Benchmark of one update of paper 000's peephole LSTM skill at its 60 Hz: the network's
step alone (``PeepholeCell.step_floats``, as the skill calls it: 16 units, 6 inputs, numpy,
no torch) and the whole ``PouringLSTM.update`` the loop calls (sensors read, tilt and tared
scale, the step, the bounds it streams: ``cbmc.learners.tilt_stream``). Weights: a file
(``--weights``, e.g. docs/results/lstm/learners/m0.npz) or random ones; the inputs replay a
tilt-and-pour trajectory (the skill's finish off, so that the network is asked at every
update, as while it pours). ``skill_update``: the update as the LSTM runs in
``pour-stream.yaml``, the cup's height streamed too (``cbmc.learners.lip_height``);
``skill_update_frame_height``: without it, the frame's height held;
``skill_update_stream_guard``: the first with the stream guard
(``cbmc.learners.stream_guard``, ``stream_guard=True``: theta_max found by its scan and
bisection every update); ``parts``: two pieces of the first, the streamed bounds
(``TiltStream.values``, the lip height included) and the lip height alone
(``LipHeight.step``). Prints one JSON object (median and p99 [us]).

    python benchmarks/lstm.py [--steps 20000] [--weights FILE]
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from cbmc.learners.lip_height import LipHeight
from cbmc.learners.lstm import PeepholeCell, load_weights, random_weights
from cbmc.learners.lstm_skill import PouringLSTM
from cbmc.learners.scale_skill import LOW_POUR
from cbmc.learners.tilt_stream import TiltStream, stream_rows

STREAMED = {f"drink-1/{row}": "tilt" for row in stream_rows()}  # as pour-stream.yaml's pour


def _timed(call: Callable[[Any], Any], inputs: list[Any], steps: int) -> np.ndarray:
    """[us] per ``call(input)``, cycling through ``inputs`` for ``steps`` calls."""
    times = np.empty(steps)
    for k in range(steps):
        x = inputs[k % len(inputs)]
        start = time.perf_counter_ns()
        call(x)
        times[k] = (time.perf_counter_ns() - start) / 1000.0
    return times


def _stats(times: np.ndarray) -> dict[str, float]:
    return {
        "median_us": round(float(np.median(times)), 2),
        "p99_us": round(float(np.percentile(times, 99)), 2),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--weights", help="an LSTM weights file (default: random weights)")
    args = parser.parse_args()
    weights = load_weights(args.weights) if args.weights else random_weights(seed=0)
    tilts = np.radians(np.concatenate([np.linspace(0, 70, 300), np.linspace(70, 0, 200)]))
    volumes = np.concatenate([np.zeros(150), np.linspace(0, 120, 200), np.full(150, 120.0)])

    cell = PeepholeCell(weights)
    inputs = [  # a tuple, as the skill passes them
        (float(t), float(v), 0.108, 20.0, 500.0, 120.0) for t, v in zip(tilts, volumes, strict=True)
    ]
    step = getattr(cell, "step_floats", cell.step)  # a package before it had step only
    step_times = _timed(step, inputs, args.steps)

    samples = []
    for k, (t, v) in enumerate(zip(tilts, volumes, strict=True)):
        c, s = math.cos(t), math.sin(t)
        rotation = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
        samples.append({"cup_rotation": rotation, "scale_kg": 0.3 + v * 1e-3, "time_s": k / 60})
    cup = {  # paper 002's cup, as cbmc.runner.drinks.learner_context tells it
        "cup_height_m": 0.108,
        "lip_radius_m": 0.05,
        "kappa_1_m": 20.0,
        "volume_ml": 500.0,
        "v_desired_ml": 120.0,
        "density_kg_m3": 1000.0,
        "outer_radius_m": 0.054,
        "shoulder_m": 0.108,
        "inner_wall": ((0.0, 0.05), (0.104, 0.05)),
        "glass_radius_m": 0.04,
    }
    updates = {}
    variants = (
        ("skill_update", True, False),
        ("skill_update_frame_height", False, False),
        ("skill_update_stream_guard", True, True),
    )
    for name, low, guard in variants:
        # the network asked every update
        skill = PouringLSTM(pour_low=low, finish_share=None, stream_guard=guard)
        skill.weights_ = weights
        skill.reset(cup)
        skill.begin_phase("drink-1", STREAMED)
        updates[name] = _stats(_timed(skill.update, samples, args.steps))
    # the parts of the update with the height row: the stream as the skill builds it
    height = LipHeight.of(0.108, 0.05, 20.0, cup["outer_radius_m"], cup["shoulder_m"])
    stream = TiltStream(0.108, 0.05, lip_short_m=LOW_POUR["lip_short_m"], lip_height=height)
    stream.begin("drink-1", STREAMED, "tilt")
    axes = [s["cup_rotation"][:, 2].tolist() for s in samples]

    def stream_values(axis: list[float]) -> Any:
        stream.observe_axis(axis)
        stream.advance(0.3, 1 / 60)
        return stream.values()

    updates["parts"] = {
        "stream_values": _stats(_timed(stream_values, axes, args.steps)),
        "lip_height_step": _stats(
            _timed(lambda a: height.step(a, -0.05, 1 / 60), axes, args.steps)
        ),
    }
    print(
        json.dumps(
            {
                "benchmark": "peephole LSTM skill update (paper 000)",
                "weights": args.weights or "random",
                "hidden": weights.hidden,
                "steps": args.steps,
                "cell_step": _stats(step_times),
                **updates,  # with the low pour's height row, and with the frame's height
                "goal_us": 20.0,
                "python": platform.python_version(),
                "machine": platform.machine(),
            },
            indent=1,
        )
    )


if __name__ == "__main__":
    main()
