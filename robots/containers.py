"""Pouring containers as data: bodies of revolution given by their inner wall.

A container's inner wall is a list of points (z, r): height above the inner floor [m] and
inner radius [m], from the floor (z = 0) up to the lip, the radius linear between points.
Straight cups, tapered cups, cups with a bulge, bottles with a shoulder and a narrow neck, wide
bowls are all such lists. Everything else follows from it: the capacity, the opening, the
level surface of the liquid inside (``profile()`` for ``cbmc.robots.level_surface``).

``CONTAINERS`` holds the named ones, in three groups after paper 000's evaluation (which trains on
9 containers, tests on similar ones and then on a wine bottle and a bottle that lie far outside
them in height and diameter): ``training`` (height 6-15 cm, diameter 5-10 cm), ``similar``
(inside that range), ``novel`` (outside it). ``paper002-cup`` is paper 002's cup (radius 5 cm,
height 10.8 cm). ``cbmc containers`` lists them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cbmc.robots.level_surface import RevolutionProfile

PROFILE_SLICES = 216
"""Slices of every container's profile (paper 002's cup: 0.48 mm each)."""
DEFAULT_CONTAINER = "paper002-cup"
"""What a scene holds unless told otherwise: paper 002's cup."""
GROUPS = ("training", "similar", "novel", "receiving")
"""``receiving``: a container poured into (the glass on the scale), not one to pour from."""
WALL_BOXES = 16
"""Thin boxes around the axis per band of the wall (the MuJoCo scene's walls)."""
LOWEST_GRASP_M = 0.04
"""The hand grasps no lower than this above the container's bottom: its fingers and palm
stay clear of the table while the container stands on it [m]."""


@dataclass(frozen=True)
class Container:
    """A pouring container: ``wall`` the inner wall as (z [m] above the inner floor, inner
    radius [m]) points from z = 0 to the lip; ``wall_m``, ``floor_m`` the thicknesses [m]."""

    name: str
    group: str
    wall: tuple[tuple[float, float], ...]
    description: str = ""
    wall_m: float = 0.004
    floor_m: float = 0.004
    mass_kg: float = 0.12

    def __post_init__(self) -> None:
        what = f"container {self.name!r}"
        if self.group not in GROUPS:
            raise ValueError(f"{what}: group {self.group!r}; use one of {', '.join(GROUPS)}")
        if len(self.wall) < 2:
            raise ValueError(f"{what}: the wall needs at least two (z, r) points")
        z = [float(p[0]) for p in self.wall]
        r = [float(p[1]) for p in self.wall]
        if z[0] != 0.0 or any(b <= a for a, b in zip(z, z[1:], strict=False)):
            raise ValueError(f"{what}: wall heights must start at 0 and increase, got {z}")
        if min(r) <= 0.0 or not all(math.isfinite(v) for v in z + r):
            raise ValueError(f"{what}: wall radii must be finite and positive, got {r}")
        if not (self.wall_m > 0.0 and self.floor_m > 0.0 and self.mass_kg > 0.0):
            raise ValueError(f"{what}: wall, floor and mass must be positive")

    @property
    def inner_height_m(self) -> float:
        """[m] from the inner floor to the lip."""
        return float(self.wall[-1][0])

    @property
    def height_m(self) -> float:
        """[m] overall, from the outer bottom to the lip (h of paper 000)."""
        return self.inner_height_m + self.floor_m

    @property
    def diameter_m(self) -> float:
        """[m] the widest inner diameter (d of paper 000; its body curvature is 2 / d)."""
        return 2.0 * max(float(p[1]) for p in self.wall)

    @property
    def opening_m(self) -> float:
        """[m] the inner diameter of the lip."""
        return 2.0 * float(self.wall[-1][1])

    def radius_at(self, z: np.ndarray | float) -> np.ndarray | float:
        """Inner radius [m] at heights z [m] above the inner floor (linear between points)."""
        zs, rs = zip(*self.wall, strict=True)
        return np.interp(z, zs, rs)

    def profile(self) -> RevolutionProfile:
        """The inner wall as ``PROFILE_SLICES`` equal slices (radius at each slice's middle),
        for the level surface of the liquid inside."""
        heights = np.linspace(0.0, self.inner_height_m, PROFILE_SLICES + 1)
        radii = self.radius_at(0.5 * (heights[:-1] + heights[1:]))
        return RevolutionProfile(tuple(heights.tolist()), tuple(np.asarray(radii).tolist()))

    @property
    def capacity_m3(self) -> float:
        """[m^3] what it holds upright, to the lip (its profile's)."""
        return self.profile().capacity_m3

    @property
    def lip_radius_m(self) -> float:
        """[m] the inner radius of the lip."""
        return float(self.wall[-1][1])

    def wall_bands(self) -> list[WallBand]:
        """The wall as one band per pair of neighbouring (z, r) points, in container axes
        (origin at the outer bottom centre, z along the axis): each a ring of ``WALL_BOXES``
        boxes ``wall_m`` thick on the outside of the inner wall. The lowest band reaches
        down to the bottom, inner joints overlap by half a wall, the lip is exact."""
        bands = []
        last = len(self.wall) - 2
        for k, ((z0, r0), (z1, r1)) in enumerate(zip(self.wall, self.wall[1:], strict=False)):
            z0, z1 = z0 + self.floor_m, z1 + self.floor_m
            length = math.hypot(z1 - z0, r1 - r0)
            dz, dr = (z1 - z0) / length, (r1 - r0) / length  # along the wall, upwards
            below = self.floor_m if k == 0 else 0.5 * self.wall_m  # extend into the floor
            above = 0.0 if k == last else 0.5 * self.wall_m
            mid = 0.5 * (length + above - below)  # the box's centre along the wall
            # centre: on the inner wall at ``mid``, then half a wall outwards (normal (dz, -dr))
            z = z0 + dz * mid - dr * 0.5 * self.wall_m
            r = r0 + dr * mid + dz * 0.5 * self.wall_m
            half_width = (max(r0, r1) + self.wall_m) * math.tan(math.pi / WALL_BOXES) + 0.001
            bands.append(
                WallBand(r, z, 0.5 * (length + above + below), half_width, math.atan2(dr, dz))
            )
        return bands

    @property
    def bottom_radius_m(self) -> float:
        """[m] the outer radius at the bottom (the floor disk's)."""
        return float(self.wall[0][1]) + self.wall_m

    @property
    def outer_radius_m(self) -> float:
        """[m] the widest outer radius (inner radius + wall)."""
        return 0.5 * self.diameter_m + self.wall_m

    @property
    def lip_reach_m(self) -> float:
        """[m] how far from the axis the lip's wall boxes reach (a box's outer corner):
        where the liquid leaves over the lip."""
        band = self.wall_bands()[-1]
        return math.hypot(self.lip_radius_m + self.wall_m, band.half_width_m)

    @property
    def reach_m(self) -> float:
        """[m] how far from the axis any wall box reaches."""
        return max(
            math.hypot(b.radius_m + 0.5 * self.wall_m, b.half_width_m) for b in self.wall_bands()
        )

    @property
    def shoulder_m(self) -> float:
        """[m] above its outer bottom, where a bottle's wall first narrows under 90 % of the
        widest radius above it (a cup's: its height): below it the body is no wider than
        ``outer_radius_m``, above it the wall narrows toward the lip."""
        widest = max(range(len(self.wall)), key=lambda i: self.wall[i][1])
        shoulder = self.inner_height_m
        for (z0, r0), (z1, r1) in zip(self.wall[widest:], self.wall[widest + 1 :], strict=False):
            limit = 0.9 * self.wall[widest][1]
            if r1 < limit:
                shoulder = z0 + (z1 - z0) * (r0 - limit) / (r0 - r1)
                break
        return shoulder + self.floor_m

    @property
    def grasp_height_m(self) -> float:
        """[m] where the hand holds it, above its bottom: half its height, or half the way to
        a bottle's shoulder (``shoulder_m``), never under ``LOWEST_GRASP_M``."""
        return max(LOWEST_GRASP_M, min(0.5 * self.height_m, 0.5 * self.shoulder_m))

    @property
    def grasp_offset_m(self) -> tuple[float, float]:
        """Where the container sits in the hand: (height of the grasp above its bottom,
        distance of its axis from the TCP) [m]. The TCP, between the fingertips, touches
        the outer wall at the grasp height: no wall inside the hand."""
        z = self.grasp_height_m
        inner = float(self.radius_at(max(0.0, z - self.floor_m)))
        return z, inner + self.wall_m


@dataclass(frozen=True)
class WallBand:
    """One band of a container's wall: a ring of boxes whose centres lie at ``radius_m``
    from the axis and ``z_m`` above the bottom [m]; each box ``half_length_m`` along the
    wall, ``half_width_m`` around it, leaning ``lean_rad`` outwards from vertical."""

    radius_m: float
    z_m: float
    half_length_m: float
    half_width_m: float
    lean_rad: float


def _cylinder(radius: float, height: float) -> tuple[tuple[float, float], ...]:
    return ((0.0, radius), (height, radius))


CONTAINERS: dict[str, Container] = {
    c.name: c
    for c in (
        # -- training: height 6-15 cm, diameter 5-10 cm ----------------------------------------
        Container("paper002-cup", "training", _cylinder(0.05, 0.104), "paper 002's cup"),
        Container("espresso-cup", "training", _cylinder(0.028, 0.056), "small straight cup"),
        Container("tumbler", "training", _cylinder(0.035, 0.086), "straight glass"),
        Container("mug", "training", _cylinder(0.041, 0.09), "straight mug"),
        Container("tall-cup", "training", _cylinder(0.03, 0.14), "tall narrow cup"),
        Container("beaker", "training", _cylinder(0.045, 0.12), "tall wide cup"),
        Container("tapered-cup", "training", ((0.0, 0.03), (0.1, 0.042)), "wider at the top"),
        Container(
            "low-tapered-cup", "training", ((0.0, 0.036), (0.072, 0.048)), "low, wide opening"
        ),
        Container(
            "bubble-cup",
            "training",
            ((0.0, 0.03), (0.04, 0.04), (0.08, 0.033)),
            "bulging, narrower lip",
        ),
        # -- similar: inside the training range ----------------------------------------------
        Container("similar-cup", "similar", _cylinder(0.045, 0.1), "straight cup"),
        Container("similar-tumbler", "similar", _cylinder(0.033, 0.11), "straight glass"),
        Container("similar-mug", "similar", _cylinder(0.038, 0.075), "low mug"),
        Container(
            "similar-tapered-cup", "similar", ((0.0, 0.032), (0.12, 0.045)), "wider at the top"
        ),
        Container(
            "similar-bubble-cup",
            "similar",
            ((0.0, 0.035), (0.05, 0.045), (0.1, 0.038)),
            "bulging, narrower lip",
        ),
        # -- novel: far outside it (paper 000: a wine bottle, a blue bottle; a wide cup) -----
        Container(
            "wine-bottle",
            "novel",
            ((0.0, 0.037), (0.19, 0.037), (0.23, 0.0095), (0.296, 0.0095)),
            "30 cm, a long narrow neck",
        ),
        Container(
            "narrow-neck-bottle",
            "novel",
            ((0.0, 0.033), (0.14, 0.033), (0.17, 0.012), (0.206, 0.012)),
            "21 cm, a short narrow neck",
        ),
        Container("measuring-cup", "novel", _cylinder(0.065, 0.082), "13 cm wide, low"),
    )
}
"""The named pouring containers (``CONTAINERS[name]``), in the first three groups of
``GROUPS``."""

GLASS = Container(
    "glass", "receiving", _cylinder(0.04, 0.116), "the glass on the scale", 0.003, 0.004, 0.15
)
"""The glass the glass scene pours into (radius 4 cm, 12 cm high)."""


def container(name: str) -> Container:
    """The container of that name; ValueError listing the names otherwise."""
    try:
        return CONTAINERS[name]
    except KeyError:
        raise ValueError(
            f"unknown container {name!r}; containers: {', '.join(CONTAINERS)}"
        ) from None


def table_lines() -> list[str]:
    """``cbmc containers``: a header, then one line per container: name, height [cm],
    diameter [cm], capacity [ml], opening [cm], group."""
    lines = [
        f"{'name':<20} {'height_cm':>9} {'diameter_cm':>11} {'capacity_ml':>11} "
        f"{'opening_cm':>10}  group"
    ]
    for c in CONTAINERS.values():
        lines.append(
            f"{c.name:<20} {c.height_m * 100:9.1f} {c.diameter_m * 100:11.1f} "
            f"{c.capacity_m3 * 1e6:11.1f} {c.opening_m * 100:10.1f}  {c.group}"
        )
    return lines
