"""A limit of the streamed pouring skills on where the stream leaves the lip: liquid flows
over the whole part of a round lip that lies under its level surface, so a wide cup pours a
stream as wide as that wetted arc, and where the arc reaches past the receiving glass's
opening the stream's edges fall on the rim or beside the glass (in the plant the cups' spill:
19 of 28 spilled particles left the lip 3.1-3.8 cm from the glass's axis, at the ends of the
wetted arc, docs/results/lstm/spill-sites.json). Ours, beyond paper 000.

``StreamGuard`` keeps the wetted arc over the glass, within ``reach_m`` of its axis. The
robot knows what it holds (the container's inner wall: ``cbmc.runner.drinks.learner_context``)
and how much is still in it: v_initial less what the scale has weighed in the glass (more
than is in the cup by what is in flight, so the guard errs on the narrow side). Tilted by
theta, the liquid's level surface (``cbmc.robots.level_surface``: geometry, no flow law)
stands a head h above the lip's lowest point. The lip point at the angle psi around the lip
from that lowest point stands R (1 - cos psi) sin theta higher (R the lip's radius), so the
wetted arc reaches psi_w with cos psi_w = 1 - h / (R sin theta). Seen from above, with the
lowest point ``lip_short_m`` short of the glass's axis (where the skill aims it), that arc
end lies at (lip_short + R (1 - cos psi) cos theta, R sin psi) from the axis; ``reach_m``
bounds that distance, hence psi_w <= psi_max(theta) and

    h <= h_max(theta) = R (1 - cos psi_max(theta)) sin theta.

``command`` finds the tilt theta_max where the head of the liquid still in the cup reaches
h_max (bisection) and bounds the rule's tilt rate by ``gain_1_s`` (theta_max - theta): the
cup tilts up to there, and as it empties theta_max rises and the pour goes on, its stream
no wider than the glass takes. A lip whose whole arc lies within the reach (a bottle's neck)
is never limited. What it returns is a tilt rate, so it becomes bounds through the QP like
the rule's own.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from cbmc.robots.containers import Container
from cbmc.robots.level_surface import THETA_STEP_DEG, LevelSurface

REACH_SHARE = 0.7
"""The wetted arc stays within this share of the glass's inner radius of its axis: room
for the stream's thickness and for its spread as it falls."""
ARC_POINTS = 181
"""Angles around the lip (0..pi from its lowest point) at which the arc's reach is found."""
TILT_LIMIT_RAD = math.radians(170.0)
"""The highest tilt the guard searches for theta_max [rad]."""
SCAN_STEP_RAD = math.radians(5.0)
"""theta_max is the first crossing found on this grid of tilts, then bisected."""
BISECTIONS = 16
"""Bisection steps for theta_max within one scan step (5 degrees / 2^16: 1e-4 degrees)."""


def head_limits_m(
    lip_radius_m: float, lip_short_m: float, reach_m: float, thetas_rad: np.ndarray
) -> np.ndarray:
    """h_max(theta) [m] at each tilt (see the module); inf where the whole lip lies within
    the reach, 0 where not even its lowest point does."""
    if lip_short_m >= reach_m:
        return np.zeros_like(thetas_rad)
    psi = np.linspace(0.0, math.pi, ARC_POINTS)
    rise = lip_radius_m * (1.0 - np.cos(psi))  # (R (1 - cos psi))
    limits = np.empty_like(thetas_rad)
    for i, theta in enumerate(thetas_rad.tolist()):
        x = lip_short_m + rise * math.cos(theta)
        y = lip_radius_m * np.sin(psi)
        out = np.nonzero(x * x + y * y > reach_m * reach_m)[0]
        if len(out) == 0:
            limits[i] = math.inf
            continue
        k = int(out[0])  # the first angle past the reach; the arc's end lies before it
        limits[i] = rise[k - 1] * math.sin(theta)
    return limits


class StreamGuard:
    """The stream's width limit (see the module). ``begin`` before each pour with the
    container and the glass, then ``command`` at each of the skill's updates."""

    def __init__(self, reach_share: float = REACH_SHARE, gain_1_s: float = 10.0) -> None:
        if not (0.0 < reach_share <= 1.0 and gain_1_s > 0.0):
            raise ValueError("the stream guard needs 0 < reach_share <= 1 and gain_1_s > 0")
        self.reach_share, self.gain_1_s = reach_share, gain_1_s
        self.limited_s = 0.0  # how long its bound was below the rule's command this pour [s]
        self._last_s: float | None = None
        self._last_limit_rad = 0.0

    def begin(
        self,
        inner_wall: Sequence[tuple[float, float]],
        volume_ml: float,
        glass_radius_m: float,
        lip_short_m: float,
    ) -> None:
        """A pour begins: the held container's inner wall ((z, r) [m] from its floor to the
        lip), the volume in it [ml], the glass's inner radius [m] and how far short of the
        glass's axis the skill holds the lip's lowest point [m]."""
        held = Container("held", "training", tuple((float(z), float(r)) for z, r in inner_wall))
        self._surface = LevelSurface.of(held.profile())
        self._volume_ml = float(volume_ml)
        reach = self.reach_share * glass_radius_m
        self._limits = head_limits_m(held.lip_radius_m, lip_short_m, reach, self._surface.thetas)
        self.limited_s, self._last_s, self._last_limit_rad = 0.0, None, 0.0

    def head_limit_m(self, theta_rad: float) -> float:
        """h_max [m] at the tilt theta [rad] (linear between the level surface's tilts)."""
        pos = min(max(theta_rad, 0.0), math.pi) / math.radians(THETA_STEP_DEG)
        i = min(int(pos), len(self._limits) - 2)
        a, b = float(self._limits[i]), float(self._limits[i + 1])
        if math.isinf(a) or math.isinf(b):
            return math.inf if math.isinf(a) and math.isinf(b) else min(a, b)
        return a + (pos - i) * (b - a)

    def over_m(self, theta_rad: float, in_glass_ml: float) -> float:
        """How far [m] the head of what is still in the cup stands above h_max at theta."""
        left_m3 = max(self._volume_ml - max(in_glass_ml, 0.0), 0.0) * 1e-6
        return self._surface.state(theta_rad, left_m3).head_m - self.head_limit_m(theta_rad)

    def tilt_limit_rad(self, in_glass_ml: float) -> float:
        """theta_max [rad]: the lowest tilt at which the stream reaches the limit
        (TILT_LIMIT_RAD where it never does, 0 where it does upright). The scan starts a
        step under the last call's answer where the stream is still under the limit there
        (as the cup empties theta_max only rises), else from upright."""
        lo = max(self._last_limit_rad - SCAN_STEP_RAD, 0.0)
        if lo > 0.0 and self.over_m(lo, in_glass_ml) >= 0.0:
            lo = 0.0
        if lo == 0.0 and self.over_m(0.0, in_glass_ml) >= 0.0:
            self._last_limit_rad = 0.0
            return 0.0
        self._last_limit_rad = self._scan(lo, in_glass_ml)
        return self._last_limit_rad

    def _scan(self, lo: float, in_glass_ml: float) -> float:
        """The first crossing above ``lo`` (where the stream is under the limit)."""
        while True:  # the first crossing on the scan's grid
            hi = min(lo + SCAN_STEP_RAD, TILT_LIMIT_RAD)
            if self.over_m(hi, in_glass_ml) >= 0.0:
                break
            if hi >= TILT_LIMIT_RAD:
                return TILT_LIMIT_RAD
            lo = hi
        for _ in range(BISECTIONS):
            mid = 0.5 * (lo + hi)
            if self.over_m(mid, in_glass_ml) < 0.0:
                lo = mid
            else:
                hi = mid
        return lo

    def command(
        self, time_s: float, tilt_rad: float, in_glass_ml: float, omega_rad_s: float
    ) -> float:
        """The tilt rate [rad/s] after the guard for the rule's ``omega_rad_s`` at the
        measured tilt and the volume the scale weighs in the glass [ml] (NaN: no bound)."""
        dt = 0.0 if self._last_s is None else time_s - self._last_s
        self._last_s = time_s
        if not math.isfinite(in_glass_ml):
            return omega_rad_s
        bound = self.gain_1_s * (self.tilt_limit_rad(in_glass_ml) - tilt_rad)
        if bound < omega_rad_s:
            self.limited_s += dt
            return bound
        return omega_rad_s
