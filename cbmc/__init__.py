"""cbmc: constraint-based motion control with motion-phase bounds learned from demonstrations.

The core (this package's controller, tasks and QP) follows paper 002 Sec. III-B / IV-C; see
docs/controller.md.
"""

from cbmc.constraints import TaskConstraint, VelocityLimits
from cbmc.controller import DEFAULT_MU, ControllerStatus, Observation, PhaseController
from cbmc.errors import CbmcError, ConfigurationError, SolverUnavailableError
from cbmc.kinematics import KinematicModel, KinematicState, Pose
from cbmc.motion_frame import (
    BindError,
    MotionFrame,
    MotionFrameError,
    PhaseBounds,
    PhaseSequencer,
    compile_motion_frame,
    load_motion_frame,
)
from cbmc.qp.backends import available_solvers
from cbmc.tasks import (
    AxisComponent,
    JointMargin,
    PointFeature,
    PouringTasks,
    RelativePosition,
    TaskFunction,
)

__version__ = "0.2.0"

__all__ = [
    "BindError",
    "MotionFrame",
    "MotionFrameError",
    "PhaseBounds",
    "PhaseSequencer",
    "compile_motion_frame",
    "load_motion_frame",
    "DEFAULT_MU",
    "AxisComponent",
    "CbmcError",
    "ConfigurationError",
    "ControllerStatus",
    "KinematicModel",
    "KinematicState",
    "JointMargin",
    "Observation",
    "PhaseController",
    "PointFeature",
    "Pose",
    "PouringTasks",
    "RelativePosition",
    "SolverUnavailableError",
    "TaskConstraint",
    "TaskFunction",
    "VelocityLimits",
    "available_solvers",
]
