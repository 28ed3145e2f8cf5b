"""The liquids, and where each particle of the liquid is: in the cup, in flight, poured or
spilled.

The liquid in the held cup is a level-surface reservoir (``cbmc.robots.reservoir``) whose
volume is whole particles: a particle is *in cup* while it is part of that volume (parked out
of the scene, asleep), *in flight* from when it leaves over the lip, *poured* once it has come
to rest on the target, *spilled* once it has come to rest anywhere else. Poured and spilled
are final; an emitted particle that falls back into the cup rejoins the reservoir. Every
particle is in exactly one state, so poured + spilled + in cup + in flight = total. A
particle's volume is its sphere's own volume (``LiquidSpec.particle_ml``).
"""

from __future__ import annotations

import enum
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np


@dataclass(frozen=True)
class LiquidSpec:
    """A liquid: its density and viscosity, and the spheres it leaves the cup as.

    ``viscosity_pa_s`` sets how it flows over the lip (``cbmc.robots.reservoir``: a weir for
    water, a gravity film for a batter); ``discharge_coefficient`` is the weir's C_d. Each
    sphere of radius ``particle_radius_m`` carries its own volume of liquid;
    ``particle_friction`` is the sliding friction between spheres once out of the cup (0:
    frictionless, they spread like water; a batter's stick and stay where they land)."""

    name: str
    density_kg_m3: float
    viscosity_pa_s: float
    particle_radius_m: float = 0.0056  # 0.736 ml: paper 002 counted 0.73 ml per sphere
    discharge_coefficient: float = 0.6
    particle_friction: float = 0.0

    def __post_init__(self) -> None:
        for what in ("density_kg_m3", "viscosity_pa_s", "particle_radius_m"):
            value = getattr(self, what)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"liquid {self.name!r}: {what} must be positive, got {value}")

    @property
    def particle_volume_m3(self) -> float:
        return 4.0 / 3.0 * math.pi * self.particle_radius_m**3

    @property
    def particle_ml(self) -> float:
        return self.particle_volume_m3 * 1e6

    @property
    def particle_mass_kg(self) -> float:
        return self.density_kg_m3 * self.particle_volume_m3


LIQUIDS = {
    "water": LiquidSpec("water", density_kg_m3=998.0, viscosity_pa_s=1.0e-3),
    "batter": LiquidSpec("batter", density_kg_m3=1050.0, viscosity_pa_s=1.0, particle_friction=0.3),
}
"""The named liquids (``SceneConfig(liquid=LIQUIDS[name])``, ``benchmarks/liquid.py
--liquid``): water, and a pancake batter (paper 002's liquid; a
typical batter is 1-10 Pa s)."""


class ParticleState(enum.IntEnum):
    IN_CUP = 0
    IN_FLIGHT = 1
    POURED = 2
    SPILLED = 3


@dataclass(frozen=True)
class ParticleCounts:
    in_cup: int
    in_flight: int
    poured: int
    spilled: int

    @property
    def total(self) -> int:
        return self.in_cup + self.in_flight + self.poured + self.spilled

    @property
    def landed(self) -> int:
        return self.poured + self.spilled

    def to_dict(self) -> dict[str, int]:
        return {
            "poured": self.poured,
            "spilled": self.spilled,
            "in_cup": self.in_cup,
            "in_flight": self.in_flight,
            "total": self.total,
        }


@dataclass(frozen=True)
class TargetRegion:
    """Where resting particles count as poured: a vertical cylinder [m] in world axes."""

    center_xy: tuple[float, float]
    radius: float
    z_min: float
    z_max: float

    def contains(self, positions: np.ndarray) -> np.ndarray:
        """(N,) bool: which of the (N, 3) positions [m] lie inside the region."""
        dx = positions[:, 0] - self.center_xy[0]
        dy = positions[:, 1] - self.center_xy[1]
        return (
            (dx * dx + dy * dy <= self.radius**2)
            & (positions[:, 2] >= self.z_min)
            & (positions[:, 2] <= self.z_max)
        )


class ParticleClassifier:
    """Per-step classification of the N particles that have left the cup (vectorised over
    those only: the parked ones are in the cup by definition).

    ``inner_wall``: the cup's inner wall as (z, r) points [m] in cup axes, from the inner
    floor to the lip (radius linear between them); an emitted particle whose centre enters
    the space it encloses falls back into the liquid (``update`` returns it). One that clings
    to the cup's outside (within ``cling_m`` of its outer radius ``outer_radius``) is still
    in flight: only what rests off the cup has landed."""

    def __init__(
        self,
        n: int,
        inner_wall: Sequence[tuple[float, float]],
        target: TargetRegion,
        outer_radius: float | None = None,
        cling_m: float = 0.0,
        rest_speed: float = 0.03,
        rest_time_steps: int = 50,
    ) -> None:
        self.state = np.full(n, ParticleState.IN_CUP, dtype=np.int8)
        self._rest_steps = np.zeros(n, dtype=np.int32)
        z, r = (np.array(column, dtype=float) for column in zip(*inner_wall, strict=True))
        self._wall_z, self._wall_r = z, r
        self._cylinder_r2 = float(r[0]) ** 2 if np.all(r == r[0]) else None  # the fast case
        self._cup_z = (float(z[0]), float(z[-1]))
        cup_height = self._cup_z[1]
        reach = (outer_radius if outer_radius is not None else float(r.max())) + cling_m
        self._cling_r2 = reach**2
        self._cling_z = (-cling_m, cup_height + cling_m)
        self._rest_speed2 = rest_speed**2
        self._rest_steps_needed = rest_time_steps
        self._target = target
        self._target_motion: tuple[Any, ...] | None = None

    @property
    def target(self) -> TargetRegion:
        return self._target

    def move_target(
        self,
        center_xy: tuple[float, float],
        origin: np.ndarray,
        linear: np.ndarray,
        angular: np.ndarray,
        carrier: tuple[tuple[float, float], float],
    ) -> None:
        """A target that moves (a turntable): its region's centre now, and the motion of the
        body that carries it (``origin`` [m], velocity there [m/s] and angular velocity
        [rad/s], world) over the disk ``carrier`` ((centre xy, radius) [m]): a particle on
        that disk rests when it is still relative to it."""
        self._target = replace(self._target, center_xy=center_xy)
        self._target_motion = (origin, linear, angular, carrier)

    def emit(self, index: int) -> None:
        """Particle ``index`` has left the cup."""
        self.state[index] = ParticleState.IN_FLIGHT
        self._rest_steps[index] = 0

    def update(
        self,
        active: np.ndarray,
        positions: np.ndarray,
        velocities: np.ndarray,
        cup_rotation: np.ndarray,
        cup_origin: np.ndarray,
    ) -> np.ndarray:
        """``active``: indices of the particles in flight (their positions and velocities,
        (k, 3) world [m], [m/s]); cup pose in the world. Returns the indices that fell back
        into the cup (now in the cup again)."""
        if len(active) == 0:
            return active
        local = (positions - cup_origin) @ cup_rotation
        radial2 = local[:, 0] ** 2 + local[:, 1] ** 2
        if self._cylinder_r2 is not None:
            wall_r2: np.ndarray | float = self._cylinder_r2
        else:
            wall_r2 = np.interp(local[:, 2], self._wall_z, self._wall_r) ** 2
        in_cup = (
            (radial2 <= wall_r2) & (local[:, 2] >= self._cup_z[0]) & (local[:, 2] <= self._cup_z[1])
        )
        clinging = (
            (radial2 <= self._cling_r2)
            & (local[:, 2] >= self._cling_z[0])
            & (local[:, 2] <= self._cling_z[1])
        )
        on_target = self._target.contains(positions)
        if self._target_motion is not None:
            origin, linear, angular, ((cx, cy), radius) = self._target_motion
            on = (positions[:, 0] - cx) ** 2 + (positions[:, 1] - cy) ** 2 <= radius * radius
            if on.any():  # still relative to the disk that carries them
                velocities = velocities.copy()
                lx, ly, lz = (positions[on] - origin).T
                wx, wy, wz = angular  # omega x lever, written out (np.cross: slow on few)
                moved = np.stack([wy * lz - wz * ly, wz * lx - wx * lz, wx * ly - wy * lx], 1)
                velocities[on] -= linear + moved
        slow = np.einsum("ij,ij->i", velocities, velocities) <= self._rest_speed2
        slow &= ~clinging
        rest = self._rest_steps[active] = np.where(slow, self._rest_steps[active] + 1, 0)
        resting = rest >= self._rest_steps_needed
        new = np.full(len(active), ParticleState.IN_FLIGHT, dtype=np.int8)
        new[resting & on_target] = ParticleState.POURED
        new[resting & ~on_target] = ParticleState.SPILLED
        new[in_cup] = ParticleState.IN_CUP
        self.state[active] = new
        return active[in_cup]

    def counts(self) -> ParticleCounts:
        c = np.bincount(self.state, minlength=4)
        return ParticleCounts(int(c[0]), int(c[1]), int(c[2]), int(c[3]))


@dataclass(frozen=True, slots=True)
class GroundTruth:
    """What the liquid really did by one step (``PouringPlant.ground_truth()``): for
    evaluation and reports only, never for learners or monitors (they read ``Sensors``).
    ``particle_ml`` [ml] per particle."""

    time_s: float  # [s] plant time
    step: int  # plant steps since reset
    counts: ParticleCounts
    particle_ml: float  # [ml] volume of one particle
    states: np.ndarray  # (N,) int8 ParticleState per particle (read-only copy)

    @property
    def out_of_cup(self) -> int:
        """Particles that have left the cup: poured + spilled + in flight."""
        return self.counts.total - self.counts.in_cup

    @property
    def out_of_cup_ml(self) -> float:
        """[ml] volume out of the cup (poured + spilled + in flight)."""
        return self.out_of_cup * self.particle_ml

    @property
    def out_of_cup_m3(self) -> float:
        """[m^3] volume out of the cup."""
        return self.out_of_cup_ml * 1e-6

    @property
    def poured_ml(self) -> float:
        return self.counts.poured * self.particle_ml

    @property
    def spilled_ml(self) -> float:
        return self.counts.spilled * self.particle_ml

    @property
    def in_cup_ml(self) -> float:
        return self.counts.in_cup * self.particle_ml

    @property
    def in_flight_ml(self) -> float:
        return self.counts.in_flight * self.particle_ml
