"""The mass the hand holds, from the wrist force-torque sensor: what a robot can weigh of the
container it pours from (the container and the liquid left in it).

``HeldMass`` keeps a moving window of the hand's force on the cup in world axes and of the
cup's linear velocity (its kinematic twist) and returns |mean F| / |g + a|, a the cup's
acceleration over the window (the change of its velocity), so that carrying and tilting do
not read as weight (F = m (a - g), g = (0, 0, -g)). Sensors only: nothing of the particles.
The pouring monitors (``cbmc.runner.monitors.PouringMonitor``) and the skills' surge guard
(``cbmc.learners.surge_guard``) both weigh with it.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np


class HeldMass:
    """|mean F| / |g + a| over the last ``filter_s`` [s] (see the module); ``gravity_m_s2``:
    the plant's."""

    def __init__(self, filter_s: float = 0.1, gravity_m_s2: float = 9.81) -> None:
        if not filter_s > 0.0:
            raise ValueError(f"filter_s must be > 0, not {filter_s}")
        self.filter_s, self.gravity_m_s2 = filter_s, gravity_m_s2
        self._window: deque[tuple[float, np.ndarray, np.ndarray]] = deque()
        self._force_sum = np.zeros(3)
        self._last_kg = math.nan  # the last estimate: what a broken sample returns

    def reset(self) -> None:
        """Forget the window (a new episode)."""
        self._window.clear()
        self._force_sum = np.zeros(3)
        self._last_kg = math.nan

    def kg(
        self, time_s: float, rotation: np.ndarray, force_n: np.ndarray, velocity_m_s: np.ndarray
    ) -> float:
        """Add a sample and return the mass held [kg]: the plant time [s], the cup's rotation
        (world <- cup), the hand's force on the cup in cup axes [N] (``Sensors.wrist_force``)
        and the cup's linear velocity, world axes [m/s] (``Sensors.cup_twist[:3]``). A
        sample with a NaN is left out: the last estimate (NaN before the first)."""
        force = np.asarray(rotation, dtype=float) @ np.asarray(force_n, dtype=float)
        velocity = np.array(velocity_m_s, dtype=float)
        if not (np.isfinite(force).all() and np.isfinite(velocity).all()):
            return self._last_kg  # a broken sample (NaN) is left out of the window
        self._window.append((time_s, force, velocity))
        self._force_sum = self._force_sum + force
        while self._window[0][0] < time_s - self.filter_s:
            self._force_sum = self._force_sum - self._window.popleft()[1]
        t0, _, v0 = self._window[0]
        accel = (self._window[-1][2] - v0) / (time_s - t0) if time_s > t0 else np.zeros(3)
        weight = accel + (0.0, 0.0, self.gravity_m_s2)
        mean_force = self._force_sum / len(self._window)
        self._last_kg = float(np.linalg.norm(mean_force) / np.linalg.norm(weight))
        return self._last_kg
