"""The one control loop on the kinematic Panda: monitors and streamed learners see only the
cycle's Sensors and the active phase's bounds, and what they say reaches the QP."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cbmc import motionframes
from cbmc.kinematics import Pose
from cbmc.motion_frame import (
    EndReason,
    PhaseBounds,
    PhaseSequencer,
    compile_motion_frame,
    load_motion_frame,
)
from cbmc.robots.kinematic import KinematicPlant
from cbmc.robots.sensors import Sensors
from cbmc.runner.evaluation.bounds import monitored_frame
from cbmc.runner.held import held_container
from cbmc.runner.kinematic import MAKER, START_Q, panda_with_cup
from cbmc.runner.loop import run_loop
from cbmc.runner.monitors import STOP_POURING

POUR = Path(str(motionframes.directory() / "pour.yaml"))
TILT = "tilt-bottle-down/cup-top-above-bottom"

PAPER_CUP = held_container("paper002-cup")


def kinematic_setup(frame):
    arm, cup = panda_with_cup()
    maker = Pose(np.eye(3), cup + np.array([0.12, 0.0, -0.2]))
    phases = compile_motion_frame(
        frame, arm, solver="daqp", observed_frames=(MAKER,), held=PAPER_CUP
    )
    return KinematicPlant(arm, START_Q, "cup"), PhaseSequencer(phases), {MAKER: maker}


class TiltStreamer:
    """A streamed learner at 10 Hz: the tilt row of the pouring phase in a fixed band [m]."""

    rate_hz = 10.0

    def __init__(self, band: tuple[float, float]) -> None:
        self.band, self.calls, self.seen = band, 0, set()

    def update(self, sensors):
        self.calls += 1
        self.seen.add(type(sensors))
        return {TILT: self.band}


def test_a_streamed_learner_runs_at_its_rate_and_its_bound_is_met():
    frame = load_motion_frame(POUR).bind({}, use_defaults=True)
    plant, sequencer, frames = kinematic_setup(frame)
    default = frame.parameters()[TILT].value
    band = (default[0] - 0.01, default[1] - 0.01)  # 1 cm less of e3_z: a deeper tilt
    learner = TiltStreamer(band)
    outcome = run_loop(plant, sequencer, frames, 30.0, settle_s=0.0, learners=[learner])
    assert outcome.finished and sequencer.failed_cycles == 0
    steps = plant.steps
    # every 100 steps at 1 kHz, and once more as each of the 3 phases begins
    assert learner.calls == pytest.approx(steps / 100 + 3, abs=2)
    assert learner.seen == {Sensors}
    tilt = sequencer.timeline[1]
    assert tilt.ended_by is EndReason.CONVERGED and tilt.outside_bounds == {}
    # the pouring phase ended in the streamed band (entered from above: at its upper edge),
    # not at the upper edge of the frame's own band, 1 cm higher
    controller = sequencer.phases[1].controller
    e = controller.task_values[controller.rows("cup-top-above-bottom")][0]
    assert band[0] - 0.004 <= e <= band[1] + 0.004 and e < default[1] - 0.005


def test_a_monitor_sees_sensors_and_the_phase_bounds_and_ends_the_phase():
    frame = monitored_frame(load_motion_frame(POUR).bind({}, use_defaults=True), "tilt-bottle-down")
    plant, sequencer, frames = kinematic_setup(frame)
    seen: list[tuple[type, type]] = []

    def monitor(sensors, bounds):
        seen.append((type(sensors), type(bounds)))
        return (
            frozenset({STOP_POURING})
            if sensors.time_s >= 3.0 and bounds.phase == ("tilt-bottle-down")
            else frozenset()
        )

    run_loop(plant, sequencer, frames, 30.0, settle_s=0.0, monitors=[monitor])
    assert set(seen) == {(Sensors, PhaseBounds)}
    tilt = sequencer.timeline[1]
    assert tilt.ended_by is EndReason.EVENT and tilt.end_s == pytest.approx(3.0, abs=0.002)


class PhaseListener(TiltStreamer):
    """A streamed learner that hears when each phase begins (``begin_phase``)."""

    rate_hz = 10.0

    def __init__(self, band: tuple[float, float]) -> None:
        super().__init__(band)
        self.begun: list[tuple[str, dict, float]] = []
        self.updates: list[float] = []

    def begin_phase(self, name, streamed):
        self.begun.append((name, dict(streamed), len(self.updates)))

    def update(self, sensors):
        self.updates.append(sensors.time_s)
        return super().update(sensors)


def test_a_learner_hears_each_phase_begin_and_is_updated_at_once():
    frame = load_motion_frame(POUR).bind({}, use_defaults=True)
    plant, sequencer, frames = kinematic_setup(frame)
    default = frame.parameters()[TILT].value
    learner = PhaseListener((default[0] - 0.01, default[1] - 0.01))
    run_loop(plant, sequencer, frames, 30.0, settle_s=0.0, learners=[learner])
    names = [name for name, _, _ in learner.begun]
    assert names == [record.name for record in sequencer.timeline]
    assert all(streamed == {} for _, streamed, _ in learner.begun)  # pour.yaml streams none
    for (name, _, calls), record in zip(learner.begun, sequencer.timeline, strict=True):
        # the first update after begin_phase is in the phase's first cycle, not 100 ms later
        assert learner.updates[calls] == pytest.approx(record.start_s, abs=0.0015), name
