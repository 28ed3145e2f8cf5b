"""A controller demo on the kinematic Panda: pouring phase 1 of paper 002 (move the cup above
the pancake maker, upright), integrated kinematically at 1 kHz, printing the convergence.

This is the main job until the MuJoCo plant lands (issue 4). It imports ``robots`` and so
belongs to the runner layer, not to the controller core.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass
from typing import TextIO

import numpy as np

from cbmc.constraints import TaskConstraint, VelocityLimits
from cbmc.controller import Observation, PhaseController
from cbmc.kinematics import Pose
from cbmc.tasks.pouring import PAPER_CUP_HEIGHT_M, PouringTasks

# A comfortable Panda configuration [rad]; the cup is attached so that it is upright here.
START_Q = np.array([0.0, -0.4, 0.0, -2.2, 0.0, 1.8, 0.785])
CUP_IN_HAND_M = (0.0, 0.0, 0.05)  # cup-frame origin (bottom centre) relative to the TCP


@dataclass(frozen=True)
class DemoResult:
    converged: bool
    time_s: float
    cycles: int
    median_cycle_us: float
    final_e: np.ndarray


def phase1_constraints(tasks: PouringTasks, height_m: tuple[float, float]) -> list[TaskConstraint]:
    """Phase 1 of paper 002: cup bottom above the maker (e1), cup upright (e3)."""
    e1x, e1y, e1z = tasks.components("e1")
    e3x, e3y, e3z = tasks.components("e3")
    h = PAPER_CUP_HEIGHT_M
    return [
        TaskConstraint(e1x, -0.01, 0.01, name="cup-bottom-over-maker-x"),
        TaskConstraint(e1y, -0.01, 0.01, name="cup-bottom-over-maker-y"),
        TaskConstraint(e1z, *height_m, name="cup-bottom-above-maker"),
        TaskConstraint(e3x, -0.005, 0.005, name="cup-upright-x"),
        TaskConstraint(e3y, -0.005, 0.005, name="cup-upright-y"),
        TaskConstraint(e3z, 0.99 * h, h, name="cup-upright-z"),
    ]


def run_demo(
    solver: str = "osqp",
    seed: int = 0,
    duration_s: float = 10.0,
    dt: float = 0.001,
    out: TextIO = sys.stdout,
) -> DemoResult:
    from robots import load_arm

    rng = np.random.default_rng(seed)
    arm = load_arm("panda")
    arm.update(START_Q)
    tool_rotation, _ = arm.frame_pose("tool")
    arm.add_frame("cup", "tool", CUP_IN_HAND_M, rotation=tool_rotation.T)
    arm.update(START_Q)
    _, cup_start = arm.frame_pose("cup")
    maker = Pose(np.eye(3), cup_start + np.array([*rng.uniform(-0.15, 0.15, 2), -0.25]))
    tasks = PouringTasks.build("cup", "maker")
    controller = PhaseController(
        arm,
        phase1_constraints(tasks, (0.20, 0.22)),
        VelocityLimits("cup", linear=(-0.3, 0.3), angular=(-1.0, 1.0)),
        solver=solver,
        dt=dt,
        name="move-above-maker",
    )
    lower = np.array([c.lower_array[0] for c in controller.constraints])
    upper = np.array([c.upper_array[0] for c in controller.constraints])
    print(f"maker top centre at {np.round(maker.translation, 3)} m; solver {solver}", file=out)
    print(f"{'t [s]':>6} {'e1 [m]':>26} {'e3 [m]':>26} {'|c_dot|':>8}  status", file=out)
    q = START_Q.copy()
    cycle_s: list[float] = []
    steps = int(round(duration_s / dt))
    converged_at = math.nan
    c_dot = np.zeros(arm.nv)
    for step in range(steps + 1):
        observation = Observation(q, {"maker": maker})
        start = time.perf_counter()
        c_dot, status = controller.compute(observation)
        cycle_s.append(time.perf_counter() - start)
        e = controller.task_values
        inside = bool(np.all(e >= lower - 1e-4) and np.all(e <= upper + 1e-4))
        if step % int(round(0.5 / dt)) == 0 or inside:
            print(
                f"{step * dt:6.2f} {np.array2string(e[:3], precision=3):>26} "
                f"{np.array2string(e[3:], precision=3):>26} {np.linalg.norm(c_dot):8.3f}  "
                f"{status.value}",
                file=out,
            )
        if inside:
            converged_at = step * dt
            break
        q = arm.integrate(q, c_dot, dt)
    median_us = float(np.median(cycle_s) * 1e6)
    result = DemoResult(
        converged=not math.isnan(converged_at),
        time_s=converged_at if not math.isnan(converged_at) else steps * dt,
        cycles=len(cycle_s),
        median_cycle_us=median_us,
        final_e=np.array(controller.task_values),
    )
    verdict = "converged" if result.converged else "did not converge"
    print(
        f"phase {controller.name!r} {verdict} after {result.time_s:.3f} s "
        f"({result.cycles} cycles, median {median_us:.1f} us per cycle)",
        file=out,
    )
    return result
