"""Monitors: observed conditions that end a phase (the "monitoring" paper 002 Sec. VI names
as missing; the idea of Giskard's motion-statechart monitors).

A monitor is called after every plant step and returns the names of the events it fires in
this cycle; the episode runner hands them to the sequencer with the plant's own events, so a
motion frame's ``end: {event: NAME}`` can wait for them.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from robots.liquid import ParticleState
from robots.plant import PouringPlant

STOP_POURING = "stop-pouring"


class Monitor(Protocol):
    def __call__(self, plant: PouringPlant) -> frozenset[str]: ...


@dataclass
class PouringMonitor:
    """Fires ``stop-pouring`` once, on whichever comes first:

    - **volume**: the liquid that has left the cup [ml], plus what the current flow will add
      during ``lead_s`` (the time the tilt back needs to stop the flow), reaches
      ``target_ml``. The volume out of the cup is what a wrist force-torque sensor or a scale
      under the target measures; here it is counted from the particles.
    - **spill**: a particle is classified spilled, or one in flight has fallen below the
      target's rim outside it (it can no longer land on the target).
    """

    target_ml: float
    lead_s: float = 0.15
    window_s: float = 0.1
    fired_at_s: float | None = None
    reason: str = ""
    _history: deque[tuple[float, int]] = field(default_factory=deque)

    def __call__(self, plant: PouringPlant) -> frozenset[str]:
        if self.fired_at_s is not None:
            return frozenset()
        counts = plant.counts()
        out = counts.total - counts.in_cup
        now = plant.time_s
        self._history.append((now, out))
        while self._history and self._history[0][0] < now - self.window_s:
            self._history.popleft()
        t0, n0 = self._history[0]
        rate = (out - n0) / (now - t0) if now > t0 else 0.0  # particles per second
        if plant.ml(out + rate * self.lead_s) >= self.target_ml:
            return self._fire(now, "volume")
        if counts.spilled or self._falling_past_target(plant):
            return self._fire(now, "spill")
        return frozenset()

    def _fire(self, now: float, reason: str) -> frozenset[str]:
        self.fired_at_s, self.reason = now, reason
        return frozenset({STOP_POURING})

    @staticmethod
    def _falling_past_target(plant: PouringPlant) -> bool:
        flying = plant.classifier.state == ParticleState.IN_FLIGHT
        if not flying.any():
            return False
        region = plant.target_region
        p = plant.particle_positions()[flying]
        dx, dy = p[:, 0] - region.center_xy[0], p[:, 1] - region.center_xy[1]
        outside = dx * dx + dy * dy > region.radius**2
        return bool(np.any(outside & (p[:, 2] < region.z_min)))
