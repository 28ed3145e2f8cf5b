"""Paper 004's protocol in one episode: four 100 ml drinks in a row into the glass, the tilt
streamed by a learner (``motionframes/pour-drinks.yaml``).

``run_drinks`` runs the frame with the learner on the one loop (``run_episode``) and an
experimenter beside it (``GlassServer``): it serves a fresh glass ``SWAP_AFTER_S`` into
each pause between drinks, as paper 004 serves each drink in its own glass and as the
demonstrations did (``cbmc.runner.demonstrations``), and keeps each drink's account from the
particles (ground truth, for evaluation only: the learner never sees it): what reached the
glass and what was spilled between the drink's start and its glass's swap (the last drink:
the episode's end, after the settling), and what the scale read just before.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from cbmc.motion_frame import MotionFrame, PhaseBounds
from cbmc.robots.scene import SceneConfig
from cbmc.runner.demonstrations import SWAP_AFTER_S
from cbmc.runner.episode import EpisodeResult, run_episode, scale_volume_ml

DRINK, PAUSE = "drink-", "pause-"


@dataclass
class Drink:
    """One drink's account [ml, s]."""

    index: int  # 1-based
    start_s: float
    end_s: float | None = None
    poured_ml: float = 0.0
    spilled_ml: float = 0.0
    scale_ml: float | None = None
    ended_by: str | None = None  # how its phase ended: "converged" (the learner ended it)

    def to_dict(self) -> dict[str, Any]:
        return {
            "drink": self.index,
            "start_s": round(self.start_s, 3),
            "end_s": None if self.end_s is None else round(self.end_s, 3),
            "poured_ml": round(self.poured_ml, 3),
            "spilled_ml": round(self.spilled_ml, 3),
            "scale_ml": None if self.scale_ml is None else round(self.scale_ml, 3),
            "ended_by": self.ended_by,
        }


class GlassServer:
    """The experimenter (evaluation side, a ``Monitor`` by its call only: it fires no event
    and writes no bound): notes when each ``drink-K`` phase begins, serves a fresh glass
    ``SWAP_AFTER_S`` into each ``pause-K`` and closes the drink's account then."""

    def __init__(self, plant: Any) -> None:
        self.plant = plant
        self.drinks: list[Drink] = []
        self._phase: str | None = None
        self._since_s = 0.0
        self._served = False
        self._at_start = (0, 0)  # poured, spilled particles when the open drink began

    def __call__(self, sensors: Any, bounds: PhaseBounds | None) -> frozenset[str]:
        phase = bounds.phase if bounds is not None else None
        if phase != self._phase:
            self._phase, self._since_s, self._served = phase, sensors.time_s, False
            if phase is not None and phase.startswith(DRINK):
                counts = self.plant.counts()
                self._at_start = (counts.poured, counts.spilled)
                self.drinks.append(Drink(len(self.drinks) + 1, sensors.time_s))
        elif (
            phase is not None
            and phase.startswith(PAUSE)
            and not self._served
            and sensors.time_s - self._since_s >= SWAP_AFTER_S
        ):
            self.close(sensors.time_s, scale_volume_ml(self.plant, sensors.scale_kg))
            self.plant.fresh_glass()
            self._served = True
        return frozenset()

    def close(self, t_s: float, scale_ml: float | None) -> None:
        """End the open drink's account at ``t_s`` (if one is open)."""
        if not self.drinks or self.drinks[-1].end_s is not None:
            return
        counts, (poured0, spilled0) = self.plant.counts(), self._at_start
        drink = self.drinks[-1]
        drink.end_s, drink.scale_ml = t_s, scale_ml
        drink.poured_ml = self.plant.ml(counts.poured - poured0)
        drink.spilled_ml = self.plant.ml(counts.spilled - spilled0)


@dataclass
class DrinksResult:
    """An episode of drinks: the episode and each drink's account."""

    episode: EpisodeResult
    drinks: list[Drink]

    def to_dict(self) -> dict[str, Any]:
        return {**self.episode.to_dict(), "drinks": [d.to_dict() for d in self.drinks]}


def learner_context(config: SceneConfig) -> dict[str, Any]:
    """What a pouring learner is told of the held container [m], the fill [ml] and the
    liquid [kg/m^3] (the robot knows what it holds): its height, lip radius, body curvature
    kappa = 2 / d (paper 000's h and kappa), the volume in it (paper 000's v_initial) and
    the liquid's density (the scale reads kg), for where it may be held over the glass
    its widest outer radius and a bottle's shoulder height (``Container.shoulder_m``), and
    its inner wall ((z, r) points) and the glass's inner radius (the target's opening)."""
    cup = config.cup
    return {
        "cup_height_m": cup.height_m,
        "lip_radius_m": cup.lip_radius_m,
        "kappa_1_m": 2.0 / cup.diameter_m,
        "outer_radius_m": cup.outer_radius_m,
        "shoulder_m": cup.shoulder_m,
        "volume_ml": config.fill * cup.capacity_m3 * 1e6,
        "density_kg_m3": config.liquid_spec.density_kg_m3,
        "inner_wall": cup.wall,
        "glass_radius_m": config.glass.lip_radius_m,
    }


def run_drinks(
    frame: MotionFrame,
    config: SceneConfig,
    learner: Any,
    max_time_s: float = 150.0,
    settle_s: float = 1.5,
    context: Mapping[str, float] | None = None,
    watchers: Callable[[Any], Sequence[Any]] | None = None,
) -> DrinksResult:
    """Run the bound drinks ``frame`` in the glass scene ``config`` with the streamed
    ``learner`` (``reset`` with ``learner_context(config)`` unless ``context`` is given).
    ``watchers(plant)``: more monitors beside the glass server (a practice's recorder)."""
    if config.kind != "glass":
        raise ValueError(f"drinks are poured into the glass scene, not {config.kind!r}")
    learner.reset(dict(context) if context is not None else learner_context(config))
    made: list[GlassServer] = []

    def monitors(plant: Any) -> list[Any]:
        made.append(GlassServer(plant))
        return [made[0], *(watchers(plant) if watchers is not None else ())]

    result = run_episode(
        frame,
        config,
        max_time_s=max_time_s,
        settle_s=settle_s,
        monitors=monitors,
        learners=[learner],
    )
    server = made[0]
    server.close(result.end_time_s, result.scale_ml)  # the last drink: after the settling
    ends = {r.name: r.ended_by for r in result.timeline}
    for drink in server.drinks:
        reason = ends.get(f"{DRINK}{drink.index}")
        drink.ended_by = None if reason is None else reason.name.lower()
    return DrinksResult(result, server.drinks)
