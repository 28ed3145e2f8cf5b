"""Generate demonstrations with the naive demonstrators (robots.demonstrator) in the plant.

The demonstrator says where it wants the cup each cycle; a tracking phase controller (cbmc's
core: the cup's bottom position and axis held within a few millimetres of the targets, hard
velocity limits) turns that into joint velocities. Two protocols:

- ``paper002`` (``protocol``) follows paper 002 Sec. IV-A: six fill conditions, six blocks of
  five repetitions per participant in a Latin-square order of conditions, random reachable
  cup positions, and one repeat of every demonstration the demonstrator believes failed.
  (The practice block is not simulated: these demonstrators do not learn.)
- ``glass`` (``glass_protocol``): water into the glass on the scale from every training
  container, as papers 000 and 004 record it: per container every pairing of four initial
  fills with seven desired volumes (a share of the initial volume: paper 000's v_initial and
  v_desired), and paper 004's four 100 ml drinks in a row from the two largest containers at
  nine fills. No repeats: every pour is kept as it went.

Runner layer: brings cbmc and robots together.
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
from cbmc.robots.containers import CONTAINERS, DEFAULT_CONTAINER, container
from cbmc.robots.demonstrator import PARTICIPANTS, NaiveDemonstrator, Perception, Step
from cbmc.robots.level_surface import LevelSurface
from cbmc.robots.plant import PouringPlant
from cbmc.robots.pouring_task import TARGET_ML
from cbmc.robots.recording import EpisodeRecorder, EpisodeStore
from cbmc.robots.scene import SceneConfig, attach_cup, build_scene, random_cup_xy
from cbmc.runner.episode import episode_context, plant_outcome
from cbmc.runner.loop import run_loop
from cbmc.tasks import AxisComponent, PointFeature, RelativePosition

FILLS = (0.20, 0.36, 0.52, 0.68, 0.84, 1.00)
TRACKING_HALF_WIDTH = np.array([0.002, 0.002, 0.002, 0.003, 0.003, 0.003])
"""How closely the arm follows a teleoperator's target: position [m], axis rows [m]."""
BLOCKS, REPETITIONS = 6, 5
GLASS_FILLS = (0.4, 0.55, 0.7, 0.85)
"""The glass protocol's initial fills of each container (paper 000's v_initial)."""
GLASS_SHARES = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7)
"""Its desired volumes, as shares of the initial volume (paper 000's v_desired)."""
MIN_DESIRED_ML = 10.0
"""No desired volume under this [ml] (the espresso cup's smallest shares)."""
DRINKS_ML = (100.0, 100.0, 100.0, 100.0)
"""Paper 004's four drinks in a row [ml]."""
DRINK_SEQUENCES = (
    ("paper002-cup", (0.55, 0.65, 0.75, 0.85, 0.9)),
    ("beaker", (0.6, 0.7, 0.8, 0.9)),
)
"""The containers (the two that hold four drinks with room to spare) and their fills."""
PROTOCOLS = ("paper002", "glass", "drinks")
LOWER_OVER_M = {"glass": 0.03}
"""How much lower than over the maker the demonstrators hold the cup over a target [m]:
water poured into a glass from close to its rim splashes out of it less."""
AIM_LIP = frozenset({"glass"})
"""Targets over which the demonstrators aim the cup's lip (a glass is small: where the bottom
is held by habit, the lip of a tall or wide cup misses it)."""


SWAP_AFTER_S = 0.2
"""A fresh glass is served this long into the pause between drinks [s]: the last of the
stream has landed in the old one, and the scale has the rest of the pause (0.8 s, of which
the next pour's 0.5 s lead) to read the new one."""


@dataclass(frozen=True)
class Trial:
    """One demonstration to run: who pours how much from which container in which scene."""

    name: str
    participant: int  # index into PARTICIPANTS
    fill: float
    seed: int
    kind: str = "pancake"
    container: str = DEFAULT_CONTAINER
    goals_ml: tuple[float, ...] = (TARGET_ML,)
    attrs: tuple[tuple[str, Any], ...] = ()  # recorded with the episode
    repeat: bool = True  # one repeat when the demonstrator believes it failed
    fresh_glass: bool = False  # each drink in a fresh glass, served in the pause before it


@dataclass(frozen=True)
class TrialSpec:
    """A first attempt of paper 002's protocol."""

    participant: int
    block: int
    repetition: int
    condition: int  # index into FILLS
    seed: int

    @property
    def name(self) -> str:
        return f"p{self.participant + 1}_b{self.block + 1}_r{self.repetition + 1}"

    def trial(self) -> Trial:
        attrs = (
            ("condition", f"fill-{FILLS[self.condition]:.2f}"),
            ("block", self.block + 1),
            ("repetition", self.repetition + 1),
        )
        return Trial(self.name, self.participant, FILLS[self.condition], self.seed, attrs=attrs)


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


def glass_protocol(seed: int = 0) -> list[Trial]:
    """The glass protocol (module docstring): 9 x 28 single pours and 9 x 4 drinks."""

    def glass_trial(
        name: str, who: int, fill: float, offset: int, cup: str, goals: tuple[float, ...]
    ) -> Trial:
        style = "paper004" if len(goals) > 1 else "paper000"
        return Trial(
            name,
            who % len(PARTICIPANTS),
            fill,
            seed * 100_000 + offset,
            kind="glass",
            container=cup,
            goals_ml=goals,
            attrs=(("style", style),),
            repeat=False,
        )

    trials = []
    training = [c for c in CONTAINERS.values() if c.group == "training"]
    for i, cup in enumerate(training):
        k = 0
        for fill in GLASS_FILLS:
            v_initial = fill * cup.capacity_m3 * 1e6
            for share in GLASS_SHARES:
                desired = max(MIN_DESIRED_ML, round(share * v_initial, 1))
                name = f"{cup.name}_f{fill:.2f}_v{desired:.0f}"
                trials.append(
                    glass_trial(name, i + k, fill, 50_000 + i * 1000 + k, cup.name, (desired,))
                )
                k += 1
    for j, (name, fills) in enumerate(DRINK_SEQUENCES):
        for k, fill in enumerate(fills):
            label = f"{name}_f{fill:.2f}_drinks"
            trials.append(glass_trial(label, j + k, fill, 90_000 + j * 1000 + k, name, DRINKS_ML))
    return trials


def drinks_protocol(seed: int = 0) -> list[Trial]:
    """Paper 004's protocol as the paper serves it: the four-drink sequences of
    ``DRINK_SEQUENCES``, each drink in a fresh glass (``Trial.fresh_glass``), each sequence
    by two participants (the glass protocol's one, and the next)."""
    trials = []
    for j, (name, fills) in enumerate(DRINK_SEQUENCES):
        for k, fill in enumerate(fills):
            for turn in range(2):
                who = (j + k + turn) % len(PARTICIPANTS)
                trials.append(
                    Trial(
                        f"{name}_f{fill:.2f}_p{who + 1}_fresh",
                        who,
                        fill,
                        seed * 100_000 + 95_000 + j * 1000 + k * 10 + turn,
                        kind="glass",
                        container=name,
                        goals_ml=DRINKS_ML,
                        attrs=(("style", "paper004"),),
                        repeat=False,
                        fresh_glass=True,
                    )
                )
    return trials


def axis_lever_m() -> float:
    """The length of the axis rows of the tracking controller [m]: paper 002's cup height
    for every container, so that an angle costs the same whatever the cup (with the cup's
    own height a small cup's axis gave way to its position while it was lifted)."""
    return container(DEFAULT_CONTAINER).height_m


def tracking_controller(arm: Any, lever_m: float | None = None) -> PhaseController:
    """Cup bottom position (3 rows) and cup axis (3 rows of a point ``lever_m`` up the axis
    less the bottom, e3 = C_T - C_B for paper 002's cup) near targets."""
    lever_m = axis_lever_m() if lever_m is None else lever_m
    bottom, top = PointFeature("cup"), PointFeature("cup", (0.0, 0.0, lever_m))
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
        on_pause: Callable[[], Any] | None = None,
    ) -> None:
        """``on_pause()`` is called ``SWAP_AFTER_S`` into each pause between drinks."""
        self.controller, self.perceive, self.person = controller, perceive, person
        self.on_pause = on_pause
        self._pause_since: float | None = None  # when the current pause began [s]
        self.height = axis_lever_m()
        self.done = False
        self.bounds = None  # no motion-frame phase for monitors or learners

    def step(
        self, observation: Observation, twist: np.ndarray, events: frozenset[str] = frozenset()
    ) -> tuple[np.ndarray, ControllerStatus]:
        if self.person.done:
            self.done = True
            return np.zeros(self.controller.model.nv), ControllerStatus.OK
        perception = self.perceive()
        position, axis = self.person.target(perception)
        if self.on_pause is not None:
            if getattr(self.person, "step", None) is not Step.PAUSE:  # a keyboard has none
                self._pause_since = None
            elif self._pause_since is None:
                self._pause_since = perception.time_s
            elif perception.time_s - self._pause_since >= SWAP_AFTER_S:
                self.on_pause()
                self._pause_since = math.inf  # once per pause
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


def run_trial(
    spec: TrialSpec | Trial, attempt: int = 0, max_time_s: float | None = None
) -> dict[str, Any]:
    """One demonstration; returns the recorded data, its context and the outcome.
    ``max_time_s``: 40 s per drink unless given."""
    trial = spec.trial() if isinstance(spec, TrialSpec) else spec
    rng = np.random.default_rng([trial.seed, attempt])
    config = SceneConfig(
        kind=trial.kind,
        fill=trial.fill,
        container=trial.container,
        cup_xy=random_cup_xy(rng),
        seed=trial.seed + attempt,
    )
    cup = config.cup
    arm = attach_cup(load_arm("panda"), cup)
    plant = PouringPlant(build_scene(config, arm=arm))
    controller = tracking_controller(arm)
    _, start = plant.cup_pose()
    target = plant.target_pose()[1]
    surface = LevelSurface.of(cup.profile())
    volume_ml = plant.reservoir.volume_m3 * 1e6

    def onset_rad(left_ml: float) -> float:  # what they judge from the fill they see
        return math.radians(surface.onset_deg(max(volume_ml - left_ml, 1.0) * 1e-6))

    person = NaiveDemonstrator(
        PARTICIPANTS[trial.participant],
        start,
        target,
        plant.particle_volume_m3 * 1e6,
        rng,
        plant.dt,
        onset_rad=onset_rad,
        goals_ml=trial.goals_ml,
        further_m=cup.height_m - container(DEFAULT_CONTAINER).height_m,
        target_radius_m=config.scene_kind.region(config).radius,
        lower_m=LOWER_OVER_M.get(trial.kind, 0.0),
        lip_m=(cup.height_m, cup.lip_radius_m + cup.wall_m) if trial.kind in AIM_LIP else None,
    )
    frames = {plant.scene.target_name: Pose(*plant.target_pose())}
    recorder = EpisodeRecorder(particle_rate_hz=20.0)
    swaps: list[float] = []  # when a fresh glass was served [s]

    def serve() -> None:
        plant.fresh_glass()
        swaps.append(plant.time_s)

    commander = TrackingCommander(
        controller,
        lambda: _perception(plant),
        person,
        config,
        on_pause=serve if trial.fresh_glass else None,
    )
    limit = max_time_s if max_time_s is not None else 40.0 * len(trial.goals_ml)
    run_loop(plant, commander, frames, limit, settle_s=0.5, recorder=recorder)
    counts = plant.counts()
    particle_ml = plant.particle_volume_m3 * 1e6
    outcome = plant_outcome(plant, person.done)
    attrs = episode_context(
        config,
        particle_ml,
        target,
        outcome,
        participant=PARTICIPANTS[trial.participant].name,
        attempt=attempt,
        goals_ml=list(trial.goals_ml),
        drink_starts_s=list(person.drink_starts_s),
        fresh_glass_s=swaps,
        **dict(trial.attrs),
    )
    return {
        "name": trial.name + (f"_repeat{attempt}" if attempt else ""),
        "data": recorder.data(plant.events.intervals()),
        "attrs": attrs,
        "believes_failed": person.believes_failed(counts.spilled > 0),
        "outcome": outcome,
    }


def run_spec(spec: TrialSpec | Trial) -> list[dict[str, Any]]:
    """A trial and, if the demonstrator believes it failed (and the trial allows), one repeat."""
    trial = spec.trial() if isinstance(spec, TrialSpec) else spec
    first = run_trial(trial)
    if not (first["believes_failed"] and trial.repeat):
        return [first]
    return [first, run_trial(trial, attempt=1)]


def generate(
    out: str | Path,
    participants: int = 6,
    seed: int = 0,
    workers: int = 1,
    progress: bool = True,
    protocol_name: str = "paper002",
) -> Iterator[str]:
    """Run the protocol (``PROTOCOLS``; ``participants`` counts for paper002 only),
    appending each finished demonstration to the store at ``out``; demonstrations already in
    the store are skipped (a killed run resumes)."""
    if protocol_name not in PROTOCOLS:
        raise ValueError(f"protocol {protocol_name!r}: use one of {', '.join(PROTOCOLS)}")
    store = EpisodeStore(
        out,
        attrs={"format": "cbmc-episodes-1", "kind": "demonstrations", "protocol": protocol_name},
    )
    done = {name.split("_repeat")[0] for name in store.episodes()}
    trials = {
        "paper002": lambda: [spec.trial() for spec in protocol(participants, seed)],
        "glass": lambda: glass_protocol(seed),
        "drinks": lambda: drinks_protocol(seed),
    }[protocol_name]()
    todo = [trial for trial in trials if trial.name not in done]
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
