"""Locate robot descriptions shipped by the ``example-robot-data`` package.

example-robot-data (6.x) installs its URDFs and meshes under
``site-packages/cmeel.prefix/share/example-robot-data/robots/`` but no Python loader, so we
find the folder through the installed distribution's file list. Nothing is downloaded.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

_SHARE = Path("cmeel.prefix/share/example-robot-data/robots")


class RobotDescriptionError(LookupError):
    """A robot description could not be found on this installation."""


@dataclass(frozen=True)
class ArmDescription:
    """Where an arm's URDF lives and how cbmc uses it."""

    urdf: str  # relative to the robots folder
    tool_frame: str  # URDF frame used as the tool ("tool" in cbmc)
    locked_joints: tuple[str, ...] = ()  # joints fixed at their neutral value (fingers)


ARMS: dict[str, ArmDescription] = {
    "panda": ArmDescription(
        "panda_description/urdf/panda.urdf",
        tool_frame="panda_hand_tcp",
        locked_joints=("panda_finger_joint1", "panda_finger_joint2"),
    ),
    "ur5": ArmDescription("ur_description/urdf/ur5_robot.urdf", tool_frame="tool0"),
}


def robots_dir() -> Path:
    """The example-robot-data ``robots`` folder of this installation."""
    try:
        dist = metadata.distribution("example-robot-data")
    except metadata.PackageNotFoundError as exc:
        raise RobotDescriptionError(
            "example-robot-data is not installed; `pip install example-robot-data`"
        ) from exc
    folder = Path(str(dist.locate_file(_SHARE)))
    if not folder.is_dir():
        raise RobotDescriptionError(f"example-robot-data installed, but {folder} is missing")
    return folder


def arm_urdf(name: str) -> Path:
    """Path of the URDF of a known arm (``panda``, ``ur5``)."""
    if name not in ARMS:
        raise RobotDescriptionError(f"unknown arm {name!r}; known arms: {', '.join(ARMS)}")
    path = robots_dir() / ARMS[name].urdf
    if not path.is_file():
        raise RobotDescriptionError(f"URDF of {name!r} not found at {path}")
    return path
