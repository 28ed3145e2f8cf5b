"""Relative position of two points (paper 002 eqs. 12-14).

    e = p_a - p_b   [m],   J = J_a - J_b.

e1 = C_B p - M_T p, e2 = C_T p - M_T p and e3 = C_T p - C_B p are all of this form.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cbmc.kinematics import KinematicState
from cbmc.tasks.point import PointFeature
from cbmc.tasks.task import TaskFunction


@dataclass(frozen=True)
class RelativePosition(TaskFunction):
    """World-frame vector from point ``b`` to point ``a`` [m]."""

    a: PointFeature
    b: PointFeature

    @property
    def dim(self) -> int:
        return 3

    def frames(self) -> frozenset[str]:
        return self.a.frames() | self.b.frames()

    def evaluate(self, state: KinematicState) -> tuple[np.ndarray, np.ndarray]:
        pa, ja = self.a.evaluate(state)
        pb, jb = self.b.evaluate(state)
        if not state.is_model_frame(self.b.frame):  # b does not move with c_dot
            return pa - pb, ja
        return pa - pb, ja - jb
