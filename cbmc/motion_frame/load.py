"""Load and validate motion-frame files (YAML), reporting every problem with its location.

The YAML is composed into nodes (which carry line and column) and read by hand, so that each
problem names ``FILE:LINE:COL``, says what is wrong and what is allowed. Reading goes on after
a problem, so one run reports them all. Every number is checked by the rules of
``cbmc.motion_frame.spec`` (``check_number``, ``check_pair``), the ones ``bind`` uses too.
``docs/motion-frames.md`` is the reference of the keys.
"""

from __future__ import annotations

import difflib
import math
import re
from dataclasses import replace
from pathlib import Path
from typing import Any

import yaml

from cbmc.motion_frame.errors import MotionFrameError, Problem
from cbmc.motion_frame.spec import (
    AXIS,
    CHANNEL,
    CHANNEL_ALLOWED,
    GAIN,
    HEIGHT,
    LENGTH,
    MEASURE_KINDS,
    POSITION,
    RESERVED_NAMES,
    SPEED_TOLERANCE,
    SPIN_TOLERANCE,
    TIMEOUT,
    VELOCITY_KEYS,
    WEIGHT,
    BoundValueError,
    ConstraintSpec,
    ContainerGeometry,
    ConvergedSpec,
    Cylinder,
    EndSpec,
    FrameSpec,
    JointMarginMeasure,
    Limit,
    Measure,
    MotionFrame,
    ObjectSpec,
    Param,
    PhaseSpec,
    RelativePositionMeasure,
    SceneBody,
    check_number,
    check_pair,
    param_limit,
)

LEARN = "learn"
STREAM, INITIAL = "stream", "initial"
AXES = ("x", "y", "z")
STR, INT, FLOAT = (f"tag:yaml.org,2002:{t}" for t in ("str", "int", "float"))
_DECIMAL = re.compile(r"[-+]?(?:(?:0|[1-9][0-9]*)(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][-+]?[0-9]+)?")
_NON_FINITE = (".inf", "+.inf", "-.inf", ".nan")

SLASH = "parameter names are <phase>/<constraint>"

_INVALID = object()  # a value that failed to read; its problem is recorded already


class MotionFrameLoader(yaml.SafeLoader):
    """PyYAML's safe loader, reading ``1e-3`` (text in YAML 1.1) as a number, as YAML 1.2
    and editors do. Load a motion frame with it to see the numbers ``load_motion_frame``
    sees (e.g. to check it against ``schema.json``)."""


MotionFrameLoader.add_implicit_resolver(
    FLOAT,
    re.compile(r"^[-+]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."),
)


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
        With ``names``, the keys are free names (of objects, frames, without '.') instead."""
        if not isinstance(node, yaml.MappingNode):
            self.problem(node, f"{where} must be a mapping", f"give the keys {_keys(required)}")
            return None
        known = required + optional
        found: dict[str, yaml.Node] = {}
        for key_node, value_node in node.value:
            text = isinstance(key_node, yaml.ScalarNode) and key_node.tag == STR
            key = key_node.value if text else None
            if not isinstance(key, str):
                allowed = "a name (quote it if YAML reads it as a number or true/false)"
                self.problem(key_node, f"{where} has a key that is not a name", allowed)
                continue
            if names and "." in key:
                self.problem(
                    key_node,
                    f"{where}: name {key!r} contains '.'",
                    "a name without '.' (points are written <object>.<frame>)",
                )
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

    def number(self, node: yaml.Node, where: str, limit: Limit, also: str = "") -> Any:
        """A number ``check_number`` admits for ``limit``. YAML writes it as a decimal without
        quotes (0.5, -3, 1e-3); a quoted "0.5" is text. ``also`` adds to what is allowed."""
        value: object
        if not isinstance(node, yaml.ScalarNode):
            return self.problem(node, f"{where} must be a number", limit.allowed + also)
        text = node.value
        if node.tag in (INT, FLOAT) and _DECIMAL.fullmatch(text):
            value = float(text)
        elif node.tag == FLOAT and text.lower() in _NON_FINITE:
            value = float(text.lower().replace(".", ""))
        elif node.tag == STR:
            value = text  # refused below as text
        else:  # true/false, null, or a YAML 1.1 number such as 0x1f, 1_000 or 1:30
            kind = "a decimal number" if node.tag in (INT, FLOAT) else "a number"
            shown = repr(text) if text else "empty"
            return self.problem(node, f"{where} is {shown}, not {kind}", limit.allowed + also)
        try:
            return check_number(value, limit)
        except BoundValueError as exc:
            quoted = isinstance(value, str) and _DECIMAL.fullmatch(text.strip())
            hint = f" (write {text.strip()} without quotes)" if quoted else ""
            return self.problem(node, f"{where} {exc.what}{hint}", exc.allowed + also)

    def numbers(self, node: yaml.Node, where: str, count: int, limit: Limit) -> Any:
        items = self.sequence(node, where) if isinstance(node, yaml.SequenceNode) else None
        if items is None or len(items) != count:
            return self.problem(
                node,
                f"{where} must be a list of {count} numbers",
                f"e.g. [{', '.join(['0.0'] * count)}]; {limit.allowed}",
            )
        values = [self.number(item, f"{where}[{i}]", limit) for i, item in enumerate(items)]
        return _INVALID if _INVALID in values else tuple(values)

    def pair(self, node: yaml.Node, where: str, limit: Limit, also: str = "") -> Any:
        """A [min, max] pair ``check_pair`` admits; each end located on its own."""
        if not isinstance(node, yaml.SequenceNode) or len(node.value) != 2:
            return self.problem(node, f"{where} must be a [min, max] pair", limit.allowed + also)
        ends = [
            self.number(item, f"{where} {end}", replace(limit, pair=False))
            for end, item in zip(("min", "max"), node.value, strict=True)
        ]
        if _INVALID in ends:
            return _INVALID
        try:
            return check_pair(ends, limit)
        except BoundValueError as exc:
            return self.problem(node, f"{where} {exc.what}", exc.allowed)

    def param(self, node: yaml.Node, where: str, name: str) -> Any:
        """A bound of parameter ``name``: a value, 'learn' (a placeholder), {learn: default},
        or streamed: {stream: channel} / {stream: channel, initial: value}; each value
        checked by the rule of ``param_limit(name)``."""
        limit = param_limit(name)
        read = self.pair if limit.pair else self.number
        example = "[-0.01, 0.01]" if limit.pair else "0.5"
        forms = f"{{learn: {example}}} or {{stream: <channel>, initial: {example}}}"
        if isinstance(node, yaml.ScalarNode) and node.value == LEARN:
            return Param(None, learn=True)
        if isinstance(node, yaml.MappingNode):
            keys = self.mapping(node, where, (), (LEARN, STREAM, INITIAL))
            if keys is None:
                return _INVALID
            if LEARN in keys and STREAM in keys:
                return self.problem(
                    node, f"{where} has both '{LEARN}' and '{STREAM}'", f"one of {forms}"
                )
            if LEARN not in keys and STREAM not in keys:
                missing = f"'{STREAM}'" if INITIAL in keys else f"'{LEARN}' or '{STREAM}'"
                return self.problem(node, f"{where}: missing required key {missing}", forms)
            if INITIAL in keys and STREAM not in keys:
                return self.problem(
                    keys[INITIAL],
                    f"{where}: '{INITIAL}' belongs to a streamed bound",
                    f"{{stream: <channel>, initial: {example}}}; a placeholder's default is "
                    f"{{learn: {example}}}",
                )
            if LEARN in keys:
                default = read(keys[LEARN], f"{where} default", limit)
                return _INVALID if default is _INVALID else Param(default, learn=True)
            channel = self.channel(keys[STREAM], f"{where} {STREAM}")
            initial = read(keys[INITIAL], f"{where} {INITIAL}", limit) if INITIAL in keys else None
            if _INVALID in (channel, initial):
                return _INVALID
            return Param(initial, learn=initial is None, stream=channel)
        value = read(node, where, limit, f", 'learn', {forms}")
        return _INVALID if value is _INVALID else Param(value)

    def channel(self, node: yaml.Node, where: str) -> Any:
        """The name of a stream channel (``CHANNEL``)."""
        if not isinstance(node, yaml.ScalarNode):
            return self.problem(node, f"{where} must be a channel name", CHANNEL_ALLOWED)
        if node.tag != STR:
            shown = node.value if node.value else "empty"
            return self.problem(node, f"{where} is {shown}, not a text", CHANNEL_ALLOWED)
        if not CHANNEL.fullmatch(node.value):
            return self.problem(
                node, f"{where} {node.value!r} is not a channel name", CHANNEL_ALLOWED
            )
        return node.value

    def name(self, node: yaml.Node, where: str, forbidden: str, why: str) -> Any:
        """A text that names something, without the characters in ``forbidden``."""
        text = self.string(node, where)
        if text is not _INVALID and any(c in text for c in forbidden):
            chars = " or ".join(repr(c) for c in forbidden)
            return self.problem(
                node, f"{where} {text!r} contains {chars}", f"a name without {chars} ({why})"
            )
        return text


def _keys(keys: tuple[str, ...]) -> str:
    return ", ".join(keys)


def load_motion_frame(path: str | Path) -> MotionFrame:
    """Read and validate a motion-frame file; raises ``MotionFrameError`` listing every problem
    as ``FILE:LINE:COL: what is wrong; what is allowed``."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise MotionFrameError(
            [Problem(str(path), 1, 1, f"cannot read the file ({exc})", "a readable UTF-8 file")]
        ) from exc
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line_start = data.rfind(b"\n", 0, exc.start) + 1
        line = data.count(b"\n", 0, exc.start) + 1
        column = len(data[line_start : exc.start].decode("utf-8")) + 1
        what = f"byte 0x{data[exc.start]:02x} is not UTF-8 ({exc.reason})"
        raise MotionFrameError(
            [Problem(str(path), line, column, what, "a UTF-8 text file (save it as UTF-8)")]
        ) from None
    return parse_motion_frame(text, str(path))


def parse_motion_frame(text: str, file: str = "<string>") -> MotionFrame:
    """Like ``load_motion_frame``, for text already in memory."""
    reader = _Reader(file)
    try:
        root = yaml.compose(text, Loader=MotionFrameLoader)
    except yaml.MarkedYAMLError as exc:
        raise MotionFrameError([_syntax_problem(exc, text, file)]) from None
    except yaml.reader.ReaderError as exc:
        line = text.count("\n", 0, exc.position) + 1
        column = exc.position - (text.rfind("\n", 0, exc.position) + 1) + 1
        what = f"character #x{exc.character:04x} is not allowed in YAML ({exc.reason})"
        raise MotionFrameError(
            [Problem(file, line, column, what, "printable text (remove the character)")]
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


# -- YAML syntax errors at the line to fix ------------------------------------------------------
_BLOCKS = {
    "block mapping": "mapping",
    "block collection": "list",
    "indentless sequence": "list",
    "flow sequence": "[...] list",
    "flow mapping": "{...} mapping",
    "quoted scalar": "quoted text",
}


def _content_lines(text: str) -> list[tuple[int, int, str]]:
    """(line, first column, text without comment) of each line with YAML content, 0-based."""
    found = []
    for index, raw in enumerate(text.splitlines()):
        body = re.sub(r"(^|\s)#.*$", "", raw).rstrip()
        if body.strip():
            found.append((index, len(body) - len(body.lstrip()), body))
    return found


def _syntax_problem(exc: yaml.MarkedYAMLError, text: str, file: str) -> Problem:
    """The problem a YAML syntax error is: where the parser noticed it (``problem_mark``),
    or, for a missing ':' or closing bracket, the line before it that needs the fix; the
    enclosing block (``context_mark``) is named second."""
    noticed, opened = exc.problem_mark, exc.context_mark
    problem, context = exc.problem or "", exc.context or ""
    if noticed is None:
        noticed, problem = opened, problem or context
    if noticed is None:
        return Problem(file, 1, 1, f"YAML syntax error: {problem}", "valid YAML")
    at = f"{noticed.line + 1}:{noticed.column + 1}"
    kind = context.removeprefix("while parsing a ").removeprefix("while scanning a ")
    block = _BLOCKS.get(kind, kind)
    inside = ""
    if opened is not None and opened is not noticed:
        inside = f" (in the {block} that starts at {opened.line + 1}:{opened.column + 1})"
    before = [c for c in _content_lines(text) if c[0] < noticed.line]
    line, column = noticed.line + 1, noticed.column + 1
    lines = text.splitlines()
    here = lines[noticed.line][: noticed.column] if noticed.line < len(lines) else ""
    # A key without its ':' reads as a plain value; the parser notices on the next line.
    prev_lacks_colon = bool(before) and ":" not in before[-1][2] and ":" not in here
    item = "'-'" in problem or "<block sequence start>" in problem
    mapping_entry = problem.startswith("expected <block end>") and not item
    if problem == "could not find expected ':'" and opened is not None:
        line, column = opened.line + 1, opened.column + 1
        what = f"missing ':' after the key that starts here (the parser noticed at {at})"
        allowed = "write 'key: value'"
    elif prev_lacks_colon and (
        problem == "mapping values are not allowed here"
        or (mapping_entry and before[-1][1] == noticed.column)
    ):
        line, column = before[-1][0] + 1, before[-1][1] + 1
        if before[-1][2].lstrip().startswith("- "):
            column += 2
        what = f"missing ':' after the key on this line (the parser noticed at {at})"
        allowed = "write 'key: value'"
    elif problem == "mapping values are not allowed here":
        what = f"unexpected ':' (mapping values are not allowed here){inside}"
        allowed = "keys of one mapping in the same column; quote a value that contains ': '"
    elif "'\\t'" in problem:
        what = "a tab character (YAML indents with spaces only)"
        allowed = "spaces instead of the tab"
    elif kind in ("flow sequence", "flow mapping") and opened and noticed.line > opened.line:
        close = "]" if kind == "flow sequence" else "}"
        line, column = before[-1][0] + 1, len(before[-1][2]) + 1
        what = (
            f"missing '{close}' to close the {block} that starts at "
            f"{opened.line + 1}:{opened.column + 1} (the parser noticed at {at}: {problem})"
        )
        allowed = "close each '[' with ']' and each '{' with '}'"
    elif "end of stream" in problem and opened is not None:
        line, column = opened.line + 1, opened.column + 1
        what = f"the {block} that starts here is not closed (the file ends at {at})"
        allowed = "close it (e.g. the quote)"
    elif problem.startswith("expected <block end>"):
        what = f"bad indentation of a {'list item' if item else 'mapping entry'}{inside}"
        allowed = (
            "the '- ' items of one list in the same column"
            if item
            else "the keys of one mapping in the same column"
        ) + " (indent with spaces)"
    elif problem.startswith("expected '<document start>'") and before:
        first = before[0]
        what = (
            "bad indentation: this line does not line up with the first line at "
            f"{first[0] + 1}:{first[1] + 1}"
        )
        allowed = "the top-level keys in one column"
    else:
        what = f"YAML syntax error: {problem}{inside}"
        allowed = "valid YAML (indent with spaces, 'key: value')"
    return Problem(file, line, column, what, allowed)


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
            obj.origin_offset(frame.name, height=0.0)
        except ValueError as exc:
            r.problem(keys["frames"], f"{where}: {exc}", "parents ('from') must not form a loop")
            return None
    return obj


def _read_geometry(
    r: _Reader, node: yaml.Node, where: str
) -> Cylinder | SceneBody | ContainerGeometry | None:
    keys = r.mapping(node, f"{where} geometry", (), ("cylinder", "body", "container"))
    if keys is None:
        return None
    if len(keys) != 1:
        r.problem(
            node,
            f"{where} geometry must name exactly one shape",
            "'cylinder: {radius: R, height: H}', 'body: <scene body name>' or "
            "'container: <container name | scene>'",
        )
        return None
    if "body" in keys:
        body = r.string(keys["body"], f"{where} geometry body")
        return None if body is _INVALID else SceneBody(body)
    if "container" in keys:
        name = r.string(keys["container"], f"{where} geometry container")
        return None if name is _INVALID else ContainerGeometry(name)
    dims = r.mapping(keys["cylinder"], f"{where} cylinder", ("radius", "height"))
    if dims is None or len(dims) != 2:
        return None
    radius = r.number(dims["radius"], f"{where} cylinder radius", LENGTH)
    height = r.number(dims["height"], f"{where} cylinder height", LENGTH)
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
        offset = _read_offset(r, keys["offset"], f"{where} frame {name!r} offset")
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


def _read_offset(r: _Reader, node: yaml.Node, where: str) -> Any:
    """Three numbers [m]; a component may be written ``height`` (the object's height)."""
    if isinstance(node, yaml.SequenceNode) and len(node.value) == 3:
        items = node.value
        if any(isinstance(i, yaml.ScalarNode) and i.value == HEIGHT for i in items):
            values = [
                HEIGHT
                if isinstance(item, yaml.ScalarNode) and item.value == HEIGHT
                else r.number(item, f"{where}[{i}]", POSITION)
                for i, item in enumerate(items)
            ]
            return _INVALID if _INVALID in values else tuple(values)
    return r.numbers(node, where, 3, POSITION)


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
    name = r.name(keys["name"], f"{where} name", "/", SLASH) if "name" in keys else _INVALID
    if name is not _INVALID:
        where = f"phase {name!r}"
    phase = name if isinstance(name, str) else "?"
    velocity = (
        _read_velocity(r, keys["velocity-limits"], where, phase)
        if "velocity-limits" in keys
        else None
    )
    constraints = (
        _read_constraints(r, keys["constraints"], where, phase, objects)
        if "constraints" in keys
        else None
    )
    end = _read_end(r, keys["end"], where, phase) if "end" in keys else None
    if "description" in keys:
        r.string(keys["description"], f"{where} description")
    if name is _INVALID or velocity is None or constraints is None or end is None:
        return None
    return PhaseSpec(name, velocity, tuple(constraints), end)


def _read_velocity(r: _Reader, node: yaml.Node, where: str, phase: str) -> dict[str, Param] | None:
    keys = r.mapping(node, f"{where} velocity-limits", VELOCITY_KEYS)
    if keys is None:
        return None
    params = {}
    for key in VELOCITY_KEYS:
        if key in keys:
            param = r.param(keys[key], f"{where} {key}", f"{phase}/{key}")
            if param is not _INVALID:
                params[key] = param
    return params if len(params) == len(VELOCITY_KEYS) else None


def _read_constraints(
    r: _Reader, node: yaml.Node, where: str, phase: str, objects: list[ObjectSpec] | None
) -> list[ConstraintSpec] | None:
    items = r.sequence(node, f"{where} constraints")
    if items is None:
        return None
    constraints, names = [], {}
    for index, item in enumerate(items):
        constraint = _read_constraint(r, item, f"{where} constraint {index + 1}", phase, objects)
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
    r: _Reader, node: yaml.Node, where: str, phase: str, objects: list[ObjectSpec] | None
) -> ConstraintSpec | None:
    keys = r.mapping(
        node, where, ("name", "measure", "bounds"), ("weight", "gain", "controlled", "description")
    )
    if keys is None:
        return None
    name = r.name(keys["name"], f"{where} name", "/", SLASH) if "name" in keys else _INVALID
    if isinstance(name, str) and name in RESERVED_NAMES:
        name = r.problem(
            keys["name"],
            f"{where} name {name!r} is the name of a phase parameter",
            f"a name other than {_keys(RESERVED_NAMES)}",
        )
    if name is not _INVALID:
        where = f"{where.rsplit(' constraint', 1)[0]} constraint {name!r}"
    measure = _read_measure(r, keys["measure"], where, objects) if "measure" in keys else None
    bounds = (
        r.param(keys["bounds"], f"{where} bounds", f"{phase}/{name}")
        if "bounds" in keys
        else _INVALID
    )
    weight = r.number(keys["weight"], f"{where} weight", WEIGHT) if "weight" in keys else 1.0
    gain = r.number(keys["gain"], f"{where} gain", GAIN) if "gain" in keys else 1.0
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
) -> Measure | None:
    if _scalar_key(node, "kind") == JointMarginMeasure.kind:
        keys = r.mapping(node, f"{where} measure", ("kind",), ())
        return None if keys is None else JointMarginMeasure()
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
                f"kinds: {', '.join(MEASURE_KINDS)}",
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


def _scalar_key(node: yaml.Node, key: str) -> str | None:
    """The text of a mapping's scalar value under ``key``, or None."""
    if not isinstance(node, yaml.MappingNode):
        return None
    for k, v in node.value:
        if isinstance(k, yaml.ScalarNode) and k.value == key and isinstance(v, yaml.ScalarNode):
            return v.value
    return None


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
        vector = r.numbers(node, where, 3, AXIS)
        if vector is _INVALID:
            return _INVALID
        if math.hypot(*vector) < 1e-9:
            return r.problem(node, f"{where} is the zero vector", "a non-zero 3-vector")
        return vector
    return r.problem(node, f"{where} must be x, y, z or a 3-vector", "x, y, z or [ax, ay, az]")


def _read_end(r: _Reader, node: yaml.Node, where: str, phase: str) -> EndSpec | None:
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
            wait = r.param(c["wait"], f"{where} converged wait", f"{phase}/wait")
            delta_v = r.number(c["delta-v"], f"{where} converged delta-v", SPEED_TOLERANCE)
            delta_omega = r.number(
                c["delta-omega"], f"{where} converged delta-omega", SPIN_TOLERANCE
            )
            if _INVALID in (wait, delta_v, delta_omega):
                ok = False
            else:
                converged = ConvergedSpec(wait, delta_v, delta_omega)
    if "event" in keys:
        event = r.string(keys["event"], f"{where} event")
        ok = ok and event is not _INVALID
    if "timeout" in keys:
        timeout = r.number(keys["timeout"], f"{where} timeout", TIMEOUT)
        ok = ok and timeout is not _INVALID
    return EndSpec(converged, event, timeout) if ok else None
