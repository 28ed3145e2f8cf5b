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

    def reset(self) -> None:
        """Forget the window (a new episode)."""
        self._window.clear()
        self._force_sum = np.zeros(3)

    def kg(
        self, time_s: float, rotation: np.ndarray, force_n: np.ndarray, velocity_m_s: np.ndarray
    ) -> float:
        """Add a sample and return the mass held [kg]: the plant time [s], the cup's rotation
        (world <- cup), the hand's force on the cup in cup axes [N] (``Sensors.wrist_force``)
        and the cup's linear velocity, world axes [m/s] (``Sensors.cup_twist[:3]``)."""
        force = np.asarray(rotation, dtype=float) @ np.asarray(force_n, dtype=float)
        self._window.append((time_s, force, np.array(velocity_m_s, dtype=float)))
        self._force_sum = self._force_sum + force
        while self._window[0][0] < time_s - self.filter_s:
            self._force_sum = self._force_sum - self._window.popleft()[1]
        t0, _, v0 = self._window[0]
        accel = (self._window[-1][2] - v0) / (time_s - t0) if time_s > t0 else np.zeros(3)
        weight = accel + (0.0, 0.0, self.gravity_m_s2)
        mean_force = self._force_sum / len(self._window)
        return float(np.linalg.norm(mean_force) / np.linalg.norm(weight))
