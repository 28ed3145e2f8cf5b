"""A reflex of the streamed pouring skills against a surge: a necked container tilted past
its body's horizontal empties at once (in the plant the narrow-neck bottle's outflow rose
several-fold within a degree past 90; docs/results.md, "Paper 000"), a jet that overshoots
the glass. A rule learned on cups keeps tilting there.

``SurgeGuard`` weighs the container in the hand (``cbmc.robots.held_mass.HeldMass``, the
wrist F/T: sensors only) at the skill's rate. Once the outflow over ``window_s`` exceeds
``limit_ml_s`` with the cup tilted at least ``from_tilt_rad`` (upright, a carry's end can
read as weight lost; nothing pours there), it caps the tilt at the tilt of that moment
less ``margin_rad``, and every command after is ``min(omega, gain_1_s * (cap - tilt))``:
the cup goes back under the cap at once and the rule pours on below it. The guard re-arms
once the outflow has fallen under half the limit with the cup back under the cap (while it
still tilts back, what flows is the first surge's: re-armed on a dip of the noisy weighing
there, it lowered the cap again and again, 5 degrees a time, in 0.25 s steps); armed,
the cap rises by ``creep_rad_s`` (with less liquid left the container can go further
before it surges again: a cap that stayed would stop the pour short), and a later surge
lowers it again. What it returns is
a tilt rate, so it becomes bounds through the QP like the rule's own.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any

from cbmc.learners.base import Sensors, sensor
from cbmc.robots.held_mass import HeldMass

SURGE_ML_S = 150.0
"""The outflow [ml/s] over 0.2 s that counts as a surge: 1.5x the largest that paper 000's
demonstrations reached (103 ml/s, counted from the particles:
docs/results/lstm/surge/demo-outflow.json), above the weighing's noise while the cup
tilts."""


class SurgeGuard:
    """The surge reflex (see the module). ``begin`` before each pour, then ``command``
    at each of the skill's updates."""

    def __init__(
        self,
        limit_ml_s: float = SURGE_ML_S,
        window_s: float = 0.2,
        margin_rad: float = math.radians(5.0),
        gain_1_s: float = 10.0,
        filter_s: float = 0.2,
        creep_rad_s: float = math.radians(1.0),
        from_tilt_rad: float = math.radians(10.0),
    ) -> None:
        if not (limit_ml_s > 0.0 and window_s > 0.0 and margin_rad >= 0.0 and gain_1_s > 0.0):
            raise ValueError("the surge guard needs limit, window and gain > 0 and margin >= 0")
        self.limit_ml_s, self.window_s = limit_ml_s, window_s
        self.margin_rad, self.gain_1_s = margin_rad, gain_1_s
        self.from_tilt_rad, self._warm_up_s = from_tilt_rad, filter_s + window_s
        self.creep_rad_s = creep_rad_s
        self._weigh = HeldMass(filter_s)
        self.begin(1000.0)

    def begin(self, density_kg_m3: float) -> None:
        """A pour begins: no cap; the liquid's density [kg/m^3] turns mass into volume."""
        self._density = density_kg_m3
        self._weigh.reset()
        self._held: deque[tuple[float, float]] = deque()
        self._first_s: float | None = None
        self._last_s: float | None = None
        self.cap_rad: float | None = None
        self.surges: list[dict[str, float]] = []
        self._armed = True

    def outflow_ml_s(self, sensors: Sensors | Any) -> float:
        """Weigh the sample and return the outflow over the window [ml/s] (0 until the
        weighing's filter and the window have filled)."""
        now = float(sensor(sensors, "time_s"))
        kg = self._weigh.kg(
            now,
            sensor(sensors, "cup_rotation"),
            sensor(sensors, "wrist_ft")[:3],
            sensor(sensors, "cup_twist")[:3],
        )
        if not math.isfinite(kg):
            return 0.0  # nothing weighed yet
        self._held.append((now, kg))
        while self._held[0][0] < now - self.window_s - 1e-9:
            self._held.popleft()
        if self._first_s is None:
            self._first_s = now
        t0, kg0 = self._held[0]
        if now - self._first_s < self._warm_up_s:
            return 0.0
        return (kg0 - kg) / (now - t0) / self._density * 1e6

    def command(self, sensors: Sensors | Any, tilt_rad: float, omega_rad_s: float) -> float:
        """The tilt rate [rad/s] after the guard for the rule's ``omega_rad_s`` at the
        measured ``tilt_rad``."""
        flow = self.outflow_ml_s(sensors)
        now = float(sensor(sensors, "time_s"))
        dt, self._last_s = (0.0 if self._last_s is None else now - self._last_s), now
        if self._armed and self.cap_rad is not None:
            self.cap_rad += self.creep_rad_s * dt
        if self._armed and flow > self.limit_ml_s and tilt_rad >= self.from_tilt_rad:
            cap = tilt_rad - self.margin_rad
            self.cap_rad = cap if self.cap_rad is None else min(self.cap_rad, cap)
            self.surges.append({"time_s": now, "tilt_rad": tilt_rad, "outflow_ml_s": flow})
            self._armed = False
        elif not self._armed and flow < 0.5 * self.limit_ml_s and tilt_rad <= self.cap_rad:
            self._armed = True  # (the flow while it still tilts back is the old surge's)
        if self.cap_rad is None:
            return omega_rad_s
        return min(omega_rad_s, self.gain_1_s * (self.cap_rad - tilt_rad))
