"""Compile a bound motion frame into phase controllers (paper 002 Sec. IV-C).

Points ``<object>.<frame>`` become point features: on the controlled object they are fixed in
the model frame that carries the object's origin (``controlled_frame``, by default the
object's name); on any other object they are fixed in the observation frame named after that
object, whose pose the plant reports each cycle. Only constraints with ``controlled: true``
become QP rows, a phase's ``joint-margin`` rows after its others (``PhaseController``'s fused
path takes them there); the phase's velocity limits become hard rows on the controlled origin
frame.
"""

from __future__ import annotations

from collections.abc import Collection, Mapping
from dataclasses import dataclass
from typing import Any

from cbmc.constraints import TaskConstraint, VelocityLimits
from cbmc.controller import PhaseController
from cbmc.errors import ConfigurationError
from cbmc.kinematics import KinematicModel
from cbmc.motion_frame.spec import (
    BindError,
    ContainerGeometry,
    Cylinder,
    HeldContainer,
    JointMarginMeasure,
    MotionFrame,
    ObjectSpec,
    PhaseSpec,
)
from cbmc.qp.backends import DEFAULT_SOLVER
from cbmc.tasks import AxisComponent, JointMargin, PointFeature, RelativePosition


@dataclass(frozen=True)
class CompiledPhase:
    """A phase ready to run: its spec, its controller and how it ends."""

    spec: PhaseSpec
    controller: PhaseController

    @property
    def name(self) -> str:
        return self.spec.name


def check_observed(frame: MotionFrame, observed_frames: Collection[str]) -> None:
    """Raise ``ConfigurationError`` if an uncontrolled object of ``frame`` is not observed."""
    for obj in frame.objects:
        if not obj.controlled and obj.name not in observed_frames:
            raise ConfigurationError(
                f"{frame.source or 'the motion frame'}: object {obj.name!r} is not in this "
                f"scene; the scene has: {', '.join(sorted(observed_frames)) or 'no frames'}"
            )


GEOMETRY_TOLERANCE_M = 5e-4
"""A frame's cylinder agrees with the held container within this [m]."""


def held_height(frame: MotionFrame, held: HeldContainer | None) -> float | None:
    """The height [m] that the controlled object's ``height`` offsets stand for; raises
    ``ConfigurationError`` if the frame's geometry disagrees with the container the scene
    holds (``held``), or needs one and none is given."""
    obj: ObjectSpec = frame.controlled_object
    source = frame.source or "the motion frame"
    geometry = obj.geometry
    if isinstance(geometry, Cylinder):
        if held is not None and (
            abs(geometry.radius - held.radius) > GEOMETRY_TOLERANCE_M
            or abs(geometry.height - held.height) > GEOMETRY_TOLERANCE_M
        ):
            raise ConfigurationError(
                f"{source}: object {obj.name!r} is a cylinder of radius {geometry.radius} m "
                f"and height {geometry.height} m, but the scene holds container "
                f"{held.name!r} (lip radius {held.radius:.4f} m, height {held.height:.4f} m); "
                "write 'geometry: {container: scene}' to take the scene's"
            )
        return geometry.height
    if isinstance(geometry, ContainerGeometry):
        if held is None:
            if obj.uses_height:
                raise ConfigurationError(
                    f"{source}: object {obj.name!r} takes its height from the container "
                    f"{geometry.container!r}; compile it against a scene (held=...)"
                )
            return None
        if not geometry.from_scene and geometry.container != held.name:
            raise ConfigurationError(
                f"{source}: object {obj.name!r} is container {geometry.container!r}, but the "
                f"scene holds {held.name!r}; run it with --container {geometry.container} or "
                "write 'geometry: {container: scene}'"
            )
        return held.height
    return held.height if held is not None else None


def compile_motion_frame(
    frame: MotionFrame,
    model: KinematicModel,
    controlled_frame: str | None = None,
    solver: str = DEFAULT_SOLVER,
    dt: float = 0.001,
    controller_options: Mapping[str, Any] | None = None,
    observed_frames: Collection[str] | None = None,
    held: HeldContainer | None = None,
) -> list[CompiledPhase]:
    """One ``PhaseController`` per phase of a bound frame, in order. A streamed parameter
    compiles to its start value (``initial`` or bound); ``PhaseBounds`` changes it later.

    ``observed_frames``: the frames whose poses the caller's observations will carry (a
    plant's scene); when given, every uncontrolled object of the frame must be one of them,
    or the phases would run on observations that lack it (a zero command every cycle).
    ``held``: the container the scene holds as the controlled object; the frame's geometry
    is checked against it and its ``height`` offsets take its height (``held_height``)."""
    if not frame.is_bound:
        raise BindError(
            f"{frame.source or 'the motion frame'} has unbound placeholders: "
            f"{', '.join(frame.placeholders)}; bind them first (frame.bind(...))"
        )
    controlled = frame.controlled_object
    origin = controlled_frame or controlled.name
    if origin not in model.frame_names:
        raise ConfigurationError(
            f"the model has no frame {origin!r} for the controlled object {controlled.name!r}; "
            f"add it (e.g. arm.add_frame({origin!r}, 'tool', ...)) or pass controlled_frame; "
            f"model frames: {', '.join(model.frame_names)}"
        )
    if observed_frames is not None:
        check_observed(frame, observed_frames)
    height = held_height(frame, held)
    points: dict[str, PointFeature] = {}
    vectors: dict[tuple[str, str], RelativePosition] = {}

    def point(ref: str) -> PointFeature:
        if ref not in points:
            obj_name, frame_name = ref.split(".", 1)
            obj = frame.object(obj_name)
            base = origin if obj.controlled else obj.name
            try:
                offset = obj.origin_offset(frame_name, height if obj.controlled else None)
            except ValueError as exc:
                raise ConfigurationError(f"{frame.source or 'the motion frame'}: {exc}") from None
            points[ref] = PointFeature(base, offset)
        return points[ref]

    def axis_frame(ref: str) -> str:
        if ref == "world":
            return ref
        obj = frame.object(ref.split(".", 1)[0])
        return origin if obj.controlled else obj.name  # frames share their object's axes

    joints: list[JointMargin] = []

    def joint_margin(name: str) -> JointMargin:
        if not joints:
            limits = model.position_limits
            if limits is None or model.nq != model.nv:
                raise ConfigurationError(
                    f"{frame.source or 'the motion frame'}: constraint {name!r} measures the "
                    "joints' margin to their limits, but the model has no joint position "
                    "limits (1-dof joints with limits: nq == nv)"
                )
            try:
                joints.append(JointMargin(tuple(limits[0]), tuple(limits[1])))
            except ConfigurationError as exc:
                raise ConfigurationError(f"{frame.source or 'the motion frame'}: {exc}") from None
        return joints[0]

    compiled = []
    for phase in frame.phases:
        constraints, joint_rows = [], []
        for c in phase.constraints:
            if not c.controlled:
                continue
            lower, upper = c.bounds.value  # type: ignore[misc]
            if isinstance(c.measure, JointMarginMeasure):  # after the others: the fused path
                task = joint_margin(c.name)
                joint_rows.append(TaskConstraint(task, lower, upper, c.weight, c.gain, c.name))
                continue
            key = (c.measure.point, c.measure.relative_to)
            if key not in vectors:
                vectors[key] = RelativePosition(point(key[0]), point(key[1]))
            task = AxisComponent(vectors[key], c.measure.axis, axis_frame(c.measure.axis_frame))
            constraints.append(TaskConstraint(task, lower, upper, c.weight, c.gain, c.name))
        constraints += joint_rows
        v = {key: param.value for key, param in phase.velocity.items()}
        limits = VelocityLimits(
            origin,
            linear=(v["min-trans-velocity"], v["max-trans-velocity"]),
            angular=(v["min-rot-velocity"], v["max-rot-velocity"]),
        )
        controller = PhaseController(
            model,
            constraints,
            limits,
            solver=solver,
            dt=dt,
            name=phase.name,
            **dict(controller_options or {}),
        )
        compiled.append(CompiledPhase(phase, controller))
    return compiled
