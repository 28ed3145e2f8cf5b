"""Run compiled phases in order, switching on each phase's end condition.

The sequencer takes, every cycle, what any plant can give: the observation for the
controller, the controlled object's measured twist [v; omega] (for convergence, paper 002
Algorithm 1) and the names of the events that fired in this cycle (e.g. ``leaving-ended``).
It first decides whether the current phase has ended (on the samples up to and including
this cycle's), then computes this cycle's command with the phase then current; a phase
begun in this cycle sees its first sample in the next one. It never raises.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Collection, Sequence
from dataclasses import dataclass

import numpy as np

from cbmc.controller import ControllerStatus, Observation
from cbmc.motion_frame.compile import CompiledPhase


class EndReason(enum.Enum):
    CONVERGED = "converged"
    EVENT = "event"
    TIMEOUT = "timeout"


@dataclass
class PhaseRecord:
    """One phase of the timeline: start and end [s] from the sequencer's first step."""

    name: str
    start_s: float
    end_s: float | None = None
    ended_by: EndReason | None = None


class _EndCondition:
    """Tracks one phase's end: still-sample count, events, elapsed cycles."""

    def __init__(self, phase: CompiledPhase, dt: float) -> None:
        end = phase.spec.end
        self.event = end.event
        self.timeout_cycles = math.inf if end.timeout is None else round(end.timeout / dt)
        self.wait_cycles = None
        if end.converged is not None:
            self.wait_cycles = max(1, round(float(end.converged.wait.value) / dt))
            self.delta_v = end.converged.delta_v
            self.delta_omega = end.converged.delta_omega
        self.still = 0
        self.cycles = 0

    def update(self, twist: np.ndarray, events: Collection[str]) -> EndReason | None:
        """Account for one more sample; the reason the phase ends now, if it does."""
        self.cycles += 1
        if self.event is not None and self.event in events:
            return EndReason.EVENT
        if self.wait_cycles is not None:
            twist = np.asarray(twist, dtype=float)
            # NaN compares false: a corrupt twist never counts as standing still
            still = (
                np.max(np.abs(twist[:3])) <= self.delta_v
                and np.max(np.abs(twist[3:6])) <= self.delta_omega
            )
            self.still = self.still + 1 if still else 0
            if self.still >= self.wait_cycles:
                return EndReason.CONVERGED
        if self.cycles >= self.timeout_cycles:
            return EndReason.TIMEOUT
        return None


class PhaseSequencer:
    """Steps through compiled phases; ``timeline`` records when and why each ended."""

    def __init__(self, phases: Sequence[CompiledPhase], dt: float = 0.001) -> None:
        if not phases:
            raise ValueError("a sequence needs at least one phase")
        self.phases = list(phases)
        self.dt = dt
        self.cycles = 0
        self.timeline: list[PhaseRecord] = []
        self._index = 0
        self._begin(0)
        self._zero = np.zeros(self.phases[0].controller.model.nv)
        self._zero.flags.writeable = False

    @property
    def done(self) -> bool:
        return self._index >= len(self.phases)

    @property
    def current(self) -> CompiledPhase | None:
        return None if self.done else self.phases[self._index]

    def _begin(self, index: int) -> None:
        self._index = index
        if index < len(self.phases):
            phase = self.phases[index]
            phase.controller.reset()
            self._end = _EndCondition(phase, self.dt)
            self.timeline.append(PhaseRecord(phase.name, self.cycles * self.dt))

    def step(
        self, observation: Observation, twist: np.ndarray, events: Collection[str] = ()
    ) -> tuple[np.ndarray, ControllerStatus]:
        """One cycle: maybe switch phase, then the current phase's command (zero once done)."""
        if not self.done:
            reason = self._end.update(twist, events)
            if reason is not None:
                record = self.timeline[-1]
                record.end_s, record.ended_by = self.cycles * self.dt, reason
                self._begin(self._index + 1)
        self.cycles += 1
        if self.done:
            return self._zero, ControllerStatus.OK
        return self.phases[self._index].controller.compute(observation)
