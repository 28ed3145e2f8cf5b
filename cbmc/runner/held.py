"""The container a motion frame's controlled object is compiled against (no MuJoCo)."""

from __future__ import annotations

from cbmc.motion_frame import HeldContainer
from cbmc.robots.containers import Container, container


def held_container(cup: Container | str) -> HeldContainer:
    """What ``compile_motion_frame(..., held=...)`` checks a frame's geometry against for the
    container ``cup`` (or its registry name), and the height its ``height`` offsets take."""
    cup = container(cup) if isinstance(cup, str) else cup
    return HeldContainer(cup.name, cup.lip_radius_m, cup.height_m)
