"""The one control loop: sensors -> monitors and streamed learners -> bounds -> QP -> plant.

Every cycle (1 ms) the loop reads the plant's ``Sensors`` once, hands the sequencer the
controller's observation (joint angles and the fixed frames of the scene), the cup's twist
and the events of the plant and the monitors, sends the command to the plant, then calls the
monitors with the new sensors and the active phase's bounds (``PhaseBounds``) and the
streamed learners at their own rate. Monitors and learners never see the plant, the
sequencer or any particle: what they say reaches the controller as bounds, through the QP.
After the last phase the arm holds still for ``settle_s`` (liquid in flight lands).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from cbmc.controller import Observation
from cbmc.kinematics import Pose
from cbmc.motion_frame import PhaseBounds


class Monitor(Protocol):
    """An observed condition, called after every step: the events it fires now (names a
    frame's ``end: {event: NAME}`` can wait for); it may correct the active phase through
    ``bounds`` (None once every phase is done)."""

    def __call__(self, sensors: Any, bounds: PhaseBounds | None) -> frozenset[str]: ...


class Commander(Protocol):
    """What turns an observation into a command each cycle: a ``PhaseSequencer`` (the phases
    of a motion frame) or a teleoperated tracking controller. ``done`` ends the loop;
    ``bounds`` is the active phase's handle for monitors and learners (None: none)."""

    @property
    def done(self) -> bool: ...

    @property
    def bounds(self) -> PhaseBounds | None: ...

    def step(
        self, observation: Observation, twist: np.ndarray, events: frozenset[str] = ...
    ) -> tuple[np.ndarray, Any]: ...


class LoopEvents(Protocol):
    """A plant's event detectors: the edges of the last step, closed at the end."""

    def new_events(self) -> frozenset[str]: ...

    def finish(self, t_s: float) -> None: ...


class LoopPlant(Protocol):
    """What the loop needs of a plant (``cbmc.robots.plant.PouringPlant`` has it)."""

    dt: float
    events: LoopEvents

    @property
    def time_s(self) -> float: ...

    def sensors(self) -> Any: ...

    def step(self, q_dot: np.ndarray) -> None: ...


@dataclass(frozen=True)
class LoopOutcome:
    """How the loop ended: ``finished`` (every phase ended before the limit) and the time the
    last phase ended (or the limit) [s]."""

    finished: bool
    task_time_s: float


class StreamedLearners:
    """Calls each streamed learner at its ``rate_hz`` (every cycle if it has none) and writes
    what it says into the active phase; held values are written again when a phase begins
    (a learner may stream a later phase's parameters). When a phase begins, a learner with
    ``begin_phase(name, streamed)`` hears of it (the phase's name, its streamed parameters
    with their channels) and is updated at once."""

    def __init__(self, learners: Sequence[Any], dt: float) -> None:
        self.learners = list(learners)
        self.every = [
            max(1, round(1.0 / (getattr(learner, "rate_hz", 0.0) * dt)))
            if getattr(learner, "rate_hz", 0.0)
            else 1
            for learner in self.learners
        ]
        self.held: dict[str, object] = {}
        self._bounds: PhaseBounds | None = None

    def __call__(self, step: int, sensors: Any, bounds: PhaseBounds | None) -> None:
        if bounds is None:
            return
        begins = bounds is not self._bounds
        if begins:  # a new phase: what is held applies to it too
            self._bounds = bounds
            if self.held:
                bounds.update(self.held)
            for learner in self.learners:
                if hasattr(learner, "begin_phase"):
                    learner.begin_phase(bounds.phase, bounds.streamed)
        for learner, every in zip(self.learners, self.every, strict=True):
            if begins or step % every == 0:
                values = learner.update(sensors)
                if values:
                    self.held.update(values)
                    bounds.update(values)


def run_loop(
    plant: LoopPlant,
    sequencer: Commander,
    frames: Mapping[str, Pose],
    max_time_s: float = 60.0,
    settle_s: float = 1.5,
    monitors: Sequence[Monitor] = (),
    learners: Sequence[Any] = (),
    on_step: Callable[[Any], None] | None = None,
    recorder: Callable[[Any, np.ndarray], None] | None = None,
    reference_velocity: Callable[[], np.ndarray] | None = None,
) -> LoopOutcome:
    """Run ``sequencer``'s phases (or any ``Commander``) on ``plant`` until they are done or
    ``max_time_s`` [s] has passed, then hold still for ``settle_s``. ``frames``: the poses of
    the scene's fixed frames the phases refer to. After every step: ``recorder(plant,
    command)`` (an episode recording), then ``on_step(plant)`` (video, progress).
    ``reference_velocity()``: the velocity [m/s] of a moving frame the phases' positions are
    relative to (the turntable's maker), subtracted from the cup's before the sequencer's
    end test: paper 002's Algorithm 1 waits for the controlled object to stand still, which
    over a moving target means still relative to it (d/dt (p_cup - p_target) = 0)."""
    zero = np.zeros_like(plant.sensors().q)
    streamed = StreamedLearners(learners, plant.dt) if learners else None
    fired: frozenset[str] = frozenset()
    relative = np.zeros(6)  # the cup's twist relative to a moving reference
    steps = int(math.ceil(max_time_s / plant.dt))
    for step in range(steps):
        sensors = plant.sensors()
        events = plant.events.new_events()
        if fired:
            events = events | fired
        twist = sensors.cup_twist
        if reference_velocity is not None:  # into a buffer kept for the loop
            relative[:] = twist
            relative[:3] -= reference_velocity()
            twist = relative
        c_dot, _ = sequencer.step(Observation(sensors.q, frames), twist, events)
        if sequencer.done:
            break
        plant.step(c_dot)
        if monitors or streamed is not None:
            sensors, bounds = plant.sensors(), sequencer.bounds
            if monitors:
                fired = frozenset().union(*(monitor(sensors, bounds) for monitor in monitors))
            if streamed is not None:
                streamed(step, sensors, bounds)
        if recorder is not None:
            recorder(plant, c_dot)
        if on_step is not None:
            on_step(plant)
    task_time_s = plant.time_s
    for _ in range(int(round(settle_s / plant.dt))):
        plant.step(zero)
        if recorder is not None:
            recorder(plant, zero)
        if on_step is not None:
            on_step(plant)
    plant.events.finish(plant.time_s + plant.dt)  # a step at t covers [t, t + dt)
    return LoopOutcome(sequencer.done, task_time_s)
