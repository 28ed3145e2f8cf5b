"""Write a motion frame back to YAML (``load_motion_frame`` of the result gives an equal frame)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from cbmc.motion_frame.spec import (
    VELOCITY_KEYS,
    ContainerGeometry,
    Cylinder,
    MotionFrame,
    Param,
    RelativePositionMeasure,
)


def _param(param: Param) -> Any:
    value = list(param.value) if isinstance(param.value, tuple) else param.value
    if param.stream is not None:
        return {"stream": param.stream} | ({} if value is None else {"initial": value})
    if not param.learn:
        return value
    return "learn" if value is None else {"learn": value}


def to_document(frame: MotionFrame) -> dict[str, Any]:
    """The frame as plain YAML-ready data, in the file format's key order."""
    objects: dict[str, Any] = {}
    for obj in frame.objects:
        entry: dict[str, Any] = {}
        if obj.controlled:
            entry["controlled"] = True
        if isinstance(obj.geometry, Cylinder):
            entry["geometry"] = {
                "cylinder": {"radius": obj.geometry.radius, "height": obj.geometry.height}
            }
        elif isinstance(obj.geometry, ContainerGeometry):
            entry["geometry"] = {"container": obj.geometry.container}
        else:
            entry["geometry"] = {"body": obj.geometry.body}
        entry["frames"] = {
            f.name: ({"from": f.parent} if f.parent else {}) | {"offset": list(f.offset)}
            for f in obj.frames
        }
        objects[obj.name] = entry
    phases = []
    for phase in frame.phases:
        constraints = []
        for c in phase.constraints:
            m = c.measure
            measure: dict[str, Any] = {"kind": m.kind}
            if isinstance(m, RelativePositionMeasure):
                measure.update(
                    {
                        "point": m.point,
                        "relative-to": m.relative_to,
                        "axis": m.axis if isinstance(m.axis, str) else list(m.axis),
                    }
                )
                if m.axis_frame != "world":
                    measure["axis-frame"] = m.axis_frame
            entry = {"name": c.name, "measure": measure, "bounds": _param(c.bounds)}
            if c.weight != 1.0:
                entry["weight"] = c.weight
            if c.gain != 1.0:
                entry["gain"] = c.gain
            if not c.controlled:
                entry["controlled"] = False
            constraints.append(entry)
        end: dict[str, Any] = {}
        if phase.end.converged is not None:
            conv = phase.end.converged
            end["converged"] = {
                "wait": _param(conv.wait),
                "delta-v": conv.delta_v,
                "delta-omega": conv.delta_omega,
            }
        if phase.end.event is not None:
            end["event"] = phase.end.event
        if phase.end.timeout is not None:
            end["timeout"] = phase.end.timeout
        phases.append(
            {
                "name": phase.name,
                "velocity-limits": {key: _param(phase.velocity[key]) for key in VELOCITY_KEYS},
                "constraints": constraints,
                "end": end,
            }
        )
    return {"problem": frame.problem, "objects": objects, "phases": phases}


def dump_motion_frame(frame: MotionFrame) -> str:
    """The frame as YAML text."""
    return yaml.safe_dump(to_document(frame), sort_keys=False, default_flow_style=None, width=100)


def save_motion_frame(frame: MotionFrame, path: str | Path) -> None:
    """Write the frame to ``path`` (descriptions and comments of the original are not kept)."""
    Path(path).write_text(dump_motion_frame(frame), encoding="utf-8")
