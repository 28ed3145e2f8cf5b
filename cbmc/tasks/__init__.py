"""Task functions e = f_e(o) with analytic Jacobians (paper 002 eqs. 6, 12-16)."""

from cbmc.tasks.axis_component import AxisComponent
from cbmc.tasks.joint_margin import JointMargin
from cbmc.tasks.point import PointFeature
from cbmc.tasks.pouring import PouringTasks
from cbmc.tasks.relative_position import RelativePosition
from cbmc.tasks.task import TaskFunction

__all__ = [
    "AxisComponent",
    "JointMargin",
    "PointFeature",
    "PouringTasks",
    "RelativePosition",
    "TaskFunction",
]
