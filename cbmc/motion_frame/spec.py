"""The typed, immutable motion frame (paper 002 Fig. 2): objects, frames, phases, bounds.

A motion frame is what ``load_motion_frame`` returns and ``bind`` completes. Every bound is a
``Param``: a value, or a placeholder a learner fills (optionally with a documented default).
Parameter names are ``<phase>/<constraint>`` for task bounds (value: a (min, max) pair),
``<phase>/<velocity key>`` for the four velocity limits and ``<phase>/wait`` for the
convergence wait time (value: a number): the 14 parameters per phase of paper 002 Sec. IV-D.
"""

from __future__ import annotations

from collections.abc import Mapping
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


@dataclass(frozen=True)
class Param:
    """A bound: ``value`` when fixed; a placeholder (``learn=True``) otherwise, whose optional
    ``value`` is the documented default used by ``bind(..., use_defaults=True)``."""

    value: Value | None
    learn: bool = False

    @property
    def bound(self) -> bool:
        return not self.learn


@dataclass(frozen=True)
class Cylinder:
    radius: float  # [m]
    height: float  # [m]


@dataclass(frozen=True)
class SceneBody:
    """Geometry taken from a named body of the plant's scene."""

    body: str


@dataclass(frozen=True)
class FrameSpec:
    """A frame of reference of an object: ``offset`` [m] from ``parent`` (another frame of
    the same object) or, with no parent, from the object's origin. Axes as the origin's."""

    name: str
    offset: tuple[float, float, float]
    parent: str | None = None


@dataclass(frozen=True)
class ObjectSpec:
    name: str
    geometry: Cylinder | SceneBody
    frames: tuple[FrameSpec, ...]
    controlled: bool = False

    def frame(self, name: str) -> FrameSpec:
        for frame in self.frames:
            if frame.name == name:
                return frame
        raise KeyError(name)

    def origin_offset(self, name: str) -> tuple[float, float, float]:
        """Offset [m] of frame ``name`` from the object's origin (following parents)."""
        x = y = z = 0.0
        current: str | None = name
        seen: set[str] = set()
        while current is not None:
            if current in seen:
                raise ValueError(f"frames of {self.name!r} form a cycle at {current!r}")
            seen.add(current)
            frame = self.frame(current)
            x, y, z = x + frame.offset[0], y + frame.offset[1], z + frame.offset[2]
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
class ConstraintSpec:
    name: str
    measure: RelativePositionMeasure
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
            for key in VELOCITY_KEYS:
                params[f"{phase.name}/{key}"] = phase.velocity[key]
            for constraint in phase.constraints:
                params[f"{phase.name}/{constraint.name}"] = constraint.bounds
            if phase.end.converged is not None:
                params[f"{phase.name}/wait"] = phase.end.converged.wait
        return params

    @property
    def placeholders(self) -> list[str]:
        """Names of the bounds still to be filled."""
        return [name for name, param in self.parameters().items() if param.learn]

    @property
    def is_bound(self) -> bool:
        return not self.placeholders

    # -- binding ------------------------------------------------------------------------------
    def bind(self, bounds: Mapping[str, object], use_defaults: bool = False) -> MotionFrame:
        """A copy with placeholders filled from ``bounds`` (name -> (min, max) for task
        bounds, name -> number for velocity limits and wait). With ``use_defaults``, any
        placeholder not in ``bounds`` takes its documented default. Raises ``BindError``
        naming every unknown or still unbound parameter."""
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
                filled[name] = Param(_coerce(name, bounds[name], param))
            elif param.learn and use_defaults and param.value is not None:
                filled[name] = Param(param.value)
            elif param.learn:
                continue
            else:
                filled[name] = param
        missing = [name for name, param in params.items() if name not in filled]
        if missing:
            raise BindError(
                f"unbound placeholders: {', '.join(missing)} "
                "(give them in bounds, or use_defaults=True where the frame has defaults)"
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


def _coerce(name: str, value: object, like: Param) -> Value:
    """Check a bound for ``name`` against the kind of parameter it fills."""
    import math

    pair = name.split("/", 1)[1] not in (*VELOCITY_KEYS, "wait")
    try:
        if pair:
            lo, hi = (float(v) for v in value)  # type: ignore[union-attr]
            if not (math.isfinite(lo) and math.isfinite(hi)) or lo > hi:
                raise ValueError
            return (lo, hi)
        number = float(value)  # type: ignore[arg-type]
        if not math.isfinite(number):
            raise ValueError
        return number
    except (TypeError, ValueError):
        allowed = "a (min, max) pair of finite numbers, min <= max" if pair else "a finite number"
        raise BindError(f"bound for {name!r} is {value!r}; it must be {allowed}") from None
