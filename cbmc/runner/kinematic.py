"""``cbmc kinematic``: paper 002's three pouring phases (``pour.yaml`` with its default
bounds) run by the phase sequencer on the kinematic Panda at 1 kHz, without physics or
liquid, printing the cup's path, its tilt and the phase timeline.

The one loop (``cbmc.runner.loop``) drives a ``KinematicPlant``: the arm follows its command
exactly and the cup's twist (for the convergence test of Algorithm 1) is J_cup q_dot. A quick
check of a motion frame's phases, and of the controller's speed in a loop.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from cbmc import motionframes
from cbmc.kinematics import Pose
from cbmc.motion_frame import PhaseRecord, PhaseSequencer, compile_motion_frame, load_motion_frame
from cbmc.qp.backends import DEFAULT_SOLVER
from cbmc.robots.containers import DEFAULT_CONTAINER, container
from cbmc.robots.kinematic import KinematicPlant
from cbmc.runner.held import held_container
from cbmc.runner.loop import run_loop

# A comfortable Panda configuration [rad]; the cup is attached so that it is upright here.
START_Q = np.array([0.0, -0.4, 0.0, -2.2, 0.0, 1.8, 0.785])
CUP_IN_HAND_M = (0.0, 0.0, 0.05)  # cup origin (bottom centre) relative to the TCP
MAKER = "pancakemaker"


@dataclass(frozen=True)
class KinematicRun:
    finished: bool
    timeline: list[PhaseRecord]
    cycles: int
    median_cycle_us: float
    failed_cycles: int

    @property
    def ok(self) -> bool:
        """Every phase ended in time, with a solution in every cycle."""
        return self.finished and self.failed_cycles == 0


def panda_with_cup() -> tuple[Any, np.ndarray]:
    """The kinematic Panda at ``START_Q`` holding a cup (frame ``cup``, upright there), and
    the cup's start position [m]."""
    from cbmc.robots import load_arm

    arm = load_arm("panda")
    arm.update(START_Q)
    tool_rotation, _ = arm.frame_pose("tool")
    arm.add_frame("cup", "tool", CUP_IN_HAND_M, rotation=tool_rotation.T)
    arm.update(START_Q)
    return arm, arm.frame_pose("cup")[1]


def run_kinematic(
    solver: str = DEFAULT_SOLVER,
    seed: int = 0,
    duration_s: float = 60.0,
    frame_path: str | Path | None = None,
    out: TextIO | None = None,
) -> KinematicRun:
    out = out or sys.stdout
    dt = 0.001
    rng = np.random.default_rng(seed)
    arm, cup_start = panda_with_cup()
    maker = Pose(np.eye(3), cup_start + np.array([*rng.uniform([0.08, -0.1], [0.16, 0.1]), -0.2]))

    path = Path(frame_path) if frame_path else Path(str(motionframes.directory() / "pour.yaml"))
    frame = load_motion_frame(path).bind({}, use_defaults=True)
    held = held_container(container(DEFAULT_CONTAINER))
    phases = compile_motion_frame(
        frame, arm, solver=solver, dt=dt, observed_frames=(MAKER,), held=held
    )
    sequencer = PhaseSequencer(phases, dt)
    print(
        f"{path.name} (default bounds) on the kinematic Panda, solver {solver}; "
        f"pancake maker top centre at {np.round(maker.translation, 3)} m",
        file=out,
    )
    print(
        f"{'t [s]':>6}  {'phase':<24} {'cup bottom - maker [m]':>24} {'tilt [deg]':>10} "
        f"{'speed [m/s]':>11}",
        file=out,
    )

    plant = KinematicPlant(arm, START_Q, "cup", dt)
    cycle_s: list[float] = []
    last = [time.perf_counter()]

    def progress(plant: KinematicPlant) -> None:
        now = time.perf_counter()
        cycle_s.append(now - last[0])
        last[0] = now
        if (plant.steps - 1) % 500 == 0 and sequencer.current is not None:
            sensors = plant.sensors()
            tilt = math.degrees(math.acos(max(-1.0, min(1.0, sensors.cup_rotation[2, 2]))))
            offset = np.array2string(sensors.cup_position - maker.translation, precision=3)
            print(
                f"{plant.time_s - dt:6.2f}  {sequencer.current.name:<24} {offset:>24} "
                f"{tilt:10.1f} {np.linalg.norm(sensors.cup_twist[:3]):11.3f}",
                file=out,
            )

    run_loop(plant, sequencer, {MAKER: maker}, duration_s, settle_s=0.0, on_step=progress)
    for record in sequencer.timeline:
        end = f"{record.end_s:6.2f} s" if record.end_s is not None else "   (running)"
        print(
            f"phase {record.name:<24} {record.start_s:6.2f} s - {end}: {record.describe()}",
            file=out,
        )
    median_us = float(np.median(cycle_s) * 1e6) if cycle_s else 0.0
    failed = sequencer.failed_cycles
    verdict = "all phases done" if sequencer.done else f"stopped after {duration_s:g} s"
    print(
        f"{verdict} ({len(cycle_s)} cycles, median {median_us:.1f} us per cycle of control and "
        f"kinematics, "
        f"{failed} cycles without a solution)",
        file=out,
    )
    return KinematicRun(sequencer.done, sequencer.timeline, len(cycle_s), median_us, failed)
