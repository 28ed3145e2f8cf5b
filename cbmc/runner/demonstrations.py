"""Generate demonstrations with the naive demonstrators (robots.demonstrator) in the plant.

The demonstrator says where it wants the cup each cycle; a tracking phase controller (cbmc's
core: the cup's bottom position and axis held within a few millimetres of the targets, hard
velocity limits) turns that into joint velocities. The protocol follows paper 002 Sec. IV-A:
six fill conditions, six blocks of five repetitions per participant in a Latin-square order
of conditions, random reachable cup positions, and one repeat of every demonstration the
demonstrator believes failed. (The practice block is not simulated: these demonstrators do
not learn.) Runner layer: brings cbmc and robots together.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cbmc.constraints import TaskConstraint, VelocityLimits
from cbmc.controller import ControllerStatus, Observation, PhaseController
from cbmc.kinematics import Pose
from cbmc.robots.arm import load_arm
from cbmc.robots.demonstrator import PARTICIPANTS, NaiveDemonstrator, Perception
from cbmc.robots.level_surface import LevelSurface
from cbmc.robots.plant import PouringPlant
from cbmc.robots.recording import EpisodeRecorder, EpisodeStore
from cbmc.robots.scene import SceneConfig, attach_cup, build_scene, random_cup_xy
from cbmc.runner.episode import episode_context, plant_outcome
from cbmc.runner.loop import run_loop
from cbmc.tasks import AxisComponent, PointFeature, RelativePosition

FILLS = (0.20, 0.36, 0.52, 0.68, 0.84, 1.00)
TRACKING_HALF_WIDTH = np.array([0.002, 0.002, 0.002, 0.003, 0.003, 0.003])
"""How closely the arm follows a teleoperator's target: position [m], axis rows [m]."""
BLOCKS, REPETITIONS = 6, 5


@dataclass(frozen=True)
class TrialSpec:
    participant: int
    block: int
    repetition: int
    condition: int  # index into FILLS
    seed: int

    @property
    def name(self) -> str:
        return f"p{self.participant + 1}_b{self.block + 1}_r{self.repetition + 1}"


def protocol(participants: int, seed: int = 0) -> list[TrialSpec]:
    """Every first attempt: block b of participant p uses condition (p + b) mod 6."""
    specs = []
    for p in range(participants):
        for b in range(BLOCKS):
            for r in range(REPETITIONS):
                specs.append(
                    TrialSpec(p, b, r, (p + b) % len(FILLS), seed * 100_000 + p * 1000 + b * 10 + r)
                )
    return specs


def tracking_controller(arm: Any, cup_height_m: float) -> PhaseController:
    """Cup bottom position (3 rows) and cup axis (3 rows of e3 = C_T - C_B) near targets."""
    bottom, top = PointFeature("cup"), PointFeature("cup", (0.0, 0.0, cup_height_m))
    axis = RelativePosition(top, bottom)
    rows = [AxisComponent(bottom, a) for a in "xyz"] + [AxisComponent(axis, a) for a in "xyz"]
    constraints = [TaskConstraint(row, -1.0, 1.0, gain=4.0) for row in rows]
    limits = VelocityLimits("cup", (-0.6, 0.6), (-3.0, 3.0))
    return PhaseController(arm, constraints, limits, solver="daqp", name="teleoperation")


class TrackingCommander:
    """A teleoperator on the one loop: each cycle ``target()`` gives where the cup should be
    (its bottom position [m] and axis), the tracking controller's rows are bounded around it
    and their command returned. Done from the cycle after the teleoperator says so."""

    def __init__(
        self,
        controller: PhaseController,
        perceive: Callable[[], Any],
        person: Any,
        config: SceneConfig,
    ) -> None:
        self.controller, self.perceive, self.person = controller, perceive, person
        self.height = config.cup.height
        self.done = False
        self.bounds = None  # no motion-frame phase for monitors or learners

    def step(
        self, observation: Observation, twist: np.ndarray, events: frozenset[str] = frozenset()
    ) -> tuple[np.ndarray, ControllerStatus]:
        if self.person.done:
            self.done = True
            return np.zeros(self.controller.model.nv), ControllerStatus.OK
        position, axis = self.person.target(self.perceive())
        goal = np.concatenate([position, self.height * axis])
        self.controller.set_row_bounds(goal - TRACKING_HALF_WIDTH, goal + TRACKING_HALF_WIDTH)
        return self.controller.compute(observation)


def _perception(plant: PouringPlant) -> Perception:
    """What a demonstrator perceives: the time, the cup's position, how much liquid has left
    the cup (a person sees it) and whether the cup stands on a surface."""
    counts = plant.counts()
    return Perception(
        plant.time_s, plant.cup_pose()[1], counts.total - counts.in_cup, plant.signals.cup_supported
    )


def run_trial(spec: TrialSpec, attempt: int = 0, max_time_s: float = 40.0) -> dict[str, Any]:
    """One demonstration; returns the recorded data, its context and the outcome."""
    rng = np.random.default_rng([spec.seed, attempt])
    config = SceneConfig(
        fill=FILLS[spec.condition], cup_xy=random_cup_xy(rng), seed=spec.seed + attempt
    )
    arm = attach_cup(load_arm("panda"))
    plant = PouringPlant(build_scene(config, arm=arm))
    controller = tracking_controller(arm, config.cup.height)
    _, start = plant.cup_pose()
    maker = plant.target_pose()[1]
    onset = LevelSurface.of(config.cup.profile()).onset_deg(plant.reservoir.volume_m3)
    person = NaiveDemonstrator(
        PARTICIPANTS[spec.participant],
        start,
        maker,
        plant.particle_volume_m3 * 1e6,
        rng,
        plant.dt,
        onset_rad=math.radians(onset),
    )
    frames = {plant.scene.target_name: Pose(*plant.target_pose())}
    recorder = EpisodeRecorder(particle_rate_hz=20.0)
    commander = TrackingCommander(controller, lambda: _perception(plant), person, config)
    run_loop(plant, commander, frames, max_time_s, settle_s=0.5, recorder=recorder)
    counts = plant.counts()
    particle_ml = plant.particle_volume_m3 * 1e6
    outcome = plant_outcome(plant, person.done)
    attrs = episode_context(
        config,
        particle_ml,
        maker,
        outcome,
        participant=PARTICIPANTS[spec.participant].name,
        condition=f"fill-{FILLS[spec.condition]:.2f}",
        block=spec.block + 1,
        repetition=spec.repetition + 1,
        attempt=attempt,
    )
    return {
        "name": spec.name + (f"_repeat{attempt}" if attempt else ""),
        "data": recorder.data(plant.events.intervals()),
        "attrs": attrs,
        "believes_failed": person.believes_failed(counts.spilled > 0),
        "outcome": outcome,
    }


def run_spec(spec: TrialSpec) -> list[dict[str, Any]]:
    """A trial and, if the demonstrator believes it failed, one repeat."""
    first = run_trial(spec)
    if not first["believes_failed"]:
        return [first]
    return [first, run_trial(spec, attempt=1)]


def generate(
    out: str | Path, participants: int = 6, seed: int = 0, workers: int = 1, progress: bool = True
) -> Iterator[str]:
    """Run the protocol, appending each finished demonstration to the store at ``out``;
    demonstrations already in the store are skipped (a killed run resumes)."""
    store = EpisodeStore(out, attrs={"format": "cbmc-episodes-1", "kind": "demonstrations"})
    done = {name.split("_repeat")[0] for name in store.episodes()}
    todo = [spec for spec in protocol(participants, seed) if spec.name not in done]
    start, finished = time.perf_counter(), 0
    with ProcessPoolExecutor(max_workers=workers) as pool:
        futures = [pool.submit(run_spec, spec) for spec in todo]
        for future in as_completed(futures):
            for episode in future.result():
                store.write_episode(episode["name"], episode["data"], episode["attrs"])
                yield episode["name"]
            finished += 1
            if progress:
                elapsed = time.perf_counter() - start
                eta = elapsed / finished * (len(todo) - finished)
                print(
                    f"\r[{finished}/{len(todo)}] demonstrations, {elapsed:.0f} s, "
                    f"~{eta:.0f} s left",
                    end="",
                    file=sys.stderr,
                    flush=True,
                )
    if progress:
        print(file=sys.stderr)
