"""Motion frames (paper 002 Fig. 2): load and validate files, bind placeholders, compile to
phase controllers, and sequence the phases."""

from cbmc.motion_frame.compile import CompiledPhase, compile_motion_frame
from cbmc.motion_frame.errors import MotionFrameError, Problem
from cbmc.motion_frame.load import load_motion_frame, parse_motion_frame
from cbmc.motion_frame.sequence import EndReason, PhaseRecord, PhaseSequencer
from cbmc.motion_frame.spec import VELOCITY_KEYS, BindError, MotionFrame, Param
from cbmc.motion_frame.write import dump_motion_frame, save_motion_frame

__all__ = [
    "VELOCITY_KEYS",
    "BindError",
    "CompiledPhase",
    "EndReason",
    "MotionFrame",
    "MotionFrameError",
    "Param",
    "PhaseRecord",
    "PhaseSequencer",
    "Problem",
    "compile_motion_frame",
    "dump_motion_frame",
    "load_motion_frame",
    "parse_motion_frame",
    "save_motion_frame",
]
