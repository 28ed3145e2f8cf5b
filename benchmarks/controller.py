"""Benchmark of one control cycle of the Panda in pouring phase 1 (paper 002 eq. 15).

A cycle is ``PhaseController.compute``: kinematics update + task Jacobians (six rows: the
world components of e1 and e3) + QP update + solve + the hard-limit guard, on the fused path
(the default) and, as ``<solver>:per-row``, on the per-row NumPy path; ``daqp:joint-margin``
adds seven joint-margin rows (``cbmc.tasks.JointMargin``) to the fused path (another QP:
its commands differ from the others by what the rows ask). Every solver
replays the same recorded closed-loop observation sequence (the arm converging from several
starts), so warm starts see realistic cycle-to-cycle changes and all solvers see the same
inputs. Rounds alternate the solvers to spread machine noise. ``set_bounds_us`` is the
median cost of one in-place bound write (``PhaseController.write_bounds``, what a streamed
learner or monitor does every cycle), beside the velocity-limit write and the validated
``set_task_bounds``. Prints one JSON object.

    python benchmarks/controller.py --json [--cycles 5000] [--rounds 3]
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from collections.abc import Callable

import numpy as np

from cbmc import (
    JointMargin,
    Observation,
    PhaseController,
    Pose,
    PouringTasks,
    TaskConstraint,
    VelocityLimits,
)
from cbmc.qp import DEFAULT_SOLVER, QPBackend, SolveOutcome
from cbmc.robots import PinocchioArm, load_arm
from cbmc.robots.containers import container

STARTS = [
    np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8]),
    np.array([0.4, 0.1, -0.3, -1.8, 0.2, 1.7, 0.3]),
    np.array([-0.5, -0.6, 0.4, -2.5, -0.3, 2.3, 1.2]),
]
MAKER = Pose(np.eye(3), np.array([0.5, 0.1, 0.25]))

CUP_H = container("paper002-cup").height_m  # paper 002's cup [m]


def phase1(
    arm: PinocchioArm, solver: str, fused: bool = True, margin: bool = False
) -> PhaseController:
    """Phase 1's six rows; with ``margin``, seven joint-margin rows after them (0.3 rad,
    weight 0.1: as docs/results/lstm/reach/pour-stream-margin.yaml's)."""
    tasks = PouringTasks.build("cup", "maker", CUP_H)
    lower = [-0.01, -0.01, 0.20, -0.005, -0.005, 0.105]
    upper = [0.01, 0.01, 0.22, 0.005, 0.005, CUP_H]
    rows = tasks.components("e1") + tasks.components("e3")
    constraints = [
        TaskConstraint(task, lo, hi) for task, lo, hi in zip(rows, lower, upper, strict=True)
    ]
    if margin:
        joints = JointMargin(*(tuple(limit) for limit in arm.position_limits))
        constraints.append(TaskConstraint(joints, 0.3, 10.0, weight=0.1))
    limits = VelocityLimits("cup", (-0.5, 0.5), (-1.0, 1.0))
    return PhaseController(arm, constraints, limits, solver=solver, fused=fused)


def record_observations(
    arm: PinocchioArm, cycles: int
) -> tuple[list[Observation], list[np.ndarray]]:
    """Closed loop with the exact DAQP solution; returns observations and commands."""
    reference = phase1(arm, "daqp")
    observations, commands = [], []
    per_start = cycles // len(STARTS)
    for start in STARTS:
        q = start.copy()
        for _ in range(per_start):
            observation = Observation(q.copy(), {"maker": MAKER})
            c_dot, _ = reference.compute(observation)
            observations.append(observation)
            commands.append(np.array(c_dot))
            q = arm.integrate(q, c_dot, 0.001)
    return observations, commands


def time_solver(
    arm: PinocchioArm, variant: str, observations: list[Observation]
) -> tuple[np.ndarray, list]:
    """``variant``: a solver name, ``<solver>:per-row`` for the per-row NumPy path, or
    ``<solver>:joint-margin`` with the joint-margin rows (fused path)."""
    solver = variant.removesuffix(":per-row").removesuffix(":joint-margin")
    fused, margin = not variant.endswith(":per-row"), variant.endswith(":joint-margin")
    controller = phase1(arm, solver, fused=fused, margin=margin)
    seconds = np.empty(len(observations))
    commands = []
    for i, observation in enumerate(observations):
        start = time.perf_counter()
        c_dot, _ = controller.compute(observation)
        seconds[i] = time.perf_counter() - start
        commands.append(c_dot)
    return seconds, commands


class _ZeroBackend(QPBackend):
    """Returns s = 0 at once: timing a cycle with it gives the controller's own cost (task
    functions, bounds, guard) without any solver."""

    name = "zero"

    def solve(self) -> tuple[np.ndarray, SolveOutcome]:
        return np.zeros(self.qp.n), SolveOutcome.SOLVED


def controller_overhead_us(
    arm: PinocchioArm, observations: list[Observation], fused: bool = True, margin: bool = False
) -> float:
    controller = phase1(arm, "daqp", fused, margin)
    controller.backend = _ZeroBackend(controller.qp)
    seconds = []
    for observation in observations:
        start = time.perf_counter()
        controller.compute(observation)
        seconds.append(time.perf_counter() - start)
    return round(float(np.median(seconds)) * 1e6, 2)


def per_call_us(call: Callable[[int], object], batches: int = 200, per_batch: int = 100) -> float:
    """Median over ``batches`` of the mean time of ``per_batch`` calls ``call(i)`` [us]."""
    seconds = np.empty(batches)
    for b in range(batches):
        start = time.perf_counter()
        for i in range(per_batch):
            call(i)
        seconds[b] = (time.perf_counter() - start) / per_batch
    return round(float(np.median(seconds)) * 1e6, 3)


def bound_write_us(arm: PinocchioArm) -> dict[str, float]:
    """Per-call cost of the in-place bound writes a streamed learner makes every cycle: one
    constraint's [g_l, g_u] (``write_bounds``, numbers: a tilt band moving each call), the
    velocity limits (``write_velocity_limits``) and, for comparison, the validated
    ``set_task_bounds``."""
    controller = phase1(arm, "daqp")
    rows = controller.rows(5)  # e3_z, the tilt row
    lows = [float(v) for v in np.linspace(0.09, 0.105, 100)]
    highs = [v + 0.003 for v in lows]
    speeds = [float(v) for v in np.linspace(0.2, 0.5, 100)]
    result = {
        "set_bounds_us": per_call_us(lambda i: controller.write_bounds(rows, lows[i], highs[i])),
        "set_velocity_limits_us": per_call_us(
            lambda i: controller.write_velocity_limits(-speeds[i], speeds[i])
        ),
        "set_task_bounds_validated_us": per_call_us(
            lambda i: controller.set_task_bounds(5, lows[i], highs[i]), batches=50
        ),
    }
    assert controller.refused_writes == 0
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print JSON (the only output)")
    parser.add_argument("--cycles", type=int, default=6000)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--oneshot-cycles", type=int, default=600)
    args = parser.parse_args()

    arm = load_arm("panda")
    arm.add_frame("cup", "tool", (0.0, 0.0, 0.05))
    observations, reference = record_observations(arm, args.cycles)
    solvers = ["osqp", "daqp", "proxqp", "daqp:per-row", "osqp:per-row", "daqp:joint-margin"]
    samples: dict[str, list[np.ndarray]] = {name: [] for name in solvers}
    errors: dict[str, float] = {}
    for round_index in range(args.rounds):
        for name in solvers[round_index % len(solvers) :] + solvers[: round_index % len(solvers)]:
            seconds, commands = time_solver(arm, name, observations)
            samples[name].append(seconds)
            errors[name] = max(
                float(np.max(np.abs(c - r))) for c, r in zip(commands, reference, strict=True)
            )
    oneshot, _ = time_solver(arm, "qpsolvers:osqp", observations[: args.oneshot_cycles])
    result = {
        "cycles": len(observations),
        "rounds": args.rounds,
        "default": DEFAULT_SOLVER,
        "solvers": {
            name: {
                "median_us": round(float(np.median(np.concatenate(s))) * 1e6, 2),
                "p99_us": round(float(np.percentile(np.concatenate(s), 99)) * 1e6, 2),
                "max_abs_diff_to_daqp_rad_s": float(f"{errors[name]:.3g}"),
            }
            for name, s in samples.items()
        },
        "oneshot_qpsolvers_osqp_median_us": round(float(np.median(oneshot)) * 1e6, 2),
        "controller_without_solver_median_us": controller_overhead_us(arm, observations),
        "controller_without_solver_per_row_median_us": controller_overhead_us(
            arm, observations, fused=False
        ),
        "controller_without_solver_joint_margin_median_us": controller_overhead_us(
            arm, observations, margin=True
        ),
        **bound_write_us(arm),
        "machine": f"{platform.machine()} {platform.python_implementation()} "
        f"{platform.python_version()}",
    }
    print(json.dumps(result, indent=None if args.json else 2))


if __name__ == "__main__":
    main()
