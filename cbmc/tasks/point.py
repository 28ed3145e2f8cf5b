"""Point features fixed in a frame (paper 002 Sec. IV-C).

A point with offset o [m] in frame F has world position

    p = R_F o + p_F

and, with (v_F, omega_F) = J_F c_dot the world-aligned twist of F's origin,

    p_dot = v_F + omega_F x (R_F o)   =>   J = J_v - [R_F o]_x J_omega.

Example: the cup's top centre is ``PointFeature("cup", (0, 0, h))`` for a cup frame
at the bottom centre and a cup of height h, i.e. C_T p = C R [0, 0, h]^T + C p.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from cbmc.kinematics import KinematicState
from cbmc.tasks.task import TaskFunction


@dataclass(frozen=True)
class PointFeature(TaskFunction):
    """World position [m] of a point fixed in ``frame`` at ``offset`` [m] (frame axes)."""

    frame: str
    offset: Sequence[float] = (0.0, 0.0, 0.0)
    _offset: np.ndarray = field(init=False, repr=False, compare=False)
    _has_offset: bool = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        offset = np.asarray(self.offset, dtype=float)
        if offset.shape != (3,) or not np.all(np.isfinite(offset)):
            raise ValueError(f"point offset must be 3 finite numbers [m], got {self.offset!r}")
        offset.flags.writeable = False
        object.__setattr__(self, "offset", tuple(float(v) for v in offset))
        object.__setattr__(self, "_offset", offset)
        object.__setattr__(self, "_has_offset", bool(np.any(offset != 0.0)))

    @property
    def dim(self) -> int:
        return 3

    def frames(self) -> frozenset[str]:
        return frozenset({self.frame})

    def evaluate(self, state: KinematicState) -> tuple[np.ndarray, np.ndarray]:
        rotation, origin = state.pose(self.frame)
        jac = state.jacobian(self.frame)
        if not self._has_offset:
            return origin, jac[:3]
        memo = state.memo  # an offset point costs a few matrix products: share it per cycle
        hit = memo.get(id(self))
        if hit is None:
            r = rotation @ self._offset
            x, y, z = r.tolist()
            skew = np.array(((0.0, -z, y), (z, 0.0, -x), (-y, x, 0.0)))
            hit = memo[id(self)] = (origin + r, jac[:3] - skew @ jac[3:])
        return hit
