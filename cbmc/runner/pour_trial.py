"""Paper 000's single pour into the glass on the scale, with a streamed skill
(``motionframes/pour-stream.yaml``), recorded as the sequence data set records a
demonstration.

``run_pour`` runs one pour of ``v_desired_ml`` (``run_drinks`` with a one-drink frame: the
glass server keeps its account from the particles) and records it with a ``PourRecorder``:
what the robot sensed at 60 Hz from the pour phase's start until ``SETTLE_S`` after it ended
(the stream in the air has landed), in the channels of ``cbmc.learners.sequence_set``, the
scale tared at the start, and beside it the particle counts (ground truth, for evaluation
only). A practice pour (``cbmc practice``) becomes training data that way.
``draw_pour_context`` draws a pour's fill and goal as the glass demonstrations were drawn.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cbmc.learners.sequence_set import CHANNELS, TRUTH_CHANNELS, Pour
from cbmc.learners.sequences import tilt_rate
from cbmc.motion_frame import PhaseBounds
from cbmc.robots.scene import DEFAULT_GRASP, SceneConfig
from cbmc.runner.drinks import DrinksResult, learner_context, run_drinks
from cbmc.runner.sequence_export import SETTLE_S

POUR_PHASE = "drink-1"
FILL_RANGE = (0.4, 0.85)  # the glass demonstrations' fills (cbmc.runner.demonstrations)
SHARE_RANGE = (0.1, 0.7)  # ... and their goals as shares of the volume in the container
GOAL_RANGE_ML = (20.0, 300.0)  # goals kept within what the 583 ml glass takes well


def default_frame() -> Path:
    from cbmc import motionframes

    return Path(str(motionframes.directory() / "pour-stream.yaml"))


@dataclass(frozen=True)
class PourContext:
    """One pour's situation: container, fill (fraction), goal [ml], cup start [m], seed,
    the liquid (a name of ``cbmc.robots.liquid.LIQUIDS``; None: the glass scene's water) and
    the grasp."""

    container: str
    fill: float
    v_desired_ml: float
    cup_xy: tuple[float, float]
    scene_seed: int
    liquid: str | None = None
    grasp: str = DEFAULT_GRASP  # where the hand holds the cup from (cbmc.robots.scene.GRASPS)

    def config(self) -> SceneConfig:
        from cbmc.robots.liquid import LIQUIDS

        return SceneConfig(
            kind="glass",
            fill=self.fill,
            container=self.container,
            cup_xy=self.cup_xy,
            seed=self.scene_seed,
            liquid=None if self.liquid is None else LIQUIDS[self.liquid],
            grasp=self.grasp,
        )


def draw_pour_context(container: str, seed: int, index: int, stream: int) -> PourContext:
    """Pour ``index`` of a series: the fill uniform in ``FILL_RANGE``, the goal a share in
    ``SHARE_RANGE`` of the volume in the container (within ``GOAL_RANGE_ML``), a random
    reachable start; ``stream`` keeps series apart (evaluation, practice)."""
    from cbmc.robots.containers import container as named
    from cbmc.robots.scene import random_cup_xy

    rng = np.random.default_rng([seed, index, stream])
    fill = float(rng.uniform(*FILL_RANGE))
    volume = fill * named(container).capacity_m3 * 1e6
    goal = float(np.clip(rng.uniform(*SHARE_RANGE) * volume, *GOAL_RANGE_ML))
    return PourContext(container, fill, round(goal, 1), random_cup_xy(rng), seed * 100_000 + index)


class PourRecorder:
    """A monitor by its call only (it fires no event, writes no bound): samples the sensors
    at ``rate_hz`` from when ``phase`` begins until ``settle_s`` after it ends."""

    def __init__(self, plant: Any, phase: str = POUR_PHASE, rate_hz: float = 60.0) -> None:
        self.plant, self.phase, self.rate_hz = plant, phase, rate_hz
        self.steps: list[list[float]] = []
        self.truth: list[list[float]] = []
        self._start_s: float | None = None
        self._end_s: float | None = None
        self._next_s = 0.0
        self._density = float(plant.liquid_density_kg_m3)

    def __call__(self, sensors: Any, bounds: PhaseBounds | None) -> frozenset[str]:
        phase = bounds.phase if bounds is not None else None
        t = sensors.time_s
        if self._start_s is None:
            if phase != self.phase:
                return frozenset()
            self._start_s, self._next_s = t, t
            self._tare = (sensors.scale_kg or 0.0, self.plant.counts())
        elif self._end_s is None and phase != self.phase:
            self._end_s = t
        if self._end_s is not None and t > self._end_s + SETTLE_S:
            return frozenset()
        if t + 1e-9 < self._next_s:
            return frozenset()
        self._next_s += 1.0 / self.rate_hz
        axis = np.asarray(sensors.cup_rotation)[:, 2]
        tilt = math.acos(min(max(float(axis[2]), -1.0), 1.0))
        rate = float(tilt_rate(axis[None], np.asarray(sensors.cup_twist)[None, 3:])[0])
        scale_ml = ((sensors.scale_kg or 0.0) - self._tare[0]) / self._density * 1e6
        self.steps.append([t - self._start_s, tilt, rate, *sensors.wrist_ft, scale_ml])
        counts, start = self.plant.counts(), self._tare[1]
        ml = self.plant.ml
        self.truth.append(
            [
                ml(counts.poured - start.poured),
                ml(counts.spilled - start.spilled),
                ml(counts.in_cup),
                ml(counts.in_flight),
            ]
        )
        return frozenset()

    def pour(self, name: str, attrs: dict[str, Any]) -> Pour:
        """The recording as a pour of the sequence data set."""
        steps = np.asarray(self.steps, dtype=float).reshape(-1, len(CHANNELS))
        truth = np.asarray(self.truth, dtype=float).reshape(-1, len(TRUTH_CHANNELS))
        return Pour(name, attrs, steps, truth)


def run_pour(
    frame: Any,
    context: PourContext,
    learner: Any,
    name: str = "pour",
    watchers: Callable[[Any], Sequence[Any]] | None = None,
) -> tuple[DrinksResult, Pour]:
    """One pour with the streamed ``learner`` (reset with the container's context and the
    goal); the result and the recording (attributes: the setting as the data set names it,
    the goal, the outcome from the particles and the scale). ``watchers(plant)``: more
    monitors beside the recorder."""
    config = context.config()
    told = {**learner_context(config), "v_desired_ml": context.v_desired_ml}
    made: list[PourRecorder] = []

    def monitors(plant: Any) -> list[Any]:
        made.append(PourRecorder(plant, rate_hz=float(getattr(learner, "rate_hz", 60.0))))
        return [made[0], *(watchers(plant) if watchers is not None else ())]

    result = run_drinks(frame, config, learner, context=told, watchers=monitors)
    drink = result.drinks[0] if result.drinks else None
    recorder = made[0]
    cup = config.cup
    attrs = {
        "container": cup.name,
        "h_m": cup.height_m,
        "kappa_1_m": 2.0 / cup.diameter_m,
        "v_initial_ml": told["volume_ml"],
        "v_desired_ml": context.v_desired_ml,
        "fill": context.fill,
        "seed": context.scene_seed,
        "episode": name,
        "drink": 1,
        "drinks": 1,
        "style": "practice",
        "poured_ml": drink.poured_ml if drink else 0.0,
        "spilled_ml": drink.spilled_ml if drink else 0.0,
        "scale_ml": float(recorder.steps[-1][-1]) if recorder.steps else 0.0,
        "ended_by": (drink.ended_by if drink else None) or "none",
    }
    return result, recorder.pour(name, attrs)
