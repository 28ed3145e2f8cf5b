"""How high a pouring phase holds the cup over the glass: the lip low, the wall clear.

A stream that falls far spreads: from a bottle tilted 60 degrees with its bottom 8 cm over
the glass's top (the demonstrators' height, ``pour-stream.yaml``'s settle band) the lip is
some 15-23 cm over the rim, and M0's pours from the narrow-neck bottle spilled 21-121 ml
(docs/results/lstm/). ``LipHeight`` gives the height of the cup's bottom over the glass's
top [m] for the tilt the cup has now: as low as lets the lip, the rim's lowest point, pour
``lip_above_m`` over the rim, while the container's outer wall stays ``clearance_m`` over
the rim wherever it is over the glass (within ``rim_m`` of its axis) and ``floor_m`` or
higher anywhere (the scale and the table lie below). It lowers at most ``descent_m_s``,
starting from ``start_m``, so that the arm keeps up and the liquid does not slosh; it
rises as fast as the tilt needs.

Geometry, in the vertical plane the cup leans in (u horizontal toward the glass, z up;
origin the glass's top centre): the axis a = (s, c) (s = |a_xy|, c = a_z), the wall's
lower side d = (c, -s). The outer wall is the polyline bottom + t a + rho(t) d over the
silhouette's (t, rho) points; its lip at t = h, radius r; the bottom's u is where the lip
rows put it (``cbmc.learners.tilt_stream``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

GLASS_RIM_RADIUS_M = 0.043
"""The glass's outer radius [m] (``cbmc.robots.containers.GLASS``)."""


class LipHeight:
    """The bottom's height over the glass's top for a container's outer ``silhouette``
    ((t [m] along the axis from the outer bottom, outer radius [m]) points, t rising) and
    its lip (``height_m``, ``lip_radius_m``): see the module."""

    def __init__(
        self,
        silhouette: Sequence[tuple[float, float]],
        height_m: float,
        lip_radius_m: float,
        lip_above_m: float = 0.04,
        clearance_m: float = 0.03,
        rim_m: float = GLASS_RIM_RADIUS_M + 0.015,
        floor_m: float = -0.10,
        descent_m_s: float = 0.05,
        start_m: float = 0.08,
    ) -> None:
        points = [(float(t), float(r)) for t, r in silhouette]
        if len(points) < 2 or any(b[0] < a[0] for a, b in zip(points, points[1:], strict=False)):
            raise ValueError("the silhouette needs two or more (t, radius) points, t rising")
        if min(r for _, r in points) <= 0.0 or min(height_m, lip_radius_m, rim_m) <= 0.0:
            raise ValueError("the silhouette's radii, the height, lip radius and rim must be > 0")
        if descent_m_s <= 0.0:
            raise ValueError(f"descent_m_s must be > 0, not {descent_m_s}")
        self.silhouette, self.height_m, self.lip_radius_m = points, height_m, lip_radius_m
        self.lip_above_m, self.clearance_m, self.rim_m = lip_above_m, clearance_m, rim_m
        self.floor_m, self.descent_m_s, self.start_m = floor_m, descent_m_s, start_m
        from cbmc.learners import stream_kernels  # numba, on the first lip height

        self.kernels = stream_kernels
        self.reset()

    @classmethod
    def of(
        cls,
        height_m: float,
        lip_radius_m: float,
        kappa_1_m: float,
        outer_m: float,
        shoulder_m: float,
    ) -> LipHeight:
        """From what a skill is told of the container (``cbmc.learners.scale_skill.CONTEXT``
        and ``outer_radius_m``, ``shoulder_m``): a body of the outer radius up to the
        shoulder, narrowing straight to the lip (outside any real neck: a bottle's shoulder
        narrows first), the wall as thick as outer radius - d / 2."""
        wall = max(outer_m - 1.0 / kappa_1_m, 0.0)
        shoulder = min(max(shoulder_m, 0.0), height_m)
        lip = lip_radius_m + wall
        return cls(((0.0, outer_m), (shoulder, outer_m), (height_m, lip)), height_m, lip_radius_m)

    def reset(self) -> None:
        """A pour begins: the next height descends from ``start_m``; ``numbers``, what the
        kernels take (``stream_kernels.LIP``), made anew from the attributes."""
        self.numbers = np.array(
            [getattr(self, k) for k in self.kernels.LIP]
            + [self.start_m]
            + [v for point in self.silhouette for v in point]
        )

    @property
    def last_m(self) -> float:
        """The last height given [m] (``start_m`` before the first)."""
        return float(self.numbers[self.kernels.LAST])

    def needed_m(self, axis: Sequence[float], bottom_u_m: float) -> float:
        """The lowest bottom height [m] for the cup's ``axis`` (world, unit) with its bottom
        ``bottom_u_m`` from the glass's axis along the lean (negative: short of it)."""
        s, c = math.hypot(axis[0], axis[1]), float(axis[2])
        return self.kernels.lip_needed(self.numbers, s, c, bottom_u_m)

    def step(self, axis: Sequence[float], bottom_u_m: float, dt_s: float) -> float:
        """The bottom height [m] now (``needed_m``, lowering no faster than ``descent_m_s``)."""
        s, c = math.hypot(axis[0], axis[1]), float(axis[2])
        return self.kernels.lip_step(self.numbers, s, c, bottom_u_m, self.descent_m_s * dt_s)
