"""Paper 003's task: pour an amount onto the pancake maker riding the turntable, within the
window while it is in reach, without spilling.

A task is paper 003's configuration (p, v, f): the amount to pour p [ml], the table's speed v
[rad/s] and the volume in the container f [ml] (held here as the fill of paper 002's cup).
The robot pours a tilt profile (``cbmc.learners.tilt_profile``: alpha, omega, t_p,
alpha_f) with ``motionframes/pour-turntable.yaml``:

- the maker enters the arm's reach when the episode starts and leaves it after the table has
  turned ``REACH_SECTOR_RAD``: ``ReachWindow`` fires ``out-of-reach`` then, which ends the
  pour phase (the cup is tilted back upright, the pour cut short). The cup always starts at
  ``CUP_XY``, so the carry takes the same time in every episode;
- the outcome (``PourOutcome``) comes from the particles (evaluation): success (paper 003
  Sec. 3) when the amount on the maker is within p +- ``TOLERANCE_ML`` and no more than
  ``SPILL_TOLERANCE_ML`` was spilled (a few stray particles of splash); otherwise the
  penalty score is the amount outside the tolerance band, signed (over-pour +, under-pour
  -), a spill counting as too much (+ what was spilled);
- what the robot senses of its own pour (``sensed_penalty_ml``): the volume that left the cup
  from the wrist force-torque sensor (``cbmc.runner.monitors.PouringMonitor``'s weight rule,
  read once the cup is upright and still) against p, and whether the window cut the pour.
  It cannot see a spill. This is what a retry is decided on (``cbmc.runner.svm_trials``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

from cbmc.learners.tilt_profile import BACK_RAD_S, PARAMETERS, TiltProfile, TiltProfileSkill
from cbmc.motion_frame import PhaseBounds
from cbmc.robots.containers import DEFAULT_CONTAINER
from cbmc.robots.scene import SceneConfig

REACH_SECTOR_RAD = math.radians(120.0)
"""How far the table turns while the maker is in the arm's reach [rad]."""
TOLERANCE_ML = 15.0
"""Paper 003's epsilon: a pour within p +- this succeeds [ml]."""
SPILL_TOLERANCE_ML = 3.0
"""What may land beside the maker and still count as no spill [ml] (4 particles of batter)."""
CUP_XY = (0.45, -0.2)
"""Where the cup stands at the start of every turntable episode [m]."""
OUT_OF_REACH = "out-of-reach"
POUR_PHASE = "pour"
CONTEXT = ("p_ml", "v_rad_s", "f_ml")
"""Paper 003's task configuration (p, v, f), the first columns of a state."""
STATE = (*CONTEXT, *PARAMETERS)
"""Paper 003's state (p, v, f, alpha, omega, t_p, alpha_f)."""


def default_frame() -> Path:
    from cbmc import motionframes

    return Path(str(motionframes.directory() / "pour-turntable.yaml"))


@dataclass(frozen=True)
class TurntableTask:
    """One task: p [ml], v [rad/s], the fill of ``container`` (fraction), the scene seed."""

    p_ml: float
    v_rad_s: float
    fill: float
    seed: int = 0
    container: str = DEFAULT_CONTAINER

    def __post_init__(self) -> None:
        if not (self.p_ml > 0.0 and self.v_rad_s > 0.0 and 0.0 < self.fill <= 1.0):
            raise ValueError(
                f"a turntable task needs p > 0, v > 0 and a fill in (0, 1], got "
                f"p {self.p_ml}, v {self.v_rad_s}, fill {self.fill}"
            )

    def config(self) -> SceneConfig:
        return SceneConfig(
            kind="turntable",
            fill=self.fill,
            container=self.container,
            cup_xy=CUP_XY,
            turntable_speed=self.v_rad_s,
            seed=self.seed,
        )

    @property
    def f_ml(self) -> float:
        """The volume in the container at the start [ml] (paper 003's f)."""
        return self.config().cup.capacity_m3 * 1e6 * self.fill

    @property
    def window_s(self) -> float:
        """How long the maker stays in reach from the episode's start [s]."""
        return REACH_SECTOR_RAD / self.v_rad_s

    def context(self) -> list[float]:
        """(p, v, f) as the first columns of a state."""
        return [self.p_ml, self.v_rad_s, self.f_ml]

    def attempt(self, k: int) -> TurntableTask:
        """The task's try ``k`` (0 the first): the same task in a fresh scene (the cup
        refilled, its own seed)."""
        return replace(self, seed=self.seed * 10 + k)


class ReachWindow:
    """A monitor: fires ``out-of-reach`` from ``window_s`` on (the turntable's encoder says
    where the maker is; the robot knows the sector it can reach)."""

    def __init__(self, window_s: float) -> None:
        self.window_s = window_s
        self.closed_at_s: float | None = None

    def __call__(self, sensors: Any, bounds: PhaseBounds | None) -> frozenset[str]:
        if sensors.time_s < self.window_s:
            return frozenset()
        if self.closed_at_s is None:
            self.closed_at_s = float(sensors.time_s)
        return frozenset({OUT_OF_REACH})


class OutflowGauge:
    """A monitor that fires nothing: the volume out of the cup [ml] by the wrist F/T, the
    weight rule of ``cbmc.runner.monitors.PouringMonitor`` (its mass averaged over 0.1 s),
    as of the last cycle of the episode (the back-off's still wait, the cup upright)."""

    def __init__(self, plant: Any) -> None:
        from cbmc.runner.monitors import PouringMonitor

        self._weight = PouringMonitor(
            math.inf,
            phase="",  # it corrects no phase
            density_kg_m3=plant.liquid_density_kg_m3,
            gravity_m_s2=plant.gravity_m_s2,
        )
        self.out_ml = 0.0

    def __call__(self, sensors: Any, bounds: PhaseBounds | None) -> frozenset[str]:
        self.out_ml = float(self._weight.out_ml(sensors))
        return frozenset()


def score(p_ml: float, poured_ml: float, spilled_ml: float) -> tuple[bool, float]:
    """(success, signed penalty [ml]) of a pour of ``poured_ml`` onto the target for a goal
    ``p_ml`` with ``spilled_ml`` beside it (see the module)."""
    spill = spilled_ml > SPILL_TOLERANCE_ML
    over = max(0.0, poured_ml - (p_ml + TOLERANCE_ML))
    under = min(0.0, poured_ml - (p_ml - TOLERANCE_ML))
    success = not spill and over == 0.0 and under == 0.0
    penalty = over + under + (spilled_ml if spill else 0.0)
    return success, penalty


@dataclass(frozen=True)
class PourOutcome:
    """One turntable pour: what landed (particles), what the robot sensed, how it ended."""

    poured_ml: float
    spilled_ml: float
    sensed_out_ml: float  # the volume out of the cup from the wrist F/T [ml]
    cut_short: bool  # the window closed before the profile reached its tilt-back
    pour_ended_by: str  # how the pour phase ended (converged, event, timeout)
    pour_start_s: float  # when the pour phase began (the carry's end) [s]
    window_s: float  # how long the maker was in reach [s]
    failed_cycles: int
    finished: bool
    task_time_s: float
    wall_time_s: float
    success: bool
    penalty_ml: float

    def sensed_penalty_ml(self, p_ml: float) -> float:
        """The penalty the robot infers from its sensors (it sees no spill); 0 is a success.
        A pour the window cut short that still reads within the band counts as 1 ml short
        (the robot knows the profile did not run to its end)."""
        _, penalty = score(p_ml, self.sensed_out_ml, 0.0)
        return -1.0 if self.cut_short and penalty == 0.0 else penalty

    def pour_time_left_s(self, profile: TiltProfile, margin_s: float = 0.3) -> float:
        """The longest t_p that ends this profile's pour inside the window, as the robot
        can tell it from this try: the window less the carry it measured, the tilt to
        alpha, the tilt back and ``margin_s`` (the phase's still wait) [s]."""
        tilt_s = profile.alpha_rad / profile.omega_rad_s
        back_s = profile.final_tilt_rad / BACK_RAD_S
        return self.window_s - self.pour_start_s - tilt_s - back_s - margin_s

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def run_turntable_pour(
    frame: Any,
    task: TurntableTask,
    profile: TiltProfile | None,
    max_time_s: float = 40.0,
    plan: Callable[[float], TiltProfile] | None = None,
) -> PourOutcome:
    """Pour ``profile`` in ``task`` with the bound turntable ``frame`` (one MuJoCo episode).
    With ``plan`` the profile is chosen when the pour begins: ``plan`` gets the time left
    before the window closes then [s] (the table's encoder tells the robot) and returns it."""
    from cbmc.runner.drinks import learner_context
    from cbmc.runner.episode import run_episode

    if (profile is None) == (plan is None):
        raise ValueError("run_turntable_pour needs a profile or a plan, not both")
    config = task.config()
    at_pour = None if plan is None else (lambda now_s: plan(task.window_s - now_s))
    skill = TiltProfileSkill(profile, lip_short_m=0.0, plan=at_pour)
    skill.reset({**learner_context(config), "v_desired_ml": task.p_ml})
    window = ReachWindow(task.window_s)
    made: dict[str, OutflowGauge] = {}

    def monitors(plant: Any) -> list[Any]:
        made["gauge"] = OutflowGauge(plant)
        return [window, made["gauge"]]

    result = run_episode(frame, config, max_time_s=max_time_s, monitors=monitors, learners=[skill])
    sensed = made["gauge"].out_ml
    pour = next((r for r in result.timeline if r.name == POUR_PHASE), None)
    ended = pour.ended_by.value if pour is not None and pour.ended_by else "did not end"
    ml = result.particle_ml
    poured, spilled = result.particles.poured * ml, result.particles.spilled * ml
    success, penalty = score(task.p_ml, poured, spilled)
    cut = window.closed_at_s is not None and not skill.poured_through
    failed = result.failed_cycles
    if failed or not result.finished:
        success = False
    return PourOutcome(
        poured_ml=round(poured, 3),
        spilled_ml=round(spilled, 3),
        sensed_out_ml=round(sensed, 3),
        cut_short=cut,
        pour_ended_by=ended,
        pour_start_s=round(pour.start_s, 3) if pour is not None else math.nan,
        window_s=round(task.window_s, 3),
        failed_cycles=failed,
        finished=result.finished,
        task_time_s=round(result.task_time_s, 3),
        wall_time_s=round(result.wall_time_s, 2),
        success=success,
        penalty_ml=round(penalty, 3),
    )
