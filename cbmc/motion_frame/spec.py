"""The typed, immutable motion frame (paper 002 Fig. 2): objects, frames, phases, bounds.

A motion frame is what ``load_motion_frame`` returns and ``bind`` completes. Every bound is a
``Param``: a value, or a placeholder a learner fills (optionally with a documented default).
Parameter names are ``<phase>/<constraint>`` for task bounds (value: a (min, max) pair),
``<phase>/<velocity key>`` for the four velocity limits and ``<phase>/wait`` for the
convergence wait time (value: a number): the 14 parameters per phase of paper 002 Sec. IV-D.
Every number of a frame follows one rule: ``check_number`` / ``check_pair`` against the
``Limit`` of its kind (``check_param`` for a bound, by parameter name), whether it comes from
a file, ``bind`` or a bounds file.

A parameter may be *streamed* (``Param.stream`` names its channel): its value changes while
the phase runs (a streamed learner or a monitor writes it through ``PhaseBounds``). It starts
from its ``initial`` value, or from a value bound like any placeholder's (which overrides an
``initial``); a streamed parameter with neither is a placeholder ``compile`` refuses.
"""

from __future__ import annotations

import math
import numbers
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, replace
from types import MappingProxyType

from cbmc.errors import CbmcError

Value = float | tuple[float, float]

VELOCITY_KEYS = ("min-trans-velocity", "max-trans-velocity", "min-rot-velocity", "max-rot-velocity")
"""The controllable-limit parameters of a phase (Fig. 2; eqs. 10-11), [m/s] and [rad/s]."""


class BindError(CbmcError, KeyError):
    """Bounds given to ``bind`` do not match the frame's placeholders."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0])


class BoundValueError(BindError, ValueError):
    """A value breaks the rule of its kind (``Limit``): ``what`` is wrong, ``allowed`` says
    what would do. Callers put where it is in front."""

    def __init__(self, what: str, allowed: str) -> None:
        self.what, self.allowed = what, allowed
        super().__init__(f"{what}; {allowed}")


# -- the one rule for the numbers of a motion frame -------------------------------------------
@dataclass(frozen=True)
class Limit:
    """The numbers a kind of value may take: finite, in [low, high] ``unit`` (``low`` itself
    excluded when ``low_open``); with ``pair``, a [min, max] pair of them with min <= max."""

    quantity: str
    unit: str
    low: float
    high: float
    low_open: bool = False
    pair: bool = False
    note: str = ""

    @property
    def interval(self) -> str:
        unit = f" {self.unit}" if self.unit else ""
        return f"{'(' if self.low_open else '['}{self.low:g}, {self.high:g}]{unit}"

    @property
    def allowed(self) -> str:
        shape = "a [min, max] pair with min <= max, each" if self.pair else "a number"
        note = f" ({self.note})" if self.note else ""
        return f"{self.quantity}: {shape} in {self.interval}{note}"

    def admits(self, value: float) -> bool:
        return (self.low < value if self.low_open else self.low <= value) and value <= self.high


STILL = "so that standing still is allowed"
POSITION = Limit("a position", "m", -10.0, 10.0)
LENGTH = Limit("a length", "m", 0.0, 10.0, low_open=True)
POSITION_BOUNDS = Limit("a relative-position bound", "m", -10.0, 10.0, pair=True)
AXIS = Limit("an axis component (only the direction counts)", "", -1000.0, 1000.0)
WAIT = Limit("a wait", "s", 0.0, 3600.0)
TIMEOUT = Limit("a timeout", "s", 0.0, 3600.0, low_open=True)
SPEED_TOLERANCE = Limit("a velocity tolerance", "m/s", 0.0, 10.0, low_open=True)
SPIN_TOLERANCE = Limit("an angular velocity tolerance", "rad/s", 0.0, 10.0, low_open=True)
WEIGHT = Limit("a weight", "", 0.0, 1000.0)
GAIN = Limit("a gain", "1/s", 0.0, 1000.0, low_open=True, note="1000/s closes a bound in 1 ms")
VELOCITY_LIMITS = {
    "min-trans-velocity": Limit("a minimum translational velocity", "m/s", -10.0, 0.0, note=STILL),
    "max-trans-velocity": Limit("a maximum translational velocity", "m/s", 0.0, 10.0, note=STILL),
    "min-rot-velocity": Limit("a minimum rotational velocity", "rad/s", -10.0, 0.0, note=STILL),
    "max-rot-velocity": Limit("a maximum rotational velocity", "rad/s", 0.0, 10.0, note=STILL),
}
"""What each velocity-limit parameter may be (eqs. 10-11)."""

CHANNEL = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]*")
"""A stream channel's name: letters, digits, '_', '.', '-' (the runner connects a streamed
learner or monitor by it)."""
CHANNEL_ALLOWED = "a channel name such as 'tilt' (letters, digits, '_', '.', '-')"

RESERVED_NAMES = (*VELOCITY_KEYS, "wait")
"""Parameter keys of a phase that no constraint may be named."""


def check_number(value: object, limit: Limit) -> float:
    """``value`` as a float if it is a real number (not a bool, not text), finite and within
    ``limit``; raises ``BoundValueError`` otherwise."""
    if isinstance(value, str):
        raise BoundValueError(f"is the text {value!r}, not a number", limit.allowed)
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise BoundValueError(f"is {value!r}, not a number", limit.allowed)
    number = float(value)
    if not math.isfinite(number):
        raise BoundValueError(f"is {number:g}, not a finite number", limit.allowed)
    if number > limit.high:
        raise BoundValueError(f"is {number:g} > {limit.high:g}", limit.allowed)
    if not limit.admits(number):
        sign = "<=" if number == limit.low else "<"
        raise BoundValueError(f"is {number:g} {sign} {limit.low:g}", limit.allowed)
    return number


def check_pair(value: object, limit: Limit) -> tuple[float, float]:
    """``value`` as a (min, max) pair of numbers that ``check_number`` admits, min <= max;
    raises ``BoundValueError`` otherwise."""
    items = list(value) if isinstance(value, Iterable) else None
    if isinstance(value, (str, bytes, Mapping)) or items is None or len(items) != 2:
        raise BoundValueError(f"is {value!r}, not a [min, max] pair", limit.allowed)
    number = replace(limit, pair=False)
    ends = []
    for end, item in zip(("min", "max"), items, strict=True):
        try:
            ends.append(check_number(item, number))
        except BoundValueError as exc:
            raise BoundValueError(f"has {end} that {exc.what}", limit.allowed) from None
    lo, hi = ends
    if lo > hi:
        raise BoundValueError(f"has min {lo:g} > max {hi:g}", limit.allowed)
    return (lo, hi)


def param_limit(name: str) -> Limit:
    """The rule of parameter ``name`` (``<phase>/<key>``): the velocity limits and the wait by
    their key, every other parameter a relative-position bound (the only measure kind)."""
    key = name.split("/", 1)[-1]
    return VELOCITY_LIMITS.get(key, WAIT if key == "wait" else POSITION_BOUNDS)


def check_param(name: str, value: object) -> Value:
    """The one rule for a bound, wherever it comes from (a file, ``bind``, a bounds file):
    ``value`` checked against ``param_limit(name)``; raises ``BoundValueError``."""
    limit = param_limit(name)
    return check_pair(value, limit) if limit.pair else check_number(value, limit)


@dataclass(frozen=True)
class Param:
    """A bound: ``value`` when fixed; a placeholder (``learn=True``) otherwise, whose optional
    ``value`` is the documented default used by ``bind(..., use_defaults=True)``.

    ``stream``: the channel of a streamed parameter (file: ``{stream: tilt}`` or
    ``{stream: tilt, initial: V}``), None for a static one. A streamed parameter's ``value``
    is its value at the start of the phase (``initial`` or bound); without one it is a
    placeholder (``learn=True``)."""

    value: Value | None
    learn: bool = False
    stream: str | None = None

    @property
    def bound(self) -> bool:
        return not self.learn

    @property
    def streamed(self) -> bool:
        """True when the value changes while the phase runs (``stream`` names the channel)."""
        return self.stream is not None

    def with_value(self, value: Value) -> Param:
        """This parameter bound to ``value`` (a streamed one stays streamed)."""
        return Param(value, stream=self.stream)


@dataclass(frozen=True)
class Cylinder:
    radius: float  # [m]
    height: float  # [m]


@dataclass(frozen=True)
class SceneBody:
    """Geometry taken from a named body of the plant's scene."""

    body: str


@dataclass(frozen=True)
class ContainerGeometry:
    """A pouring container by its name in the container registry (``cbmc containers``), or
    ``"scene"``: whichever container the scene holds. Its dimensions come from the scene
    when the frame is compiled (``HeldContainer``)."""

    container: str

    @property
    def from_scene(self) -> bool:
        return self.container == "scene"


@dataclass(frozen=True)
class HeldContainer:
    """The container the controlled object is in the scene: its registry name, its lip's
    inner radius [m] and its height [m] (outer bottom to lip). Compiling checks a frame's
    geometry against it and resolves ``height`` offsets with it."""

    name: str
    radius: float
    height: float


HEIGHT = "height"
"""An offset component written ``height``: the object's height (its geometry's), e.g. a
top-centre frame ``offset: [0, 0, height]`` on any container."""


@dataclass(frozen=True)
class FrameSpec:
    """A frame of reference of an object: ``offset`` [m] from ``parent`` (another frame of
    the same object) or, with no parent, from the object's origin. Axes as the origin's."""

    name: str
    offset: tuple[float | str, float | str, float | str]  # [m], or HEIGHT
    parent: str | None = None


@dataclass(frozen=True)
class ObjectSpec:
    name: str
    geometry: Cylinder | SceneBody | ContainerGeometry
    frames: tuple[FrameSpec, ...]
    controlled: bool = False

    @property
    def uses_height(self) -> bool:
        """Whether a frame offset is written ``height``."""
        return any(v == HEIGHT for frame in self.frames for v in frame.offset)

    def frame(self, name: str) -> FrameSpec:
        for frame in self.frames:
            if frame.name == name:
                return frame
        raise KeyError(name)

    def origin_offset(self, name: str, height: float | None = None) -> tuple[float, float, float]:
        """Offset [m] of frame ``name`` from the object's origin (following parents);
        ``height`` [m] stands for the components written ``height`` (a cylinder's own height
        when not given)."""
        if height is None and isinstance(self.geometry, Cylinder):
            height = self.geometry.height
        x = y = z = 0.0
        current: str | None = name
        seen: set[str] = set()
        while current is not None:
            if current in seen:
                raise ValueError(f"frames of {self.name!r} form a cycle at {current!r}")
            seen.add(current)
            frame = self.frame(current)
            if HEIGHT in frame.offset and height is None:
                raise ValueError(
                    f"frame {current!r} of {self.name!r} is offset by the object's height, "
                    "which its geometry takes from the scene: compile it with the scene's container"
                )
            dx, dy, dz = (height if v == HEIGHT else v for v in frame.offset)
            x, y, z = x + dx, y + dy, z + dz  # type: ignore[operator]
            current = frame.parent
        return (x, y, z)


@dataclass(frozen=True)
class RelativePositionMeasure:
    """e = component of p(point) - p(relative_to) along ``axis`` (in ``axis_frame``)
    (paper 002 eqs. 12-16). Points are ``"<object>.<frame>"``."""

    point: str
    relative_to: str
    axis: str | tuple[float, float, float]
    axis_frame: str = "world"

    kind = "relative-position"


@dataclass(frozen=True)
class JointMarginMeasure:
    """e_i = each joint's distance to its nearer position limit [rad] (``cbmc.tasks.
    JointMargin``; ours, beyond paper 002): one row per joint of the controlled model."""

    kind = "joint-margin"


Measure = RelativePositionMeasure | JointMarginMeasure
MEASURE_KINDS = (RelativePositionMeasure.kind, JointMarginMeasure.kind)


@dataclass(frozen=True)
class ConstraintSpec:
    name: str
    measure: Measure
    bounds: Param
    weight: float = 1.0
    gain: float = 1.0
    controlled: bool = True  # False: a recorded (learned) parameter, not a QP row


@dataclass(frozen=True)
class ConvergedSpec:
    """Algorithm 1 of paper 002: the phase has converged once the controlled object's twist
    stayed within |v_i| <= delta_v [m/s] and |omega_i| <= delta_omega [rad/s] for the last
    ``wait`` seconds."""

    wait: Param
    delta_v: float
    delta_omega: float


@dataclass(frozen=True)
class EndSpec:
    """A phase ends on whichever happens first."""

    converged: ConvergedSpec | None = None
    event: str | None = None
    timeout: float | None = None  # [s]


@dataclass(frozen=True)
class PhaseSpec:
    name: str
    velocity: Mapping[str, Param]  # VELOCITY_KEYS -> Param (a read-only mapping)
    constraints: tuple[ConstraintSpec, ...]
    end: EndSpec

    def __post_init__(self) -> None:
        object.__setattr__(self, "velocity", MappingProxyType(dict(self.velocity)))

    def parameters(self) -> dict[str, Param]:
        """This phase's bounds by parameter name (``<phase>/<key>``), in file order."""
        params = {f"{self.name}/{key}": self.velocity[key] for key in VELOCITY_KEYS}
        for constraint in self.constraints:
            params[f"{self.name}/{constraint.name}"] = constraint.bounds
        if self.end.converged is not None:
            params[f"{self.name}/wait"] = self.end.converged.wait
        return params


@dataclass(frozen=True)
class MotionFrame:
    """A whole motion frame; ``source`` (the file it came from) does not count in equality."""

    problem: str
    objects: tuple[ObjectSpec, ...]
    phases: tuple[PhaseSpec, ...]
    source: str = field(default="", compare=False)

    # -- queries ------------------------------------------------------------------------------
    def object(self, name: str) -> ObjectSpec:
        for obj in self.objects:
            if obj.name == name:
                return obj
        raise KeyError(name)

    @property
    def controlled_object(self) -> ObjectSpec:
        return next(obj for obj in self.objects if obj.controlled)

    def parameters(self) -> dict[str, Param]:
        """Every bound of the frame by parameter name, in file order."""
        params: dict[str, Param] = {}
        for phase in self.phases:
            params.update(phase.parameters())
        return params

    @property
    def placeholders(self) -> list[str]:
        """Names of the bounds still to be filled (streamed ones without an initial value
        among them)."""
        return [name for name, param in self.parameters().items() if param.learn]

    @property
    def streamed(self) -> dict[str, str]:
        """Streamed parameter name -> its channel, in file order."""
        return {name: p.stream for name, p in self.parameters().items() if p.stream is not None}

    @property
    def is_bound(self) -> bool:
        return not self.placeholders

    # -- binding ------------------------------------------------------------------------------
    def bind(self, bounds: Mapping[str, object], use_defaults: bool = False) -> MotionFrame:
        """A copy with placeholders filled from ``bounds`` (name -> (min, max) for task
        bounds, name -> number for velocity limits and wait), each checked by
        ``check_param`` (the rule a file's bounds follow). With ``use_defaults``, any
        placeholder not in ``bounds`` takes its documented default. A streamed parameter
        stays streamed: a value bound to it is its start value (overriding its ``initial``).
        Raises ``BindError`` naming every unknown or still unbound parameter,
        ``BoundValueError`` (a ``BindError``) for a value its parameter does not admit."""
        params = self.parameters()
        unknown = [name for name in bounds if name not in params]
        if unknown:
            raise BindError(
                f"no parameter named {', '.join(map(repr, unknown))}; "
                f"parameters of this frame: {', '.join(params)}"
            )
        filled: dict[str, Param] = {}
        for name, param in params.items():
            if name in bounds:
                try:
                    filled[name] = param.with_value(check_param(name, bounds[name]))
                except BoundValueError as exc:
                    raise BoundValueError(f"bound {name!r} {exc.what}", exc.allowed) from None
            elif param.learn and use_defaults and param.value is not None:
                filled[name] = param.with_value(param.value)
            elif param.learn:
                continue
            else:
                filled[name] = param
        missing = [name for name, param in params.items() if name not in filled]
        if missing:
            streamed = [name for name in missing if params[name].streamed]
            also = (
                f"; streamed ones ({', '.join(streamed)}) start from a bound value or their "
                "'initial' in the file"
                if streamed
                else ""
            )
            raise BindError(
                f"unbound placeholders: {', '.join(missing)} "
                f"(give them in bounds, or use_defaults=True where the frame has defaults){also}"
            )
        return self._with_params(filled)

    def _with_params(self, params: Mapping[str, Param]) -> MotionFrame:
        phases = []
        for phase in self.phases:
            velocity = {key: params[f"{phase.name}/{key}"] for key in VELOCITY_KEYS}
            constraints = tuple(
                replace(c, bounds=params[f"{phase.name}/{c.name}"]) for c in phase.constraints
            )
            end = phase.end
            if end.converged is not None:
                end = replace(
                    end, converged=replace(end.converged, wait=params[f"{phase.name}/wait"])
                )
            phases.append(replace(phase, velocity=velocity, constraints=constraints, end=end))
        return replace(self, phases=tuple(phases))
