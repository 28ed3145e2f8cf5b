"""Pouring monitors: observed conditions that end a phase (the "monitoring" paper 002 Sec. VI
names as missing; the idea of Giskard's motion-statechart monitors).

A monitor is called after every step with the cycle's ``Sensors`` and the active phase's
bounds (``PhaseBounds``) and returns the events it fires; the loop hands them to the
sequencer, so a frame's ``end: {event: stop-pouring}`` waits for them. Both monitors fire
``stop-pouring`` when the volume out of the cup, plus what the current flow adds during
``lead_s``, reaches the target, and correct an under-tilt by lowering the tilt row's bounds.
They differ in how they know the volume out of the cup:

- ``PouringMonitor`` (condition ``monitored``): from what a robot senses. In the pancake scene
  the wrist force-torque sensor's weight: the mass held is |F| / |g - a| (F the measured
  force, a the cup's acceleration from its kinematic twist), low-passed; the volume out is
  the drop from the mass held while the cup was still upright, over the liquid's density.
  In the glass scene the scale's reading (the mass that has landed). It cannot see a spill.
- ``TruthPouringMonitor`` (condition ``monitored-truth``): counts the particles (ground
  truth, an upper bound of what monitoring can do) and also stops on a spill.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from cbmc.motion_frame import PhaseBounds
from cbmc.robots.held_mass import HeldMass

STOP_POURING = "stop-pouring"
MONITORED_PHASE = "tilt-bottle-down"
"""The phase of ``pour.yaml`` whose pour the monitors watch and correct."""
TILT_ROW = "cup-top-above-bottom"
"""Its tilt row: e3_z = C_T - C_B along z [m], which the under-tilt rule lowers."""
_STOP = frozenset({STOP_POURING})
_NONE: frozenset[str] = frozenset()


@dataclass
class _VolumeMonitor:
    """What both monitors share: the volume rule, the latch and the under-tilt correction.

    - **volume**: the volume out of the cup [ml] plus its rate times ``lead_s`` reaches
      ``target_ml`` (fired once, then every cycle: a phase that begins later still sees it).
    - **under-tilt**: while ``phase`` runs, less than ``flow_ml_s`` has flowed for ``dry_s``
      and the cup is at rest (angular speed below ``still_rad_s``), the bounds of the
      ``tilt_row`` constraint (e3_z = C_T - C_B along z [m]) are lowered by ``deepen_m_s``, so
      the cup tilts on slowly until liquid flows (0.01 m/s of e3_z is ~6 deg/s near 60 deg).
    """

    target_ml: float
    lead_s: float = 0.05
    window_s: float = 0.1
    phase: str = MONITORED_PHASE
    tilt_row: str = TILT_ROW
    deepen_m_s: float = 0.01
    dry_s: float = 0.3
    still_rad_s: float = 0.05
    flow_ml_s: float = 10.0  # [ml/s] a trickle below this is no flow (the under-tilt rule)
    fired_at_s: float | None = None
    reason: str = ""
    deepened_m: float = 0.0  # how far the tilt row's bounds were lowered [m]
    _history: deque[tuple[float, float]] = field(default_factory=deque)
    _last_flow_s: float = 0.0
    _prev_s: float = 0.0  # the previous call's time [s]
    _deepening: bool = False

    def out_ml(self, sensors: Any) -> float:
        """The volume out of the cup by now [ml]."""
        raise NotImplementedError

    def spilled(self, sensors: Any) -> bool:
        """Whether liquid is known to have missed the target."""
        return False

    def __call__(self, sensors: Any, bounds: PhaseBounds | None) -> frozenset[str]:
        if self.fired_at_s is not None:
            return _STOP
        now, out = sensors.time_s, self.out_ml(sensors)
        self._history.append((now, out))
        while self._history[0][0] < now - self.window_s:
            self._history.popleft()
        t0, v0 = self._history[0]
        rate = (out - v0) / (now - t0) if now > t0 else 0.0  # [ml/s]
        if out + max(rate, 0.0) * self.lead_s >= self.target_ml:
            return self._fire(now, "volume")
        if self.spilled(sensors):
            return self._fire(now, "spill")
        self._correct_tilt(sensors, bounds, now - self._prev_s, rate)
        self._prev_s = now
        return _NONE

    def _correct_tilt(
        self, sensors: Any, bounds: PhaseBounds | None, dt: float, rate: float
    ) -> None:
        now = sensors.time_s
        if bounds is None or bounds.phase != self.phase:
            self._last_flow_s = now
            return
        if rate > self.flow_ml_s:
            self._last_flow_s, self._deepening = now, False
            return
        at_rest = float(np.linalg.norm(sensors.cup_twist[3:])) < self.still_rad_s
        if now - self._last_flow_s < self.dry_s or not (self._deepening or at_rest):
            return
        self._deepening = True
        name = f"{self.phase}/{self.tilt_row}"
        lower, upper = bounds.get(name)  # type: ignore[misc]
        step = self.deepen_m_s * dt
        lower = max(lower - step, -1.0)
        if bounds.set(name, lower, max(upper - step, lower)):
            self.deepened_m += step

    def _fire(self, now: float, reason: str) -> frozenset[str]:
        self.fired_at_s, self.reason = now, reason
        return _STOP


@dataclass
class PouringMonitor(_VolumeMonitor):
    """The volume out of the cup from the sensors (see the module's docstring).

    ``density_kg_m3``: the liquid's (what the robot knows of what it pours);
    ``gravity_m_s2``: the plant's; ``filter_s``: the moving average of the mass estimate;
    ``settle_s``, ``baseline_s``: the full mass is the mean over ``baseline_s`` after the
    first ``settle_s`` of the episode (the arm's servos take up the load first).
    0.05 s of ``lead_s`` was chosen for the particle count on contexts of seed 99."""

    flow_ml_s: float = 50.0  # the estimate's noise over 0.1 s reads as up to ~+-30 ml/s
    density_kg_m3: float = 1000.0  # make_monitor passes the plant's liquid's
    gravity_m_s2: float = 9.81
    filter_s: float = 0.1
    settle_s: float = 0.3
    baseline_s: float = 0.2
    _weigh: HeldMass | None = None
    _start_s: float | None = None
    _full_kg: float | None = None
    _full_sum: float = 0.0
    _full_n: int = 0

    def out_ml(self, sensors: Any) -> float:
        if sensors.scale_kg is not None:  # the glass on a scale: what has landed in it
            return max(0.0, sensors.scale_kg) / self.density_kg_m3 * 1e6
        held = self._held_kg(sensors)
        if self._start_s is None:
            self._start_s = sensors.time_s
        if self._full_kg is None:  # after the liquid has settled, before any can leave
            elapsed = sensors.time_s - self._start_s
            if elapsed < self.settle_s + self.baseline_s:
                if elapsed >= self.settle_s and np.isfinite(held):
                    self._full_sum += held
                    self._full_n += 1
                return 0.0
            self._full_kg = self._full_sum / max(self._full_n, 1)
        return max(0.0, self._full_kg - held) / self.density_kg_m3 * 1e6

    def _held_kg(self, sensors: Any) -> float:
        """The mass the hand holds [kg] over the last ``filter_s`` (``HeldMass``)."""
        if self._weigh is None:
            self._weigh = HeldMass(self.filter_s, self.gravity_m_s2)
        return self._weigh.kg(
            sensors.time_s, sensors.cup_rotation, sensors.wrist_force, sensors.cup_twist[:3]
        )


@dataclass
class TruthPouringMonitor(_VolumeMonitor):
    """The volume out of the cup counted from the particles (``truth()``: the plant's
    ``ground_truth``), and a spill: a particle classified spilled, or one in flight fallen
    below the target's rim outside it. Evaluation only: the upper bound of monitoring."""

    truth: Callable[[], Any] | None = None
    falling_past_target: Callable[[], bool] | None = None

    def out_ml(self, sensors: Any) -> float:
        return self.truth().out_of_cup_ml  # type: ignore[misc]

    def spilled(self, sensors: Any) -> bool:
        if self.truth().counts.spilled:  # type: ignore[misc]
            return True
        return self.falling_past_target is not None and self.falling_past_target()


def falling_past_target(plant: Any) -> bool:
    """A particle in flight has fallen below the target's rim outside it: it can no longer
    land on the target (ground truth, for ``TruthPouringMonitor``)."""
    from cbmc.robots.liquid import ParticleState

    flying = plant.classifier.state == ParticleState.IN_FLIGHT
    if not flying.any():
        return False
    region = plant.target_region
    p = plant.particle_positions()[flying]
    dx, dy = p[:, 0] - region.center_xy[0], p[:, 1] - region.center_xy[1]
    outside = dx * dx + dy * dy > region.radius**2
    return bool(np.any(outside & (p[:, 2] < region.z_min)))


MONITORED = ("monitored", "monitored-truth")
"""The conditions whose pour a monitor watches."""


def make_monitor(condition: str, target_ml: float, plant: Any, phase: str) -> _VolumeMonitor:
    """The pouring monitor of a monitored ``condition`` for the episode on ``plant``: the
    sensor one knows the liquid's density and gravity; the truth one reads the plant's
    ground truth."""
    if condition == "monitored":
        return PouringMonitor(
            target_ml,
            phase=phase,
            density_kg_m3=plant.liquid_density_kg_m3,
            gravity_m_s2=plant.gravity_m_s2,
        )
    if condition == "monitored-truth":
        return TruthPouringMonitor(
            target_ml,
            phase=phase,
            truth=plant.ground_truth,
            falling_past_target=lambda: falling_past_target(plant),
        )
    raise ValueError(f"no pouring monitor for condition {condition!r}")
