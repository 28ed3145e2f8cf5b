"""Load and validate motion-frame files (YAML), reporting every problem with its location.

The YAML is composed into nodes (which carry line and column) and read by hand, so that each
problem names ``FILE:LINE:COL``, says what is wrong and what is allowed. Reading goes on after
a problem, so one run reports them all. ``docs/motion-frames.md`` is the reference of the keys.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import yaml

from cbmc.motion_frame.errors import MotionFrameError, Problem
from cbmc.motion_frame.spec import (
    VELOCITY_KEYS,
    ConstraintSpec,
    ConvergedSpec,
    Cylinder,
    EndSpec,
    FrameSpec,
    MotionFrame,
    ObjectSpec,
    Param,
    PhaseSpec,
    RelativePositionMeasure,
    SceneBody,
)

LEARN = "learn"
AXES = ("x", "y", "z")

_INVALID = object()  # a value that failed to read; its problem is recorded already


class _Reader:
    """Reads nodes into values, recording problems instead of raising."""

    def __init__(self, file: str) -> None:
        self.file = file
        self.problems: list[Problem] = []

    # -- problems -------------------------------------------------------------------------
    def problem(self, node: yaml.Node | None, what: str, allowed: str) -> object:
        mark = node.start_mark if node is not None else None
        line, column = (mark.line + 1, mark.column + 1) if mark is not None else (1, 1)
        self.problems.append(Problem(self.file, line, column, what, allowed))
        return _INVALID

    # -- shapes ---------------------------------------------------------------------------
    def mapping(
        self,
        node: yaml.Node,
        where: str,
        required: tuple[str, ...],
        optional: tuple[str, ...] = (),
        names: bool = False,
    ) -> dict[str, yaml.Node] | None:
        """Keys of a mapping node, after checking duplicates, unknown and missing keys.
        With ``names``, the keys are free names (of objects, frames) instead."""
        if not isinstance(node, yaml.MappingNode):
            self.problem(node, f"{where} must be a mapping", f"give the keys {_keys(required)}")
            return None
        known = required + optional
        found: dict[str, yaml.Node] = {}
        for key_node, value_node in node.value:
            key = key_node.value if isinstance(key_node, yaml.ScalarNode) else None
            if not isinstance(key, str):
                self.problem(key_node, f"{where} has a key that is not a name", _keys(known))
                continue
            if key in found:
                self.problem(key_node, f"{where}: duplicate key {key!r}", "each key once")
                continue
            if key not in known and not names:
                close = difflib.get_close_matches(key, known, n=1, cutoff=0.6)
                hint = f"did you mean {close[0]!r}? " if close else ""
                self.problem(
                    key_node, f"{where}: unknown key {key!r}", f"{hint}allowed keys: {_keys(known)}"
                )
                continue
            found[key] = value_node
        for key in required:
            if key not in found:
                self.problem(
                    node,
                    f"{where}: missing required key {key!r}",
                    f"required keys: {_keys(required)}",
                )
        return found

    def sequence(self, node: yaml.Node, where: str) -> list[yaml.Node] | None:
        if not isinstance(node, yaml.SequenceNode):
            self.problem(node, f"{where} must be a list", "write it as '- item' lines")
            return None
        return list(node.value)

    def string(self, node: yaml.Node, where: str) -> Any:
        if not isinstance(node, yaml.ScalarNode) or node.tag != "tag:yaml.org,2002:str":
            return self.problem(node, f"{where} must be a text", "a name such as 'cup'")
        if not node.value.strip():
            return self.problem(node, f"{where} is empty", "a non-empty text")
        return node.value

    def boolean(self, node: yaml.Node, where: str) -> Any:
        if not isinstance(node, yaml.ScalarNode) or node.tag != "tag:yaml.org,2002:bool":
            return self.problem(node, f"{where} must be true or false", "true or false")
        return node.value.lower() in ("true", "yes", "on")

    def number(
        self, node: yaml.Node, where: str, minimum: float | None = None, strict: bool = False
    ) -> Any:
        """A finite number (YAML int or float; '1e-3', which YAML 1.1 reads as text, too)."""
        allowed = "a finite number"
        if minimum is not None:
            allowed += f" {'>' if strict else '>='} {minimum:g}"
        if not isinstance(node, yaml.ScalarNode) or node.tag not in (
            "tag:yaml.org,2002:int",
            "tag:yaml.org,2002:float",
            "tag:yaml.org,2002:str",
        ):
            return self.problem(node, f"{where} must be a number", allowed)
        try:
            value = float(node.value.replace("_", ""))
        except ValueError:
            if node.tag == "tag:yaml.org,2002:float":  # .inf / .nan
                value = float(yaml.safe_load(node.value))
            else:
                return self.problem(node, f"{where} must be a number, not {node.value!r}", allowed)
        if not math.isfinite(value):
            return self.problem(node, f"{where} is {node.value}, not a finite number", allowed)
        if minimum is not None and (value < minimum or (strict and value == minimum)):
            return self.problem(node, f"{where} is {value:g}", allowed)
        return value

    def numbers(self, node: yaml.Node, where: str, count: int) -> Any:
        items = self.sequence(node, where) if isinstance(node, yaml.SequenceNode) else None
        if items is None or len(items) != count:
            return self.problem(
                node,
                f"{where} must be a list of {count} numbers",
                f"e.g. [{', '.join(['0.0'] * count)}]",
            )
        values = [self.number(item, f"{where}[{i}]") for i, item in enumerate(items)]
        return _INVALID if _INVALID in values else tuple(values)

    def pair(self, node: yaml.Node, where: str) -> Any:
        value = self.numbers(node, where, 2)
        if value is not _INVALID and value[0] > value[1]:
            return self.problem(
                node,
                f"{where}: min {value[0]:g} > max {value[1]:g}",
                "a [min, max] pair with min <= max",
            )
        return value

    def param(
        self, node: yaml.Node, where: str, read: Callable[[yaml.Node, str], Any], example: str
    ) -> Any:
        """A bound: a value, 'learn' (a placeholder) or {learn: default}."""
        if isinstance(node, yaml.ScalarNode) and node.value == LEARN:
            return Param(None, learn=True)
        if isinstance(node, yaml.MappingNode):
            keys = self.mapping(node, where, ("learn",))
            if keys is None or "learn" not in keys:
                return _INVALID
            default = read(keys["learn"], f"{where} default")
            return _INVALID if default is _INVALID else Param(default, learn=True)
        if isinstance(node, yaml.ScalarNode) and node.tag == "tag:yaml.org,2002:str":
            try:
                float(node.value)
            except ValueError:
                return self.problem(
                    node,
                    f"{where} is {node.value!r}, not a value",
                    f"a value (e.g. {example}), 'learn' or {{learn: {example}}}",
                )
        value = read(node, where)
        return _INVALID if value is _INVALID else Param(value)


def _keys(keys: tuple[str, ...]) -> str:
    return ", ".join(keys)


def load_motion_frame(path: str | Path) -> MotionFrame:
    """Read and validate a motion-frame file; raises ``MotionFrameError`` listing every problem
    as ``FILE:LINE:COL: what is wrong; what is allowed``."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise MotionFrameError(
            [Problem(str(path), 1, 1, f"cannot read the file ({exc})", "a readable UTF-8 file")]
        ) from exc
    return parse_motion_frame(text, str(path))


def parse_motion_frame(text: str, file: str = "<string>") -> MotionFrame:
    """Like ``load_motion_frame``, for text already in memory."""
    reader = _Reader(file)
    try:
        root = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.MarkedYAMLError as exc:
        # Locate the construct that was left open (where the mistake usually is) when the
        # parser names one, and say where the parser noticed.
        mark = exc.context_mark or exc.problem_mark
        line, column = (mark.line + 1, mark.column + 1) if mark else (1, 1)
        what = f"YAML syntax error: {exc.problem or exc.context}"
        if exc.context_mark is not None and exc.problem_mark is not None:
            what = (
                f"YAML syntax error {exc.context}: {exc.problem} (noticed at line "
                f"{exc.problem_mark.line + 1}, column {exc.problem_mark.column + 1})"
            )
        raise MotionFrameError(
            [Problem(file, line, column, what, "valid YAML (indent with spaces, 'key: value')")]
        ) from None
    except yaml.YAMLError as exc:
        raise MotionFrameError([Problem(file, 1, 1, f"YAML error: {exc}", "valid YAML")]) from None
    if root is None:
        raise MotionFrameError(
            [Problem(file, 1, 1, "the file is empty", "a motion frame: problem, objects, phases")]
        )
    frame = _read_frame(reader, root)
    if reader.problems or frame is None:
        problems = sorted(set(reader.problems), key=lambda p: (p.line, p.column, p.what))
        raise MotionFrameError(problems)
    return frame


# -- the document ---------------------------------------------------------------------------
def _read_frame(r: _Reader, root: yaml.Node) -> MotionFrame | None:
    top = r.mapping(root, "the motion frame", ("problem", "objects", "phases"), ("description",))
    if top is None:
        return None
    problem = r.string(top["problem"], "problem") if "problem" in top else _INVALID
    objects = _read_objects(r, top["objects"]) if "objects" in top else None
    phases = _read_phases(r, top["phases"], objects) if "phases" in top else None
    if "description" in top:
        r.string(top["description"], "description")
    if problem is _INVALID or objects is None or phases is None or r.problems:
        return None
    return MotionFrame(problem, tuple(objects), tuple(phases), source=r.file)


def _read_objects(r: _Reader, node: yaml.Node) -> list[ObjectSpec] | None:
    entries = r.mapping(node, "objects", (), names=True)
    if entries is None:
        return None
    if not entries:
        r.problem(node, "objects is empty", "at least the controlled object")
        return None
    objects = []
    for name, obj_node in entries.items():
        obj = _read_object(r, name, obj_node)
        if obj is not None:
            objects.append(obj)
    controlled = [obj.name for obj in objects if obj.controlled]
    if len(objects) == len(entries) and len(controlled) != 1:
        what = "no object is" if not controlled else f"{len(controlled)} objects are"
        r.problem(
            node,
            f"objects: {what} marked 'controlled: true'",
            "exactly one object (the one the controller moves) has 'controlled: true'",
        )
    return objects if len(objects) == len(entries) else None


def _read_object(r: _Reader, name: str, node: yaml.Node) -> ObjectSpec | None:
    where = f"object {name!r}"
    keys = r.mapping(node, where, ("geometry", "frames"), ("controlled", "description"))
    if keys is None:
        return None
    geometry = _read_geometry(r, keys["geometry"], where) if "geometry" in keys else None
    frames = _read_frames(r, keys["frames"], where) if "frames" in keys else None
    controlled = (
        r.boolean(keys["controlled"], f"{where} controlled") if "controlled" in keys else False
    )
    if "description" in keys:
        r.string(keys["description"], f"{where} description")
    if geometry is None or frames is None or controlled is _INVALID:
        return None
    obj = ObjectSpec(name, geometry, tuple(frames), bool(controlled))
    for frame in frames:
        try:
            obj.origin_offset(frame.name)
        except ValueError as exc:
            r.problem(keys["frames"], f"{where}: {exc}", "parents ('from') must not form a loop")
            return None
    return obj


def _read_geometry(r: _Reader, node: yaml.Node, where: str) -> Cylinder | SceneBody | None:
    keys = r.mapping(node, f"{where} geometry", (), ("cylinder", "body"))
    if keys is None:
        return None
    if len(keys) != 1:
        r.problem(
            node,
            f"{where} geometry must name exactly one shape",
            "'cylinder: {radius: R, height: H}' or 'body: <scene body name>'",
        )
        return None
    if "body" in keys:
        body = r.string(keys["body"], f"{where} geometry body")
        return None if body is _INVALID else SceneBody(body)
    dims = r.mapping(keys["cylinder"], f"{where} cylinder", ("radius", "height"))
    if dims is None or len(dims) != 2:
        return None
    radius = r.number(dims["radius"], f"{where} cylinder radius", 0.0, strict=True)
    height = r.number(dims["height"], f"{where} cylinder height", 0.0, strict=True)
    if _INVALID in (radius, height):
        return None
    return Cylinder(radius, height)


def _read_frames(r: _Reader, node: yaml.Node, where: str) -> list[FrameSpec] | None:
    entries = r.mapping(node, f"{where} frames", (), names=True)
    if entries is None:
        return None
    if not entries:
        r.problem(node, f"{where} frames is empty", "at least one frame, e.g. 'top-center'")
        return None
    frames = []
    for name, frame_node in entries.items():
        keys = r.mapping(frame_node, f"{where} frame {name!r}", ("offset",), ("from",))
        if keys is None or "offset" not in keys:
            continue
        offset = r.numbers(keys["offset"], f"{where} frame {name!r} offset", 3)
        parent = r.string(keys["from"], f"{where} frame {name!r} from") if "from" in keys else None
        if parent is not None and parent is not _INVALID and parent not in entries:
            r.problem(
                keys["from"],
                f"{where} frame {name!r}: 'from' names unknown frame {parent!r}",
                f"a frame of the same object: {_keys(tuple(entries))}",
            )
            continue
        if offset is not _INVALID and parent is not _INVALID:
            frames.append(FrameSpec(name, offset, parent))
    return frames if len(frames) == len(entries) else None


# -- phases -----------------------------------------------------------------------------------
def _read_phases(
    r: _Reader, node: yaml.Node, objects: list[ObjectSpec] | None
) -> list[PhaseSpec] | None:
    items = r.sequence(node, "phases")
    if items is None:
        return None
    if not items:
        r.problem(node, "phases is empty", "at least one phase")
        return None
    phases, names = [], {}
    for index, item in enumerate(items):
        phase = _read_phase(r, item, index, objects)
        if phase is None:
            continue
        if phase.name in names:
            r.problem(
                item,
                f"duplicate phase name {phase.name!r} (first at line {names[phase.name]})",
                "each phase a name of its own",
            )
            continue
        names[phase.name] = item.start_mark.line + 1
        phases.append(phase)
    return phases if len(phases) == len(items) else None


def _read_phase(
    r: _Reader, node: yaml.Node, index: int, objects: list[ObjectSpec] | None
) -> PhaseSpec | None:
    where = f"phase {index + 1}"
    keys = r.mapping(
        node, where, ("name", "velocity-limits", "constraints", "end"), ("description",)
    )
    if keys is None:
        return None
    name = r.string(keys["name"], f"{where} name") if "name" in keys else _INVALID
    if name is not _INVALID:
        where = f"phase {name!r}"
    velocity = (
        _read_velocity(r, keys["velocity-limits"], where) if "velocity-limits" in keys else None
    )
    constraints = (
        _read_constraints(r, keys["constraints"], where, objects) if "constraints" in keys else None
    )
    end = _read_end(r, keys["end"], where, objects) if "end" in keys else None
    if "description" in keys:
        r.string(keys["description"], f"{where} description")
    if name is _INVALID or velocity is None or constraints is None or end is None:
        return None
    return PhaseSpec(name, velocity, tuple(constraints), end)


def _read_velocity(r: _Reader, node: yaml.Node, where: str) -> dict[str, Param] | None:
    keys = r.mapping(node, f"{where} velocity-limits", VELOCITY_KEYS)
    if keys is None:
        return None
    params = {}
    for key in VELOCITY_KEYS:
        if key not in keys:
            continue
        param = r.param(keys[key], f"{where} {key}", r.number, "0.5")
        if param is _INVALID:
            continue
        value = param.value
        if value is not None and key.startswith("min") and value > 0:
            r.problem(
                keys[key],
                f"{where} {key} is {value:g} > 0",
                "a minimum velocity <= 0, so that standing still is allowed",
            )
        elif value is not None and key.startswith("max") and value < 0:
            r.problem(
                keys[key],
                f"{where} {key} is {value:g} < 0",
                "a maximum velocity >= 0, so that standing still is allowed",
            )
        params[key] = param
    return params if len(params) == len(VELOCITY_KEYS) else None


def _read_constraints(
    r: _Reader, node: yaml.Node, where: str, objects: list[ObjectSpec] | None
) -> list[ConstraintSpec] | None:
    items = r.sequence(node, f"{where} constraints")
    if items is None:
        return None
    constraints, names = [], {}
    for index, item in enumerate(items):
        constraint = _read_constraint(r, item, f"{where} constraint {index + 1}", objects)
        if constraint is None:
            continue
        if constraint.name in names:
            r.problem(
                item,
                f"{where}: duplicate constraint name {constraint.name!r} (first at "
                f"line {names[constraint.name]})",
                "each constraint of a phase its own name",
            )
            continue
        names[constraint.name] = item.start_mark.line + 1
        constraints.append(constraint)
    if not [c for c in constraints if c.controlled] and len(constraints) == len(items):
        r.problem(
            node,
            f"{where} has no controlled constraint",
            "at least one constraint without 'controlled: false'",
        )
    return constraints if len(constraints) == len(items) else None


def _read_constraint(
    r: _Reader, node: yaml.Node, where: str, objects: list[ObjectSpec] | None
) -> ConstraintSpec | None:
    keys = r.mapping(
        node, where, ("name", "measure", "bounds"), ("weight", "gain", "controlled", "description")
    )
    if keys is None:
        return None
    name = r.string(keys["name"], f"{where} name") if "name" in keys else _INVALID
    if name is not _INVALID:
        where = f"{where.rsplit(' constraint', 1)[0]} constraint {name!r}"
    measure = _read_measure(r, keys["measure"], where, objects) if "measure" in keys else None
    bounds = (
        r.param(keys["bounds"], f"{where} bounds", r.pair, "[-0.01, 0.01]")
        if "bounds" in keys
        else _INVALID
    )
    weight = r.number(keys["weight"], f"{where} weight", 0.0) if "weight" in keys else 1.0
    gain = r.number(keys["gain"], f"{where} gain", 0.0, strict=True) if "gain" in keys else 1.0
    controlled = (
        r.boolean(keys["controlled"], f"{where} controlled") if "controlled" in keys else True
    )
    if "description" in keys:
        r.string(keys["description"], f"{where} description")
    if measure is None or _INVALID in (name, bounds, weight, gain, controlled):
        return None
    return ConstraintSpec(name, measure, bounds, weight, gain, controlled)


def _read_measure(
    r: _Reader, node: yaml.Node, where: str, objects: list[ObjectSpec] | None
) -> RelativePositionMeasure | None:
    keys = r.mapping(
        node, f"{where} measure", ("kind", "point", "relative-to", "axis"), ("axis-frame",)
    )
    if keys is None:
        return None
    ok = True
    if "kind" in keys:
        kind = r.string(keys["kind"], f"{where} measure kind")
        if kind is not _INVALID and kind != RelativePositionMeasure.kind:
            r.problem(
                keys["kind"],
                f"{where}: unknown measure kind {kind!r}",
                f"kinds: {RelativePositionMeasure.kind}",
            )
            ok = False
    points = {}
    for key in ("point", "relative-to", "axis-frame"):
        if key in keys:
            points[key] = _read_point(
                r, keys[key], f"{where} {key}", objects, world_ok=key == "axis-frame"
            )
    axis = _read_axis(r, keys["axis"], f"{where} axis") if "axis" in keys else _INVALID
    if not ok or len(keys) < 4 or _INVALID in points.values() or axis is _INVALID:
        return None
    return RelativePositionMeasure(
        points["point"], points["relative-to"], axis, points.get("axis-frame", "world")
    )


def _read_point(
    r: _Reader,
    node: yaml.Node,
    where: str,
    objects: list[ObjectSpec] | None,
    world_ok: bool = False,
) -> Any:
    text = r.string(node, where)
    if text is _INVALID:
        return _INVALID
    if objects is None or (world_ok and text == "world"):  # objects unreadable: no check
        return text
    names = [f"{obj.name}.{frame.name}" for obj in objects for frame in obj.frames]
    if text not in names:
        close = difflib.get_close_matches(text, names, n=1, cutoff=0.6)
        hint = f"did you mean {close[0]!r}? " if close else ""
        world = "'world' or " if world_ok else ""
        obj_name = text.split(".", 1)[0]
        what = (
            f"{where} refers to undefined frame {text!r}"
            if obj_name in {o.name for o in objects}
            else f"{where} refers to undefined object {obj_name!r}"
        )
        return r.problem(node, what, f"{hint}{world}'<object>.<frame>' of: {_keys(tuple(names))}")
    return text


def _read_axis(r: _Reader, node: yaml.Node, where: str) -> Any:
    if isinstance(node, yaml.ScalarNode) and node.value in AXES:
        return node.value
    if isinstance(node, yaml.SequenceNode):
        vector = r.numbers(node, where, 3)
        if vector is _INVALID:
            return _INVALID
        if math.hypot(*vector) < 1e-9:
            return r.problem(node, f"{where} is the zero vector", "a non-zero 3-vector")
        return vector
    return r.problem(node, f"{where} must be x, y, z or a 3-vector", "x, y, z or [ax, ay, az]")


def _read_end(
    r: _Reader, node: yaml.Node, where: str, objects: list[ObjectSpec] | None
) -> EndSpec | None:
    keys = r.mapping(node, f"{where} end", (), ("converged", "event", "timeout"))
    if keys is None:
        return None
    if not keys:
        r.problem(
            node, f"{where} end names no condition", "one or more of converged, event, timeout"
        )
        return None
    converged = event = timeout = None
    ok = True
    if "converged" in keys:
        c = r.mapping(keys["converged"], f"{where} converged", ("wait", "delta-v", "delta-omega"))
        if c is None or len(c) != 3:
            ok = False
        else:
            wait = r.param(
                c["wait"], f"{where} converged wait", lambda n, w: r.number(n, w, 0.0), "0.2"
            )
            delta_v = r.number(c["delta-v"], f"{where} converged delta-v", 0.0, strict=True)
            delta_omega = r.number(
                c["delta-omega"], f"{where} converged delta-omega", 0.0, strict=True
            )
            if _INVALID in (wait, delta_v, delta_omega):
                ok = False
            else:
                converged = ConvergedSpec(wait, delta_v, delta_omega)
    if "event" in keys:
        event = r.string(keys["event"], f"{where} event")
        ok = ok and event is not _INVALID
    if "timeout" in keys:
        timeout = r.number(keys["timeout"], f"{where} timeout", 0.0, strict=True)
        ok = ok and timeout is not _INVALID
    return EndSpec(converged, event, timeout) if ok else None
