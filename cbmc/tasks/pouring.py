"""The pouring task functions of paper 002 Sec. IV-C, eqs. 12-16.

Three point features: the cup's bottom centre C_B (origin of the cup frame), the cup's top
centre C_T = C R [0, 0, h]^T + C p (h the cup's height: paper 002's is the container
``paper002-cup`` of ``cbmc containers``) and the maker's top centre M_T
(origin of the maker frame). From them

    e1 = C_B p - M_T p      (eq. 12)
    e2 = C_T p - M_T p      (eq. 13)
    e3 = C_T p - C_B p      (eq. 14)

Phases 1 and 3 constrain [e1; e3] (eq. 15), phase 2 constrains [e2; e3] (eq. 16).
"""

from __future__ import annotations

from dataclasses import dataclass

from cbmc.tasks.axis_component import AxisComponent
from cbmc.tasks.point import PointFeature
from cbmc.tasks.relative_position import RelativePosition


@dataclass(frozen=True)
class PouringTasks:
    """e1, e2, e3 of paper 002 for a cup frame and a target (maker) frame."""

    e1: RelativePosition
    e2: RelativePosition
    e3: RelativePosition

    @staticmethod
    def build(cup_frame: str, target_frame: str, cup_height: float) -> PouringTasks:
        """e1, e2, e3 for a cup of height ``cup_height`` [m] (its top centre that far up
        its axis)."""
        bottom = PointFeature(cup_frame)
        top = PointFeature(cup_frame, (0.0, 0.0, cup_height))
        target = PointFeature(target_frame)
        return PouringTasks(
            e1=RelativePosition(bottom, target),
            e2=RelativePosition(top, target),
            e3=RelativePosition(top, bottom),
        )

    def components(self, name: str) -> tuple[AxisComponent, AxisComponent, AxisComponent]:
        """The x, y, z world components of e1, e2 or e3 (one task row each)."""
        vector = {"e1": self.e1, "e2": self.e2, "e3": self.e3}[name]
        return tuple(AxisComponent(vector, axis) for axis in ("x", "y", "z"))  # type: ignore[return-value]
