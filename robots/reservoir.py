"""The liquid inside the held container: a level-surface reservoir that flows over the lip.

MuJoCo has no liquid. Inside the container the liquid is its volume at rest below a level
surface (exact geometry, ``cbmc.robots.level_surface``); where that surface stands above the
lip it flows over by a weir law, and every ``particle_ml`` that has flowed out leaves as a
MuJoCo sphere at the lip with the flow's velocity, so that flight, landing, splashing,
spilling and the scale stay physics. Each element ds of the lip under a local head h passes

    q_inertial = C_d (2/3) sqrt(2 g) h^1.5        (sharp-crested weir, per unit width)
    q_viscous  = rho g h^3 / (3 mu)               (gravity film of a viscous liquid)
    q = q_inertial q_viscous / (q_inertial + q_viscous)   (the slower one governs)

so water follows the weir and a batter the film law. The weir holds while the head is small
beside the opening; the opening itself bounds it (a narrow neck under a deep head):

    Q <= C_d * integral over the submerged part of the opening's disk of sqrt(2 g depth) dA

(the orifice law; the smaller of weir and orifice governs, as where a drain's inlet passes
from weir to orifice flow). Over the weir a particle leaves its lip point outwards, across
the crest; under the orifice law it leaves as a jet does, normal to the opening (along the
axis, out of the mouth) at Torricelli's sqrt(2 g h) of its point's head h. (Before, the
orifice's outflow left each point of the wetted arc radially: a horizontal neck under the
liquid sprayed sideways across its opening.) Once the liquid covers the whole opening, the
air that replaces it has to enter through the same opening against the outflow (a bottle
glugs), and the outflow is held to the counter-current flooding limit of Wallis (1969,
"One-dimensional two-phase flow"): sqrt(j_G*) + sqrt(j_L*) = C with j_k* = j_k sqrt(rho_k /
(g D (rho_L - rho_G))), C = ``FLOODING_C``, the air's flux j_G equal to the liquid's j_L.
Through the wine bottle's 19 mm neck that is 45.7 ml/s (750 ml in 16 s); a 10 cm cup's
opening 2.9 l/s.
A container turned past 90 degrees faster than it could flow out (its level below the whole
lip: nothing of the liquid lies inside it below the lip) empties through its opening as an
orifice, Q = C_d pi r_lip^2 sqrt(2 g d), d the depth of the liquid hanging past the lip, under
the same flooding limit. The volume in the container is whole
particles (``in_cup``) less the outflow not yet emitted (``pending_m3``, under one particle,
at most ``PENDING_MAX`` while no particle finds room at the lip):
the counts of the ground truth stay integers and are conserved exactly, while the mass the
wrist feels (``mass_kg``, ``com_local``) decreases smoothly. The surface is level to gravity:
no sloshing under the arm's accelerations (docs/plant.md).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from cbmc.robots.level_surface import LevelSurface, RevolutionProfile

LIP_POINTS = 72
"""Points along the lip at which the local head and flow are evaluated."""
RELEASE_TRIES = 4
"""Lip points tried per particle before the outflow waits for room (a pile at the lip)."""
_EVEN = np.ones(LIP_POINTS)  # read only
PENDING_MAX = 2
"""The outflow not yet emitted never exceeds this many particles' volume."""
OPENING_POINTS = 16
"""Chords of the opening's submerged part over which the orifice law is integrated."""
FLOODING_C = 0.725
"""Wallis's flooding constant for a sharp-edged end (0.88-1.0 for rounded ones)."""
AIR_DENSITY_KG_M3 = 1.2
LIQUID_SHARE_FLOODED = 0.5
"""The share of the opening the outflow takes while air comes in through the rest (its
speed out is the flow over that area)."""


@dataclass(frozen=True)
class Emission:
    """One particle leaving over the lip: where [m] and how fast [m/s], in world axes."""

    position: np.ndarray
    velocity: np.ndarray


class Reservoir:
    """The liquid in one container: ``particles`` quanta of ``particle_m3`` each at the start.

    ``step(rotation, origin, twist, dt, release)`` advances the outflow by dt [s] for the
    container's pose (rotation (3, 3) container -> world, origin (3,) [m]) and twist
    ([v; omega] of the origin, world axes); ``release(position, velocity)`` places one
    particle and says whether it fitted (none is placed into another: where liquid already
    stands at the lip the outflow waits). ``outer_radius_m``: where an emitted particle is
    placed, its surface clear of the container's outer wall [m]."""

    def __init__(
        self,
        profile: RevolutionProfile,
        floor_m: float,
        particles: int,
        particle_m3: float,
        density_kg_m3: float,
        viscosity_pa_s: float,
        discharge_coefficient: float,
        outer_radius_m: float,
        particle_radius_m: float,
        gravity_m_s2: float,
        rng: np.random.Generator,
    ) -> None:
        self.surface = LevelSurface.of(profile)
        self.floor_m = floor_m  # the inner floor's height in container axes [m]
        self.in_cup = particles
        self.pending_m3 = 0.0
        self.particle_m3 = particle_m3
        self.density = density_kg_m3
        self._weir = discharge_coefficient * (2.0 / 3.0) * math.sqrt(2.0 * gravity_m_s2)
        self._film = density_kg_m3 * gravity_m_s2 / (3.0 * viscosity_pa_s)
        self._release_radius = outer_radius_m + particle_radius_m + 0.0005
        self._particle_r, self._g = particle_radius_m, gravity_m_s2
        self._orifice = discharge_coefficient
        self._rng = rng
        self._lip_r = profile.lip_radius_m
        self._lip_z = profile.height_m
        phi = np.linspace(-math.pi, math.pi, LIP_POINTS, endpoint=False)
        self._cos_phi, self._sin_phi = np.cos(phi), np.sin(phi)
        self._ds = 2 * math.pi * self._lip_r / LIP_POINTS
        # the submerged part of the opening's disk as chords from its lowest point u = -r up
        # to the surface, u = -r + span sin^2(a) at midpoints a of (0, pi/2): the square roots
        # of both ends (the chord's width, the depth) become smooth in a
        # (as plain floats: a Python loop over 16 of them is 5x faster than NumPy at 1 kHz)
        a = (np.arange(OPENING_POINTS) + 0.5) * (0.5 * math.pi / OPENING_POINTS)
        da = 0.5 * math.pi / OPENING_POINTS
        self._chords = [(math.sin(x) ** 2, math.sin(2.0 * x) * da) for x in a.tolist()]
        self._opening_m2 = math.pi * self._lip_r**2
        self._flood_m3_s = flooding_flow_m3_s(
            2.0 * self._lip_r, density_kg_m3, AIR_DENSITY_KG_M3, gravity_m_s2
        )
        self.flow_m3_s = 0.0  # this step's outflow rate
        self.state = self.surface.state(0.0, self.volume_m3)
        self._axes = np.array([1.0, 0.0])  # canonical x in container axes (xy)

    @property
    def volume_m3(self) -> float:
        """[m^3] the liquid in the container (whole particles less the pending outflow)."""
        return max(0.0, self.in_cup * self.particle_m3 - self.pending_m3)

    @property
    def mass_kg(self) -> float:
        return self.density * self.volume_m3

    def com_local(self) -> np.ndarray:
        """The liquid's centre of mass [m] in container axes (origin: the outer bottom)."""
        cx, (ux, uy) = self.state.com_x_m, self._axes
        return np.array([cx * ux, cx * uy, self.floor_m + self.state.com_z_m])

    def step(
        self,
        rotation: np.ndarray,
        origin: np.ndarray,
        twist: np.ndarray,
        dt: float,
        release: Callable[[np.ndarray, np.ndarray], bool],
    ) -> list[Emission]:
        """The particles released this step."""
        up = rotation[2]  # world z in container axes (row 2 of R is R^T e_z)
        sin_t = math.hypot(up[0], up[1])
        theta = math.atan2(sin_t, up[2])
        if sin_t > 1e-12:
            self._axes = np.array([up[0] / sin_t, up[1] / sin_t])
        # heights in the surface's frame are measured from the inner floor
        self.state = self.surface.state(theta, self.volume_m3)
        self.flow_m3_s = 0.0
        if self.in_cup == 0:
            return []
        if self.state.head_m > 0.0:
            # local head along the lip: canonical lip point (r cos phi, r sin phi, z_lip)
            heights = self._lip_z * up[2] + self._lip_r * self._cos_phi * sin_t
            head = np.maximum(self.state.level_m - heights, 0.0)
            q_in = self._weir * head**1.5
            q_visc = self._film * head**3
            q_el = np.where(head > 0, q_in * q_visc / np.maximum(q_in + q_visc, 1e-300), 0.0)
            flow = float(q_el.sum()) * self._ds
            speeds = q_el / np.maximum((2.0 / 3.0) * head, 1e-9)  # mean speed over the crest
            outwards = None
            # the opening bounds the weir: the orifice law over its submerged part
            orifice = self._orifice_m3_s(self.state.level_m - self._lip_z * up[2], sin_t)
            if orifice < flow:  # a jet through the opening, normal to it (Torricelli)
                flow, speeds = orifice, np.sqrt(2.0 * self._g * head)
                outwards = rotation[:, 2]  # along the axis, out of the mouth
            if self._flood_m3_s < flow and head.min() > 0.0:  # the opening drowned: it glugs
                flow = self._flood_m3_s
                speeds = flow / (LIQUID_SHARE_FLOODED * self._opening_m2) * _EVEN
                outwards = rotation[:, 2]  # along the axis, out of the mouth
        elif theta > 0.5 * math.pi and self.volume_m3 > self.surface.volume_below_lip_m3(theta):
            # the level below the whole lip (turned over faster than it could flow out):
            # the container holds nothing below its lip, the rest hangs in its mouth and
            # falls out through the opening (an orifice of the lip's area). Only past 90
            # degrees: short of it the cylinder over the lip holds any excess as a head, so
            # a head at or under zero with the volume over what the cup holds below its lip
            # is the two tables' interpolation at the onset (a hair either way), where
            # nothing flows (it shot the particle up the axis at 0.47 m/s)
            depth = max(-self.state.head_m, 2.0 * self._particle_r)
            speed = math.sqrt(2.0 * self._g * depth)
            flow = self._orifice * self._opening_m2 * speed
            if self._flood_m3_s < flow:  # the air comes in through the same opening
                flow = self._flood_m3_s
                speed = flow / (LIQUID_SHARE_FLOODED * self._opening_m2)
            q_el = _EVEN  # every lip point alike
            speeds = speed * _EVEN
            outwards = rotation[:, 2]  # along the axis, out of the mouth
        else:
            return []
        # never below the lip within one step (explicit Euler of dV/dt = -q stays stable)
        excess = self.volume_m3 - self.surface.volume_below_lip_m3(theta)
        out = min(flow * dt, max(excess, 0.0))
        # where no particle finds room at the lip the outflow waits: it never runs more than
        # PENDING_MAX particles ahead of what has left (else the mass would leave unseen)
        out = min(out, max(0.0, PENDING_MAX * self.particle_m3 - self.pending_m3))
        self.flow_m3_s = out / dt
        self.pending_m3 += out
        emissions: list[Emission] = []
        if self.pending_m3 < self.particle_m3:
            return emissions
        cumulative = np.cumsum(q_el)
        cumulative /= cumulative[-1]
        ux, uy = self._axes
        lip_height = self._lip_z + self.floor_m
        while self.pending_m3 >= self.particle_m3 and self.in_cup > 0:
            for _ in range(RELEASE_TRIES):
                k = min(int(np.searchsorted(cumulative, self._rng.random())), LIP_POINTS - 1)
                # canonical angle phi -> container axes: rotate by the canonical x direction
                c, s = self._cos_phi[k], self._sin_phi[k]
                radial = np.array([c * ux - s * uy, c * uy + s * ux, 0.0])
                lever = rotation @ (self._release_radius * radial + np.array([0, 0, lip_height]))
                position = origin + lever
                direction = rotation @ radial if outwards is None else outwards
                velocity = twist[:3] + _cross(twist[3:], lever) + speeds[k] * direction
                if release(position, velocity):
                    break
            else:
                break  # no room at the lip this step: the outflow waits
            emissions.append(Emission(position, velocity))
            self.pending_m3 -= self.particle_m3
            self.in_cup -= 1
        return emissions

    def _orifice_m3_s(self, above_centre_m: float, sin_t: float) -> float:
        """[m^3/s] C_d times the integral of sqrt(2 g depth) over the opening's disk below a
        surface ``above_centre_m`` over its centre, the disk tilted by asin(sin_t)."""
        r = self._lip_r
        top = r if sin_t * r <= above_centre_m else above_centre_m / max(sin_t, 1e-12)
        span = min(top, r) + r  # the submerged chords: u in [-r, -r + span]
        if span <= 0.0:
            return 0.0
        total, two_g, rr = 0.0, 2.0 * self._g, r * r
        for s2, du in self._chords:  # u = span s2 - r, du / span
            u = span * s2 - r
            depth, half_width2 = above_centre_m - u * sin_t, rr - u * u
            if depth > 0.0 and half_width2 > 0.0:  # sqrt(2 g depth) times the chord's width
                total += math.sqrt(two_g * depth * half_width2) * du
        return self._orifice * span * 2.0 * total

    def absorb(self, count: int) -> None:
        """Particles that fell back into the container rejoin its liquid."""
        self.in_cup += count


def flooding_flow_m3_s(
    diameter_m: float, liquid_kg_m3: float, gas_kg_m3: float, gravity_m_s2: float
) -> float:
    """[m^3/s] the most liquid an opening of that diameter passes while the same volume of gas
    comes in through it: Wallis's sqrt(j_G*) + sqrt(j_L*) = FLOODING_C with j_G = j_L."""
    scale = (gravity_m_s2 * diameter_m * (liquid_kg_m3 - gas_kg_m3)) ** 0.5
    j = FLOODING_C**2 * scale / (liquid_kg_m3**0.25 + gas_kg_m3**0.25) ** 2  # [m/s]
    return j * math.pi * diameter_m**2 / 4.0


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b of two 3-vectors (np.cross costs ~50 us per call)."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )
