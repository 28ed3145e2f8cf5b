"""Motion frames (paper 002 Fig. 2): load and validate files, bind placeholders, compile to
phase controllers, and sequence the phases; ``PhaseBounds`` writes the running phase's bounds
(streamed learners, monitors)."""

from cbmc.motion_frame.bounds import PhaseBounds
from cbmc.motion_frame.compile import CompiledPhase, compile_motion_frame
from cbmc.motion_frame.errors import MotionFrameError, Problem
from cbmc.motion_frame.load import MotionFrameLoader, load_motion_frame, parse_motion_frame
from cbmc.motion_frame.sequence import EndReason, PhaseRecord, PhaseSequencer
from cbmc.motion_frame.spec import (
    CHANNEL,
    VELOCITY_KEYS,
    BindError,
    BoundValueError,
    HeldContainer,
    Limit,
    MotionFrame,
    Param,
    check_number,
    check_pair,
    check_param,
    param_limit,
)
from cbmc.motion_frame.write import dump_motion_frame, save_motion_frame

__all__ = [
    "CHANNEL",
    "VELOCITY_KEYS",
    "BindError",
    "BoundValueError",
    "CompiledPhase",
    "EndReason",
    "HeldContainer",
    "Limit",
    "MotionFrame",
    "MotionFrameError",
    "MotionFrameLoader",
    "Param",
    "PhaseBounds",
    "PhaseRecord",
    "PhaseSequencer",
    "Problem",
    "check_number",
    "check_pair",
    "check_param",
    "compile_motion_frame",
    "dump_motion_frame",
    "load_motion_frame",
    "param_limit",
    "parse_motion_frame",
    "save_motion_frame",
]
