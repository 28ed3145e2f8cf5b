"""The pouring scenes: table, Panda, the cup held in the hand with its liquid, and a target
(the pancake maker of paper 002, or a glass on a scale). Built with ``mujoco.MjSpec`` on the
arm of ``cbmc.robots.mujoco_arm`` (same URDF as Pinocchio). Calibration: docs/plant.md.

The liquid in the cup is a massive body whose mass and centre follow the reservoir
(``cbmc.robots.reservoir``); the particles it pours wait asleep in a pool under the table,
one per ``LiquidSpec.particle_ml`` of the liquid, until they leave over the lip.

World: z up, the table top at z = 0, the arm's base at the origin. The cup (any container of
``cbmc.robots.containers``, paper 002's by default) is fixed to the hand's TCP in a side grasp
(``cup_in_tool``) derived from its shape; its origin is its bottom centre.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

from cbmc.robots.arm import PinocchioArm, load_arm
from cbmc.robots.containers import DEFAULT_CONTAINER, GLASS, WALL_BOXES, Container, container
from cbmc.robots.errors import RobotModelError
from cbmc.robots.ik import place_upright
from cbmc.robots.liquid import LIQUIDS, LiquidSpec, TargetRegion
from cbmc.robots.mujoco_arm import arm_spec

TABLE_TOP_M = 0.0
CUP_FRAME = "cup"
# Side grasp: cup z = -tool x, cup x = tool z. One place owns this transform (``cup_in_tool``):
# both Pinocchio and MuJoCo take it from here.
CUP_IN_TOOL_ROTATION = np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])
# A configuration with the hand horizontal and the TCP pointing along +x (IK start guess).
SIDE_GRASP_GUESS = np.array([1.274, -1.25, -2.26, -2.514, 2.088, 2.244, 0.109])
DEFAULT_GRASP = "behind"
"""The grasp every scene has unless told (``GRASPS``): every result unless said otherwise."""
GRASPS: dict[str, tuple[np.ndarray, tuple[float, float, float]]] = {
    "behind": (SIDE_GRASP_GUESS, (1.0, 0.0, 0.0)),
    "left": (np.array([-0.164, 0.753, -0.005, -2.002, -1.725, 1.637, 0.405]), (0.0, -1.0, 0.0)),
}
"""Where the hand holds the cup from, upright: an IK start guess and the tool's z (the
approach, world axes). ``behind`` (the default): the hand behind the cup, so that tilting it
toward +x falls on the wrist's joint 6, 75 degrees from upright to its limit, too little for
a bottle (docs/results.md, the wine bottle). ``left``: the hand on the cup's left (+y), the
tilt on joint 7, the flange, with every joint near mid-range (ours, beyond the papers)."""
GRASP_TOLERANCE_DEG = 45.0
"""The IK's posture must hold the tool's z within this of its grasp's direction."""

# contact parameters (docs/plant.md): stiff contacts for 6 mm spheres; priorities decide
# whose condim/friction a contact takes.
STIFF_SOLREF = (0.002, 1.0)
SUPPORT_GAP_M = 0.003
"""The cup counts as supported while its lowest point is within this of a surface [m]."""


Surface = tuple[float, tuple[float, float], float | None]
"""A surface the cup can stand on: (top height [m], centre xy [m], radius [m] or None for
the whole table)."""


@dataclass(frozen=True)
class SceneKind:
    """One kind of pouring scene: what it adds to the table and what it offers.

    ``frame``: the observation frame of its target (the target's top centre, posed each
    cycle), the one name a motion frame's uncontrolled object must have; ``liquid``: what it
    pours unless told otherwise; ``add_target(spec, config)`` builds the target's bodies,
    sites and sensors; ``region(config)``: where resting liquid counts as poured;
    ``surfaces(config)``: where, besides the table, the cup can stand."""

    name: str
    frame: str
    liquid: str
    add_target: Callable[[mujoco.MjSpec, SceneConfig], None]
    region: Callable[[SceneConfig], TargetRegion]
    surfaces: Callable[[SceneConfig], list[Surface]]


@dataclass(frozen=True)
class SceneConfig:
    """What varies between episodes: the scene kind, the container held and its fill, the
    cup's start position. ``container``: a name of ``cbmc.robots.containers.CONTAINERS`` or
    a ``Container``; ``cup`` is it after construction."""

    kind: str = "pancake"  # a name of SCENE_KINDS: "pancake" | "glass" | "turntable"
    fill: float = 0.5  # liquid volume / the container's capacity
    container: Container | str = DEFAULT_CONTAINER
    cup_xy: tuple[float, float] = (0.45, -0.2)  # [m] start position of the cup on the table
    target_xy: tuple[float, float] = (0.55, 0.15)  # [m] maker or glass centre
    maker_radius: float = 0.10
    maker_height: float = 0.02
    glass: Container = GLASS  # the glass scene's receiving glass
    # the turntable scene (paper 003): the maker rides, at target_xy at the start, on a
    # table turning about turntable_xy at turntable_speed [rad/s] (counter-clockwise seen
    # from above)
    turntable_xy: tuple[float, float] = (0.65, 0.15)
    turntable_radius: float = 0.2
    turntable_speed: float = 0.3
    liquid: LiquidSpec | None = None  # None: the scene kind's liquid
    seed: int = 0  # the noise of the sensors and of where the liquid leaves the lip
    grasp: str = DEFAULT_GRASP  # a name of GRASPS: where the hand holds the cup from

    def __post_init__(self) -> None:
        if self.kind not in SCENE_KINDS:
            raise ValueError(f"scene kind {self.kind!r}: use {' or '.join(map(repr, SCENE_KINDS))}")
        if self.grasp not in GRASPS:
            raise ValueError(f"grasp {self.grasp!r}: use {' or '.join(map(repr, GRASPS))}")
        if not 0.0 <= self.fill <= 1.0:
            raise ValueError(f"fill {self.fill} must be in [0, 1] (liquid volume / capacity)")
        if self.liquid is None:
            object.__setattr__(self, "liquid", LIQUIDS[SCENE_KINDS[self.kind].liquid])
        if isinstance(self.container, str):
            object.__setattr__(self, "container", container(self.container))

    @property
    def cup(self) -> Container:
        """The container the arm holds (never a name after construction)."""
        assert isinstance(self.container, Container)
        return self.container

    @property
    def liquid_spec(self) -> LiquidSpec:
        """The liquid (never None after construction)."""
        assert self.liquid is not None
        return self.liquid

    @property
    def particles(self) -> int:
        """How many particles the liquid in the cup makes: its volume over a particle's."""
        return particles_for(self.cup, self.liquid_spec, self.fill)

    @property
    def scene_kind(self) -> SceneKind:
        return SCENE_KINDS[self.kind]

    @property
    def observed_frames(self) -> tuple[str, ...]:
        """The frames (besides the arm's own) whose poses this scene reports each cycle."""
        return (self.scene_kind.frame,)


# random reachable start positions of the cup, by seed (checked by IK when the scene is built)
START_REGION = ((0.35, -0.35), (0.55, -0.10))


def random_cup_xy(rng: np.random.Generator) -> tuple[float, float]:
    (x0, y0), (x1, y1) = START_REGION
    return float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1))


def particles_for(cup: Container, liquid: LiquidSpec, fill: float) -> int:
    """Particles in a cup filled to ``fill`` of its capacity."""
    return int(round(fill * cup.capacity_m3 / liquid.particle_volume_m3))


def pool_positions(n: int, radius: float) -> np.ndarray:
    """Where the n particles wait [m]: a grid under the table, spaced well apart."""
    pitch, columns = 3.0 * radius, 40
    k = np.arange(n)
    return np.stack(
        [0.1 + pitch * (k % columns), -0.3 + pitch * (k // columns), np.full(n, -0.3)], axis=1
    )


def cup_in_tool(cup: Container) -> np.ndarray:
    """The cup origin in the TCP frame [m]: its bottom centre ``grasp height`` down its axis
    (tool x) and its axis ``grasp distance`` beyond the TCP (tool z)."""
    height, distance = cup.grasp_offset_m
    return np.array([height, 0.0, distance])


def attach_cup(arm: PinocchioArm, cup: Container | str = DEFAULT_CONTAINER) -> PinocchioArm:
    """Add the cup frame to a Pinocchio arm exactly where the MuJoCo scene holds ``cup``."""
    cup = container(cup) if isinstance(cup, str) else cup
    arm.add_frame(CUP_FRAME, "tool", cup_in_tool(cup), rotation=CUP_IN_TOOL_ROTATION)
    return arm


@dataclass
class BuiltScene:
    """A compiled scene and the indices the plant needs."""

    config: SceneConfig
    model: mujoco.MjModel
    q0: np.ndarray  # arm start configuration [rad]
    particle_start: np.ndarray  # (N, 3) world positions in the pool [m]
    particle_volume_m3: float
    target_name: str  # "pancakemaker" or "glass": the observation frame of the target
    arm_joint_names: tuple[str, ...] = ()
    liquid_body: str = "cup-liquid"  # the body that carries the liquid's mass in the cup


def _cup_walls(
    body: mujoco.MjsBody,
    cup: Container,
    name: str,
    rgba: list[float],
    contype: int = 1,
    **contact: object,
) -> None:
    """A floor disk and, per band of the wall, ``WALL_BOXES`` thin boxes around the axis of
    ``body`` (its z), of total mass ``cup.mass_kg``."""
    floor = body.add_geom(
        name=f"{name}-floor",
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[cup.bottom_radius_m, cup.floor_m / 2, 0],
        pos=[0, 0, cup.floor_m / 2],
        rgba=rgba,
        contype=contype,
        conaffinity=contype,
    )
    geoms = [floor]
    for b, band in enumerate(cup.wall_bands()):
        for k in range(WALL_BOXES):
            angle = 2 * math.pi * k / WALL_BOXES
            # about z by the angle, then lean outwards about the box's own y
            turn = np.array([math.cos(angle / 2), 0, 0, math.sin(angle / 2)])
            lean = np.array([math.cos(band.lean_rad / 2), 0, math.sin(band.lean_rad / 2), 0])
            quat = np.zeros(4)
            mujoco.mju_mulQuat(quat, turn, lean)
            geoms.append(
                body.add_geom(
                    name=f"{name}-wall{k}" if b == 0 else f"{name}-wall{b}-{k}",
                    type=mujoco.mjtGeom.mjGEOM_BOX,
                    size=[cup.wall_m / 2, band.half_width_m, band.half_length_m],
                    pos=[
                        band.radius_m * math.cos(angle),
                        band.radius_m * math.sin(angle),
                        band.z_m,
                    ],
                    quat=quat.tolist(),
                    rgba=rgba,
                    contype=contype,
                    conaffinity=contype,
                )
            )
    for geom in geoms:
        geom.mass = cup.mass_kg / len(geoms)
        for key, value in contact.items():
            setattr(geom, key, value)


def build_scene(config: SceneConfig, arm: PinocchioArm | None = None) -> BuiltScene:
    """Compile the scene of ``config``; the arm starts holding the cup upright on the table."""
    cup, liquid = config.cup, config.liquid_spec
    arm = arm or attach_cup(load_arm("panda"), cup)
    start = np.array([*config.cup_xy, TABLE_TOP_M + 0.001])
    guess, approach = GRASPS[config.grasp]
    q0 = place_upright(arm, CUP_FRAME, start, guess)
    arm.update(q0)
    cup_rotation, cup_origin = arm.frame_pose(CUP_FRAME)
    tool_rotation, tool_origin = arm.frame_pose("tool")
    if float(tool_rotation[:, 2] @ approach) < math.cos(math.radians(GRASP_TOLERANCE_DEG)):
        raise RobotModelError(
            f"the arm holds the cup at {np.round(config.cup_xy, 3).tolist()} m from another side "
            f"than its grasp {config.grasp!r} (tool z {np.round(tool_rotation[:, 2], 2).tolist()})"
            "; choose another start position"
        )
    if not np.allclose(tool_rotation.T @ (cup_origin - tool_origin), cup_in_tool(cup), atol=1e-9):
        raise ValueError(
            f"the arm's {CUP_FRAME!r} frame is not where the scene holds {cup.name!r}: "
            "attach it with attach_cup(arm, config.cup)"
        )

    spec = arm_spec("panda")
    spec.option.timestep = 0.001
    spec.option.solver = mujoco.mjtSolver.mjSOL_CG
    # a resting pile never converges to 1e-8 (CG hit its 100 iterations every step); 20
    # warm-started iterations keep penetration (2.24 mm) and the pile within run-to-run noise
    spec.option.iterations = 20
    # the pool's particles sleep until poured (tolerance 0: nothing else ever falls asleep)
    spec.option.enableflags |= mujoco.mjtEnableBit.mjENBL_SLEEP
    spec.option.sleep_tolerance = 0.0
    spec.compiler.degree = False
    spec.visual.global_.offwidth = 1280
    spec.visual.global_.offheight = 720
    world = spec.worldbody
    world.add_light(pos=[0.4, 0.0, 2.0], dir=[0, 0, -1], castshadow=False)
    table = world.add_geom(
        name="table",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[0.8, 0.9, 0.02],
        pos=[0.4, 0.0, TABLE_TOP_M - 0.02],
        rgba=[0.75, 0.7, 0.62, 1],
    )
    table.priority, table.condim, table.friction = 2, 3, [1.0, 0.005, 0.0001]
    table.solref = list(STIFF_SOLREF)

    hand = spec.body("panda_hand_tcp")
    cup_body = hand.add_body(
        name=CUP_FRAME, pos=cup_in_tool(cup).tolist(), quat=_quat(CUP_IN_TOOL_ROTATION)
    )
    cup_body.gravcomp = 1.0
    cup_body.add_site(name=CUP_FRAME, pos=[0, 0, 0])
    _cup_walls(cup_body, cup, CUP_FRAME, [0.85, 0.85, 0.95, 0.35])
    # the liquid in the cup: mass, centre and inertia rewritten each step by the plant
    liquid_body = cup_body.add_body(name="cup-liquid", pos=[0, 0, 0])
    liquid_body.explicitinertial = True
    liquid_body.mass = max(liquid.density_kg_m3 * config.fill * cup.capacity_m3, 1e-9)
    liquid_body.ipos = [0, 0, cup.floor_m + 0.5 * config.fill * cup.inner_height_m]
    liquid_body.inertia = [1e-6, 1e-6, 1e-6]
    spec.add_sensor(
        name="wrist-force",
        type=mujoco.mjtSensor.mjSENS_FORCE,
        objtype=mujoco.mjtObj.mjOBJ_SITE,
        objname=CUP_FRAME,
    )
    spec.add_sensor(
        name="wrist-torque",
        type=mujoco.mjtSensor.mjSENS_TORQUE,
        objtype=mujoco.mjtObj.mjOBJ_SITE,
        objname=CUP_FRAME,
    )

    target_name = config.scene_kind.frame
    config.scene_kind.add_target(spec, config)

    spec.body("panda_link1").sleep = mujoco.mjtSleepPolicy.mjSLEEP_NEVER  # the arm's tree
    particle_start = pool_positions(config.particles, liquid.particle_radius_m)
    for i, position in enumerate(particle_start):
        body = world.add_body(name=f"particle{i}", pos=list(position))
        body.sleep = mujoco.mjtSleepPolicy.mjSLEEP_INIT
        for axis, name in ((1, 0, 0), "x"), ((0, 1, 0), "y"), ((0, 0, 1), "z"):
            body.add_joint(
                name=f"particle{i}-{name}", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=list(axis)
            )
        sphere = body.add_geom(
            name=f"particle{i}",
            type=mujoco.mjtGeom.mjGEOM_SPHERE,
            size=[liquid.particle_radius_m, 0, 0],
            mass=liquid.particle_mass_kg,
            rgba=[0.95, 0.8, 0.35, 1],
        )
        sphere.priority, sphere.condim = 1, 1
        if liquid.particle_friction > 0:
            sphere.condim, sphere.friction = 3, [liquid.particle_friction, 0.005, 0.0001]
        sphere.solref = list(STIFF_SOLREF)
    world.add_camera(name="pour", pos=[0.15, 1.05, 0.55], xyaxes=[-1, 0.1, 0, -0.05, -0.45, 1])
    model = spec.compile()
    return BuiltScene(
        config=config,
        model=model,
        q0=q0,
        particle_start=particle_start,
        particle_volume_m3=liquid.particle_volume_m3,
        target_name=target_name,
        arm_joint_names=tuple(f"panda_joint{i}" for i in range(1, 8)),
    )


def _quat(rotation: np.ndarray) -> list[float]:
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.asarray(rotation, dtype=float).ravel())
    return quat.tolist()


# -- the scene kinds -------------------------------------------------------------------------
def _maker(
    parent: mujoco.MjsBody, name: str, pos: list[float], config: SceneConfig, **mass: float
) -> None:
    """Paper 002's pancake maker, a hot plate (a cylinder), as a body of ``parent`` at
    ``pos``; its site ``name`` is the plate's top centre."""
    maker = parent.add_body(name=name, pos=pos)
    plate = maker.add_geom(
        name=name,
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[config.maker_radius, config.maker_height / 2, 0],
        pos=[0, 0, config.maker_height / 2],
        rgba=[0.2, 0.2, 0.22, 1],
        **mass,
    )
    plate.priority, plate.condim, plate.friction = 3, 3, [1.5, 0.01, 0.001]
    plate.solref = list(STIFF_SOLREF)
    maker.add_site(name=name, pos=[0, 0, config.maker_height])


def _add_maker(spec: mujoco.MjSpec, config: SceneConfig) -> None:
    """The maker on the table."""
    tx, ty = config.target_xy
    _maker(spec.worldbody, SCENE_KINDS["pancake"].frame, [tx, ty, TABLE_TOP_M], config)


def _maker_region(config: SceneConfig) -> TargetRegion:
    top = TABLE_TOP_M + config.maker_height
    # whatever rests above the maker's disk counts (a pile of batter stands high)
    return TargetRegion(config.target_xy, config.maker_radius, top - 0.005, top + 0.1)


def _maker_surfaces(config: SceneConfig) -> list[Surface]:
    return [(TABLE_TOP_M + config.maker_height, config.target_xy, config.maker_radius)]


GLASS_ON_SCALE_M = 0.02
"""Height of the scale's plate, on which the glass stands [m]."""


def _add_glass(spec: mujoco.MjSpec, config: SceneConfig) -> None:
    """A glass on a scale (papers 000, 001, 004): the scale's force sensor under the glass."""
    tx, ty = config.target_xy
    name = SCENE_KINDS["glass"].frame
    scale = spec.worldbody.add_body(name="scale", pos=[tx, ty, TABLE_TOP_M])
    scale.add_geom(
        name="scale",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[0.07, 0.07, GLASS_ON_SCALE_M / 2],
        pos=[0, 0, GLASS_ON_SCALE_M / 2],
        rgba=[0.3, 0.3, 0.3, 1],
    )
    glass = scale.add_body(name=name, pos=[0, 0, GLASS_ON_SCALE_M])
    _cup_walls(
        glass,
        config.glass,
        name,
        [0.8, 0.9, 1.0, 0.3],
        priority=3,
        condim=3,
        friction=[0.6, 0.005, 0.0001],
        solref=list(STIFF_SOLREF),
    )
    glass.add_site(name="glass-base", pos=[0, 0, 0])
    glass.add_site(name=name, pos=[0, 0, config.glass.height_m])
    spec.add_sensor(
        name="scale-force",
        type=mujoco.mjtSensor.mjSENS_FORCE,
        objtype=mujoco.mjtObj.mjOBJ_SITE,
        objname="glass-base",
    )


def _glass_region(config: SceneConfig) -> TargetRegion:
    bottom = TABLE_TOP_M + GLASS_ON_SCALE_M
    glass = config.glass
    return TargetRegion(config.target_xy, 0.5 * glass.diameter_m, bottom, bottom + glass.height_m)


TURNTABLE_TOP_M = 0.01
"""Height of the turntable's top, on which the maker rides [m]."""


def _add_turntable(spec: mujoco.MjSpec, config: SceneConfig) -> None:
    """The maker on a turntable (paper 003's moving target): a disk on a hinge about the
    vertical through ``turntable_xy``, held at ``turntable_speed`` by a velocity servo."""
    cx, cy = config.turntable_xy
    tx, ty = config.target_xy
    table = spec.worldbody.add_body(name="turntable", pos=[cx, cy, TABLE_TOP_M])
    table.sleep = mujoco.mjtSleepPolicy.mjSLEEP_NEVER  # it turns all the time
    table.add_joint(name="turntable", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, 1])
    disk = table.add_geom(
        name="turntable",
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[config.turntable_radius, TURNTABLE_TOP_M / 2, 0],
        pos=[0, 0, TURNTABLE_TOP_M / 2],
        rgba=[0.45, 0.45, 0.5, 1],
        mass=2.0,
    )
    disk.priority, disk.condim, disk.friction = 2, 3, [1.0, 0.005, 0.0001]
    disk.solref = list(STIFF_SOLREF)
    name = SCENE_KINDS["turntable"].frame
    _maker(table, name, [tx - cx, ty - cy, TURNTABLE_TOP_M], config, mass=1.0)
    spec.add_actuator(
        name="turntable",
        target="turntable",
        trntype=mujoco.mjtTrn.mjTRN_JOINT,
        gaintype=mujoco.mjtGain.mjGAIN_FIXED,
        biastype=mujoco.mjtBias.mjBIAS_AFFINE,
        gainprm=[50.0] + [0.0] * 9,
        biasprm=[0.0, 0.0, -50.0] + [0.0] * 7,  # force = 50 (ctrl - qvel): a velocity servo
    )


def _turntable_region(config: SceneConfig) -> TargetRegion:
    """The maker's disk where it starts; ``PouringPlant`` moves it with the maker."""
    top = TABLE_TOP_M + TURNTABLE_TOP_M + config.maker_height
    return TargetRegion(config.target_xy, config.maker_radius, top - 0.005, top + 0.1)


def _turntable_surfaces(config: SceneConfig) -> list[Surface]:
    return [(TABLE_TOP_M + TURNTABLE_TOP_M, config.turntable_xy, config.turntable_radius)]


SCENE_KINDS: dict[str, SceneKind] = {
    kind.name: kind
    for kind in (
        SceneKind("pancake", "pancakemaker", "batter", _add_maker, _maker_region, _maker_surfaces),
        SceneKind("glass", "glass", "water", _add_glass, _glass_region, lambda config: []),
        SceneKind(
            "turntable",
            "pancakemaker",
            "batter",
            _add_turntable,
            _turntable_region,
            _turntable_surfaces,
        ),
    )
}
"""The scene kinds by name (``SceneConfig.kind``)."""
