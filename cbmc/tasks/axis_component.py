"""Component of a 3-D task vector along an axis (one row of eqs. 15-16 of paper 002).

For a vector task v(c) [m] and a unit axis a fixed in frame F (a_w = R_F a in the world):

    e = a_w . v,   J = a_w^T J_v + (a_w x v)^T J_omega(F)

The second term vanishes for axes fixed in the world or in an uncontrolled frame (e.g. the
pancake maker's z axis); it is kept for axes that turn with the driven object.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from cbmc.kinematics import KinematicState
from cbmc.tasks.task import TaskFunction

_AXES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}


@dataclass(frozen=True)
class AxisComponent(TaskFunction):
    """Scalar component [m] of ``vector`` along ``axis`` (given in ``axis_frame``).

    ``axis`` is a 3-vector (normalised here) or one of ``"x"``, ``"y"``, ``"z"``.
    """

    vector: TaskFunction
    axis: Sequence[float] | str
    axis_frame: str = "world"
    _axis: np.ndarray = field(init=False, repr=False, compare=False)  # (1, 3) row

    def __post_init__(self) -> None:
        if self.vector.dim != 3:
            raise ValueError(f"AxisComponent needs a 3-D vector task, got dim {self.vector.dim}")
        raw = _AXES.get(self.axis, None) if isinstance(self.axis, str) else self.axis
        if raw is None:
            raise ValueError(f"unknown axis {self.axis!r}; use 'x', 'y', 'z' or a 3-vector")
        axis = np.asarray(raw, dtype=float)
        norm = float(np.linalg.norm(axis)) if axis.shape == (3,) else 0.0
        if not np.isfinite(norm) or norm < 1e-12:
            raise ValueError(f"axis must be a non-zero finite 3-vector, got {self.axis!r}")
        row = (axis / norm)[None, :]
        row.flags.writeable = False
        object.__setattr__(self, "axis", tuple(float(v) for v in row[0]))
        object.__setattr__(self, "_axis", row)

    @property
    def dim(self) -> int:
        return 1

    def frames(self) -> frozenset[str]:
        return self.vector.frames() | {self.axis_frame}

    def evaluate(self, state: KinematicState) -> tuple[np.ndarray, np.ndarray]:
        v, jv = self.vector.evaluate(state)
        if self.axis_frame == "world":
            return self._axis @ v, self._axis @ jv
        rotation, _ = state.pose(self.axis_frame)
        a = rotation @ self._axis[0]
        jacobian = a @ jv
        if state.is_model_frame(self.axis_frame):
            jw = state.jacobian(self.axis_frame)[3:]
            a_cross_v = np.array(
                [a[1] * v[2] - a[2] * v[1], a[2] * v[0] - a[0] * v[2], a[0] * v[1] - a[1] * v[0]]
            )
            jacobian = jacobian + a_cross_v @ jw
        return np.array([a @ v]), jacobian[None, :]
