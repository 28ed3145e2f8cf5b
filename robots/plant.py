"""The MuJoCo pouring plant at 1 kHz: step with joint-velocity commands, read sensors,
classify the liquid and detect events online.

``PouringPlant(build_scene(config))``; each cycle: ``sensors()`` (or ``observe()``) ->
``step(q_dot)``. The arm's ``intvelocity`` servos track the commanded joint velocities
[rad/s]. ``sensors()`` is what a real robot senses (``cbmc.robots.sensors.Sensors``, with the
F/T and scale noise models); ``ground_truth()`` is the liquid's bookkeeping, for evaluation
only (``cbmc.robots.liquid.GroundTruth``). docs/plant.md, "Sensors and ground truth".
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from cbmc.robots.errors import PlantUnstableError
from cbmc.robots.events import EventDetectors, StepSignals
from cbmc.robots.liquid import (
    GroundTruth,
    ParticleClassifier,
    ParticleCounts,
    ParticleState,
    TargetRegion,
)
from cbmc.robots.reservoir import Reservoir
from cbmc.robots.scene import CUP_FRAME, SUPPORT_GAP_M, TABLE_TOP_M, BuiltScene, Surface
from cbmc.robots.sensors import (
    ForceTorqueSensor,
    ScaleSensor,
    Sensors,
    SensorSpec,
    vector_layout,
)


@dataclass(frozen=True)
class PlantObservation:
    """One cycle's measurements (SI; poses as (R, p), twists [v; omega] in world axes)."""

    time_s: float
    q: np.ndarray  # arm joint angles [rad]
    q_dot: np.ndarray  # arm joint velocities [rad/s]
    cup_pose: tuple[np.ndarray, np.ndarray]
    cup_twist: np.ndarray  # (6,) [m/s, rad/s] of the cup origin
    target_pose: tuple[np.ndarray, np.ndarray]  # the maker's or the glass's top centre
    wrist_force: np.ndarray  # (3,) [N] on the cup site, site axes
    wrist_torque: np.ndarray  # (3,) [N m]
    scale_force: np.ndarray | None  # (3,) [N] under the glass (glass scene only)


EVENT_OPTIONS = {"rotation_threshold_rad_s": 0.3}
"""Detector settings of the plant. Tilting faster than 0.3 rad/s is a rotation: while phase 1
carries the cup within its upright band (+-2.7 deg) it tilts at up to ~0.22 rad/s
(docs/plant.md). Pass the same to ``cbmc.robots.events.detect_offline`` for a recording."""


class PouringPlant:
    """A scene's model and data, with the liquid's bookkeeping and the event detectors.
    ``sensor_spec``: the F/T and scale noise models (default ``SensorSpec()``: an ATI Mini45
    and a 0.1 g balance; ``SensorSpec.ideal()``: noise-free), seeded by the scene's seed."""

    def __init__(self, scene: BuiltScene, sensor_spec: SensorSpec | None = None) -> None:
        self.scene = scene
        self.sensor_spec = sensor_spec if sensor_spec is not None else SensorSpec()
        m = self.model = scene.model
        self.data = mujoco.MjData(m)
        self.dt = float(m.opt.timestep)
        joints = [m.joint(name) for name in scene.arm_joint_names]
        self._arm_qpos = _as_slice([j.qposadr[0] for j in joints])
        self._arm_dof = _as_slice([j.dofadr[0] for j in joints])
        self._actuators = np.array([m.actuator(name).id for name in scene.arm_joint_names])
        n = len(scene.particle_start)
        self.n_particles = n
        first = m.joint("particle0-x").qposadr[0] if n else 0
        self._particle_qpos = slice(first, first + 3 * n)
        first_dof = m.joint("particle0-x").dofadr[0] if n else 0
        self._particle_dof = slice(first_dof, first_dof + 3 * n)
        # parked particles collide with nothing (not even in the broadphase) until released
        self._particle_geom = np.array([m.geom(f"particle{i}").id for i in range(n)], dtype=int)
        self._particle_body = m.geom_bodyid[self._particle_geom].copy()
        self._cup_site = m.site(CUP_FRAME).id
        self._target_site = m.site(scene.target_name).id
        # the body the target is welded to: the world (it stays), or one that moves it (the
        # turntable's disk, whose reach is where liquid rides along)
        self._carrier = int(m.body_weldid[m.site_bodyid[self._target_site]])
        self._target_moves = self._carrier != 0
        self._carrier_reach = max(
            (float(m.geom_rbound[g]) for g in range(m.ngeom) if m.geom_bodyid[g] == self._carrier),
            default=0.0,
        )
        self._carrier_twist = np.zeros(6)  # MuJoCo's [omega; v] of the carrier
        self._target_twist = np.zeros(6)  # ... and of the target's site
        # a turntable (scene kind "turntable"): its servo's actuator and its hinge's dof
        self._turntable = (
            (m.actuator("turntable").id, int(m.joint("turntable").dofadr[0]))
            if _has(m, mujoco.mjtObj.mjOBJ_ACTUATOR, "turntable")
            else None
        )
        self._sensor = {
            name: (m.sensor(name).adr[0], m.sensor(name).dim[0])
            for name in ("wrist-force", "wrist-torque", "scale-force")
            if _has(m, mujoco.mjtObj.mjOBJ_SENSOR, name)
        }
        self._ft_slice = slice(0, 0)
        if "wrist-force" in self._sensor and "wrist-torque" in self._sensor:
            force, torque = self._sensor["wrist-force"][0], self._sensor["wrist-torque"][0]
            if torque != force + 3:
                raise ValueError("wrist-force and wrist-torque must be adjacent sensors")
            self._ft_slice = slice(force, force + 6)
        scale = self._sensor.get("scale-force")
        self._scale_z = scale[0] + 2 if scale is not None else None  # site z = world z
        lay = vector_layout(len(scene.arm_joint_names))
        self._vector_size = lay["scale_kg"].stop
        self._fields_at = tuple(
            lay[name]
            for name in ("q", "q_dot", "cup_rotation", "cup_position", "cup_twist", "wrist_ft")
        ) + (lay["scale_kg"].start,)
        self._twist_buffer = np.zeros(6)  # MuJoCo's [omega; v]
        self._twist = np.zeros(6)  # [v; omega], computed once per step
        self.gravity_m_s2 = float(-m.opt.gravity[2])
        cfg = scene.config
        self.liquid = cfg.liquid_spec
        # what turns a weight the F/T or the scale feels into a volume [kg/m^3]
        self.liquid_density_kg_m3 = self.liquid.density_kg_m3
        self._liquid_body = m.body(scene.liquid_body).id
        chain, body = [], self._liquid_body
        while body > 0:
            chain.append(body)
            body = int(m.body_parentid[body])
        self._liquid_chain = np.array(chain)  # its subtree masses follow its mass
        self._min_gap2 = (2.0 * self.liquid.particle_radius_m) ** 2
        self._particle_z_force = self.liquid.particle_mass_kg * -float(m.opt.gravity[2])
        cup = cfg.cup
        self._cup_bottom_radius = cup.bottom_radius_m  # outer, at its bottom and its lip [m]
        self._cup_lip_radius = cup.lip_radius_m + cup.wall_m
        self._cup_radius2 = (0.5 * cup.diameter_m) ** 2
        self._cup_height = cup.height_m
        self._surfaces: list[Surface] = [(TABLE_TOP_M, (0.0, 0.0), None)]
        self._surfaces += cfg.scene_kind.surfaces(cfg)
        self.capacity_m3 = cfg.cup.capacity_m3
        self.particle_volume_m3 = scene.particle_volume_m3
        self._target_region = cfg.scene_kind.region(cfg)
        self.reset()

    def reset(self) -> None:
        """Back to the start: the arm holding the cup on the table, the liquid at rest in it,
        every particle in the cup (asleep in the pool), no events."""
        d = self.data
        mujoco.mj_resetData(self.model, d)
        d.qpos[self._arm_qpos] = self.scene.q0
        d.act[self._actuators] = self.scene.q0  # the servos hold the start configuration
        if self._turntable is not None:  # turning at its speed from the start
            actuator, dof = self._turntable
            d.ctrl[actuator] = d.qvel[dof] = self.scene.config.turntable_speed
        mujoco.mj_forward(self.model, d)
        cfg = self.scene.config
        cup = cfg.cup
        self.classifier = ParticleClassifier(
            self.n_particles,
            tuple((z + cup.floor_m, r) for z, r in cup.wall),
            self._target_region,
            outer_radius=cup.reach_m,
            cling_m=2.5 * self.liquid.particle_radius_m,
        )
        liquid = self.liquid
        self.reservoir = Reservoir(
            cup.profile(),
            cup.floor_m,
            self.n_particles,
            liquid.particle_volume_m3,
            liquid.density_kg_m3,
            liquid.viscosity_pa_s,
            liquid.discharge_coefficient,
            cup.lip_reach_m,
            liquid.particle_radius_m,
            self.gravity_m_s2,
            np.random.default_rng([cfg.seed, 1]),
        )
        self._parked = list(range(self.n_particles - 1, -1, -1))  # a stack: pop() emits
        self._in_scene = np.ones(self.n_particles, dtype=bool)  # False: served (fresh_glass)
        self._collides(np.arange(self.n_particles), False)
        self._set_liquid_mass()
        mujoco.mj_forward(self.model, d)
        self.events = EventDetectors(self.dt, **EVENT_OPTIONS)
        kinds = mujoco.mjtWarning
        self._divergence_stats = tuple(  # views into MjData's warning counters, read per step
            d.warning[k] for k in (kinds.mjWARN_BADQPOS, kinds.mjWARN_BADQVEL, kinds.mjWARN_BADQACC)
        )
        self._unstable = self._divergences()
        self._steps = 0
        self._twist_step = -1  # the step whose cup twist ``_twist`` holds
        self._sensors: Sensors | None = None
        # live views into MjData (its buffers never move): no wrapper per read
        self._views = (
            d.qpos[self._arm_qpos] if isinstance(self._arm_qpos, slice) else None,
            d.qvel[self._arm_dof] if isinstance(self._arm_dof, slice) else None,
            d.site_xmat[self._cup_site],
            d.site_xpos[self._cup_site],
            d.sensordata[self._ft_slice] if self._ft_slice.stop else None,
        )
        self._truth: GroundTruth | None = None
        seed = cfg.seed
        self.ft_sensor = ForceTorqueSensor(self.sensor_spec.ft, seed, self.dt)
        self.scale_sensor: ScaleSensor | None = None
        if self._scale_z is not None:
            tare = d.sensordata[self._scale_z]  # the empty glass, at rest
            self.scale_sensor = ScaleSensor(
                self.sensor_spec.scale, seed, self.dt, tare, self.gravity_m_s2
            )
        if self.ft_sensor.filtered:
            self.ft_sensor.advance(0, d.sensordata[self._ft_slice])
        self.signals = self._signals()

    # -- measurements ---------------------------------------------------------------------------
    @property
    def target_moves(self) -> bool:
        """True when the target is not fixed in the world (the turntable's maker): its pose
        must be read every cycle."""
        return self._target_moves

    @property
    def target_region(self) -> TargetRegion:
        """Where resting particles count as poured (world frame [m]), this step."""
        return self.classifier.target

    @property
    def time_s(self) -> float:
        return float(self.data.time)

    def arm_q(self) -> np.ndarray:
        """Arm joint angles [rad] (a copy)."""
        return self.data.qpos[self._arm_qpos].copy()

    def arm_qdot(self) -> np.ndarray:
        """Arm joint velocities [rad/s] (a copy)."""
        return self.data.qvel[self._arm_dof].copy()

    def particle_positions(self) -> np.ndarray:
        """(N, 3) world positions [m] (slide joints: start + displacement)."""
        return self.scene.particle_start + self.data.qpos[self._particle_qpos].reshape(-1, 3)

    def particle_velocities(self) -> np.ndarray:
        return self.data.qvel[self._particle_dof].reshape(-1, 3)

    def cup_pose(self) -> tuple[np.ndarray, np.ndarray]:
        d = self.data
        return d.site_xmat[self._cup_site].reshape(3, 3).copy(), d.site_xpos[self._cup_site].copy()

    def cup_twist(self) -> np.ndarray:
        """[v; omega] of the cup origin in world axes [m/s, rad/s] (a copy)."""
        return self._step_twist().copy()

    def _step_twist(self) -> np.ndarray:
        """This step's cup twist, computed once per step: the signals (tilt rate) and
        ``sensors()`` share it. Not a copy: read, never keep."""
        if self._twist_step != self._steps:
            omega_v = self._twist_buffer
            mujoco.mj_objectVelocity(self.model, self.data, _SITE, self._cup_site, omega_v, 0)
            self._twist[:3], self._twist[3:] = omega_v[3:], omega_v[:3]
            self._twist_step = self._steps
        return self._twist

    def target_velocity(self) -> np.ndarray:
        """[m/s] the linear velocity of the target frame's origin in world axes (zero for a
        target fixed to the world): the rate a relative position to the target changes by
        when the cup stands still (a vision system tracking the turntable measures it).
        A view of a buffer the next call overwrites: copy it to keep it."""
        if not self._target_moves:
            return np.zeros(3)
        omega_v = self._target_twist  # MuJoCo's [omega; v], a buffer kept for the loop
        mujoco.mj_objectVelocity(self.model, self.data, _SITE, self._target_site, omega_v, 0)
        return omega_v[3:]  # a view: read it before the next call

    def target_pose(self) -> tuple[np.ndarray, np.ndarray]:
        d = self.data
        return (
            d.site_xmat[self._target_site].reshape(3, 3).copy(),
            d.site_xpos[self._target_site].copy(),
        )

    def cup_supported(self, pose: tuple[np.ndarray, np.ndarray] | None = None) -> bool:
        """True while the cup stands on a surface: its lowest point [m] is within
        ``SUPPORT_GAP_M`` above the table, or above the maker's top where it is over it.
        (Geometric, because the held cup hovers 1 mm above the table at the start.)
        ``pose``: the cup pose if already read this step."""
        rotation, origin = pose if pose is not None else self.cup_pose()
        axis = rotation[:, 2]
        sine = math.sqrt(max(0.0, 1.0 - axis[2] ** 2))
        bottom = origin[2] - self._cup_bottom_radius * sine
        top = origin[2] + self._cup_height * axis[2] - self._cup_lip_radius * sine
        lowest = min(bottom, top)
        spread = max(self._cup_bottom_radius, self._cup_lip_radius) * sine
        for height, centre, radius in self._surfaces:
            if radius is not None and math.dist(origin[:2], centre) > radius + spread:
                continue
            if lowest - height <= SUPPORT_GAP_M:
                return True
        return False

    def sensor(self, name: str) -> np.ndarray | None:
        if name not in self._sensor:
            return None
        adr, dim = self._sensor[name]
        return self.data.sensordata[adr : adr + dim].copy()

    def observe(self) -> PlantObservation:
        return PlantObservation(
            time_s=self.time_s,
            q=self.arm_q(),
            q_dot=self.arm_qdot(),
            cup_pose=self.cup_pose(),
            cup_twist=self.cup_twist(),
            target_pose=self.target_pose(),
            wrist_force=self.sensor("wrist-force"),
            wrist_torque=self.sensor("wrist-torque"),
            scale_force=self.sensor("scale-force"),
        )

    def counts(self) -> ParticleCounts:
        return self.classifier.counts()

    def in_target_ml(self) -> float:
        """Ground truth, for evaluation only: the liquid inside the target region now, at
        rest (poured) or still moving [ml]. A batter's frictional spheres can still move in the
        glass when an episode ends (on the scale, not yet at rest for the classifier), so
        after a pour this is what the glass holds; ``counts().poured`` counts the resting."""
        poured = np.flatnonzero(self.classifier.state == ParticleState.POURED)
        in_scene = int(np.count_nonzero(self._in_scene[poured]))  # not a glass served before
        return self.ml(in_scene + len(self._moving_in_target()))

    def _moving_in_target(self) -> np.ndarray:
        """The particles in flight inside the target region (indices)."""
        moving = np.flatnonzero(self.classifier.state == ParticleState.IN_FLIGHT)
        return moving[self.classifier.target.contains(self.particle_positions()[moving])]

    @property
    def steps(self) -> int:
        """Plant steps since the last reset."""
        return self._steps

    def sensors(self) -> Sensors:
        """What the robot senses this cycle (``Sensors``): joint state, the cup's pose and
        twist from the arm's kinematics, the wrist F/T and the scale with their noise models.
        Built once per step: calling it again before the next step returns the same record."""
        if self._sensors is not None and self._sensors.step == self._steps:
            return self._sensors
        d, k = self.data, self._steps
        q, qd, rot, pos, twist, ft, scale_at = self._fields_at
        q_view, qd_view, rot_view, pos_view, ft_view = self._views
        buf = np.empty(self._vector_size)
        buf[0] = d.time
        buf[1] = k
        buf[q] = q_view if q_view is not None else d.qpos[self._arm_qpos]
        buf[qd] = qd_view if qd_view is not None else d.qvel[self._arm_dof]
        buf[rot] = rot_view
        buf[pos] = pos_view
        buf[twist] = self._step_twist()
        if ft_view is not None:
            self.ft_sensor.read(k, ft_view, buf[ft])
        else:
            buf[ft] = math.nan
        scale = self.scale_sensor.reading_kg if self.scale_sensor is not None else None
        buf[scale_at] = math.nan if scale is None else scale
        buf.flags.writeable = False
        self._sensors = Sensors(
            float(d.time), k, buf[q], buf[qd], buf[rot].reshape(3, 3), buf[pos], buf[twist],
            buf[ft], scale,
        )  # fmt: skip
        return self._sensors

    def ground_truth(self) -> GroundTruth:
        """The liquid's bookkeeping this step (``GroundTruth``: particle counts, volumes,
        states), for evaluation and reports only. Built once per step."""
        if self._truth is not None and self._truth.step == self._steps:
            return self._truth
        states = self.classifier.state.copy()
        states.flags.writeable = False
        self._truth = GroundTruth(
            time_s=float(self.data.time),
            step=self._steps,
            counts=self._counts,  # this step's classification (see _signals)
            particle_ml=self.particle_volume_m3 * 1e6,
            states=states,
        )
        return self._truth

    def ml(self, particles: int) -> float:
        """Volume [ml] of a number of particles."""
        return particles * self.particle_volume_m3 * 1e6

    # -- stepping -------------------------------------------------------------------------------
    def _divergences(self) -> int:
        """How often MuJoCo found its state diverged (and reset it) in this data."""
        a, b, c = self._divergence_stats
        return a.number + b.number + c.number

    def step(self, q_dot: np.ndarray) -> None:
        """Command joint velocities [rad/s] for one step (dt = 1 ms) and advance."""
        d = self.data
        d.ctrl[self._actuators] = q_dot
        mujoco.mj_step(self.model, d)
        if self._divergences() != self._unstable:
            # MuJoCo met NaN/huge positions, velocities or accelerations and reset its
            # state to the model's start
            raise PlantUnstableError(
                f"the simulation became unstable after {self._steps * self.dt:.3f} s "
                "(MuJoCo reset its state); the episode cannot go on"
            )
        k = self._steps = self._steps + 1  # first: what is read from here on is step k's
        pose = self.cup_pose()  # read once per step: the classifier and the signals share it
        self._pour(pose)
        self.signals = self._signals(pose)
        self.events.update(self.time_s, self.signals)
        if self.ft_sensor.filtered:  # stateful sensor models see every step
            self.ft_sensor.advance(k, d.sensordata[self._ft_slice])
        if self.scale_sensor is not None:
            self.scale_sensor.advance(k, d.sensordata[self._scale_z])

    def _pour(self, pose: tuple[np.ndarray, np.ndarray]) -> None:
        """The liquid's step: what flows over the lip leaves as particles, the particles in
        flight are classified, those that fell back rejoin the cup's liquid."""
        self.reservoir.step(pose[0], pose[1], self._step_twist(), self.dt, self._release_if_room)
        classifier = self.classifier
        active = np.flatnonzero(classifier.state == ParticleState.IN_FLIGHT)
        if self._target_moves:
            self._follow_target()
        if len(active):
            positions = self.particle_positions()[active]
            velocities = self.particle_velocities()[active]
            back = classifier.update(active, positions, velocities, *pose)
            self._out_of_scene(back)
            self._parked.extend(int(i) for i in back)
            self.reservoir.absorb(len(back))
        self._set_liquid_mass()

    def _out_of_scene(self, particles: np.ndarray) -> None:
        """Back to their places in the pool under the table, awake, held against gravity,
        touching nothing."""
        if len(particles) == 0:
            return
        d, i = self.data, np.asarray(particles, dtype=int)
        lanes = 3 * i[:, None] + np.arange(3)  # each particle's x, y, z slide joints
        d.qpos[self._particle_qpos.start + lanes] = 0.0
        d.qvel[self._particle_dof.start + lanes] = 0.0
        d.qfrc_applied[self._particle_dof.start + 3 * i + 2] = self._particle_z_force
        self._collides(i, False)

    def fresh_glass(self) -> float:
        """Serve the next drink in a fresh glass (paper 004 serves each drink in its own):
        what is in the glass leaves the scene with it, counted poured (what rests there,
        and what still moves inside it: the last of the stream, a splash), and the scale
        weighs the empty glass again (its reading follows within ~0.3 s). Returns the
        volume taken away [ml]. Only in a scene with a scale."""
        if self.scale_sensor is None:
            raise ValueError(f"scene {self.scene.config.kind!r} has no glass on a scale")
        state = self.classifier.state
        state[self._moving_in_target()] = ParticleState.POURED  # carried away in the glass
        poured = np.flatnonzero(state == ParticleState.POURED)
        taken = poured[self._in_scene[poured]]
        self._out_of_scene(taken)
        self._in_scene[taken] = False
        mujoco.mj_forward(self.model, self.data)
        return self.ml(len(taken))

    def _follow_target(self) -> None:
        """The poured region and the motion of the body that carries a moving target, this
        step (liquid within that body's reach is at rest when it moves with it)."""
        d, body, twist = self.data, self._carrier, self._carrier_twist
        mujoco.mj_objectVelocity(self.model, d, _BODY, body, twist, 0)
        center, origin = d.site_xpos[self._target_site], d.xpos[body]
        self.classifier.move_target(
            (float(center[0]), float(center[1])),
            origin,
            twist[3:],
            twist[:3],
            ((float(origin[0]), float(origin[1])), self._carrier_reach),
        )

    def _release_if_room(self, position: np.ndarray, velocity: np.ndarray) -> bool:
        """Release a particle at ``position`` [m] unless liquid already stands there: a
        particle at rest (a pile at the lip) within a diameter, or any within 0.8 of one (the
        stream's own particles may touch by as much as a stiff contact presses, ~2 mm: they
        move apart). Whether it was released."""
        out = np.flatnonzero(self.classifier.state != ParticleState.IN_CUP)
        if len(out):
            gap = self.particle_positions()[out] - position
            distance2 = np.einsum("ij,ij->i", gap, gap)
            near = distance2 < self._min_gap2
            if near.any():
                close = distance2 < 0.64 * self._min_gap2
                speed = self.particle_velocities()[out[near]]
                slow = np.einsum("ij,ij->i", speed, speed) < _STREAM_SPEED2
                if close.any() or slow.any():
                    return False
        self._release(position, velocity)
        return True

    def release_particles(
        self, positions: np.ndarray, velocities: np.ndarray | None = None
    ) -> None:
        """Take len(positions) particles' worth of liquid out of the cup and put them at
        ``positions`` (k, 3) world [m] with ``velocities`` (k, 3) [m/s] (default at rest):
        a scripted transfer, e.g. to weigh a known amount in the glass."""
        positions = np.atleast_2d(np.asarray(positions, dtype=float))
        if len(positions) > self.reservoir.in_cup:
            raise ValueError(
                f"{len(positions)} particles asked for, {self.reservoir.in_cup} in the cup"
            )
        speeds = np.zeros_like(positions) if velocities is None else np.atleast_2d(velocities)
        for position, velocity in zip(positions, speeds, strict=True):
            self.reservoir.in_cup -= 1
            self._release(position, velocity)
        self._set_liquid_mass()

    def _release(self, position: np.ndarray, velocity: np.ndarray) -> None:
        """A parked particle wakes at ``position`` with ``velocity`` (world), in flight."""
        d, i = self.data, self._parked.pop()
        qpos = self._particle_qpos.start + 3 * i
        qvel = self._particle_dof.start + 3 * i
        d.qpos[qpos : qpos + 3] = position - self.scene.particle_start[i]
        d.qvel[qvel : qvel + 3] = velocity
        if not np.any(velocity):  # MuJoCo wakes a sleeping tree that moves: 1 um/s down
            d.qvel[qvel + 2] = -1e-6
        d.qfrc_applied[qvel + 2] = 0.0
        self._collides(i, True)
        self.classifier.emit(i)

    def _collides(self, particles: np.ndarray | int, on: bool) -> None:
        """Switch particles' contacts on (in flight) or off (parked): geom and body masks,
        which the broadphase reads."""
        m, bit = self.model, 1 if on else 0
        g, b = self._particle_geom[particles], self._particle_body[particles]
        m.geom_contype[g] = m.geom_conaffinity[g] = bit
        m.body_contype[b] = m.body_conaffinity[b] = bit

    def _set_liquid_mass(self) -> None:
        """The liquid body carries the reservoir's mass at its centre (an upright slug's
        inertia), and every body above it the subtree mass that goes with it."""
        m, b = self.model, self._liquid_body
        mass = max(self.reservoir.mass_kg, 1e-9)
        m.body_subtreemass[self._liquid_chain] += mass - m.body_mass[b]
        m.body_mass[b] = mass
        m.body_ipos[b] = self.reservoir.com_local()
        r2 = self._cup_radius2
        length = self.reservoir.volume_m3 / (math.pi * r2)
        side = mass * (3 * r2 + length * length) / 12.0
        m.body_inertia[b] = (max(side, 1e-12), max(side, 1e-12), max(0.5 * mass * r2, 1e-12))

    def tilt_rate(self, rotation: np.ndarray | None = None) -> float:
        """How fast the cup tilts [rad/s]: its angular speed about horizontal-ish axes, i.e.
        without the spin about its own (symmetry) axis, which pours nothing."""
        omega = self._step_twist()[3:]
        if rotation is None:
            rotation = self.data.site_xmat[self._cup_site].reshape(3, 3)
        axis = rotation[:, 2]
        return float(np.linalg.norm(omega - (omega @ axis) * axis))

    def _signals(self, pose: tuple[np.ndarray, np.ndarray] | None = None) -> StepSignals:
        pose = pose if pose is not None else self.cup_pose()
        counts = self._counts = self.classifier.counts()  # ground_truth() reuses it
        return StepSignals(
            cup_supported=self.cup_supported(pose),
            cup_angular_speed=self.tilt_rate(pose[0]),
            in_cup=counts.in_cup,
            landed=counts.landed,
        )


_SITE = mujoco.mjtObj.mjOBJ_SITE
_BODY = mujoco.mjtObj.mjOBJ_BODY
_STREAM_SPEED2 = 0.03**2  # [m^2/s^2] slower: liquid standing (the classifier's rest speed)


def _as_slice(indices: list[int]) -> slice | np.ndarray:
    """Consecutive indices as a slice (a view, no gather), else an index array."""
    if indices == list(range(indices[0], indices[0] + len(indices))):
        return slice(indices[0], indices[0] + len(indices))
    return np.asarray(indices)


def _has(model: mujoco.MjModel, kind: mujoco.mjtObj, name: str) -> bool:
    return mujoco.mj_name2id(model, kind, name) >= 0
