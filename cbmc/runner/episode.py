"""Run one pouring episode: a scene, a bound motion frame and a seed in, a result out.

The phases of the frame, compiled into phase controllers and sequenced, run on the one loop
(``cbmc.runner.loop``): at 1 kHz their joint-velocity command goes to the arm's servos and
the plant steps 1 ms; after the last phase the arm holds still for ``settle_s`` so that
liquid in flight lands before the particles are counted.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cbmc.kinematics import Pose
from cbmc.learners.segmentation import Segmentation, segment
from cbmc.motion_frame import MotionFrame, PhaseRecord, PhaseSequencer, compile_motion_frame
from cbmc.motion_frame.compile import check_observed, held_height
from cbmc.qp.backends import DEFAULT_SOLVER
from cbmc.robots.arm import load_arm
from cbmc.robots.containers import DEFAULT_CONTAINER
from cbmc.robots.events import Interval, interval_rows
from cbmc.robots.liquid import ParticleCounts
from cbmc.robots.plant import PouringPlant
from cbmc.robots.scene import SceneConfig, attach_cup, build_scene, random_cup_xy
from cbmc.runner.held import held_container
from cbmc.runner.loop import Monitor, run_loop


@dataclass
class EpisodeResult:
    """What an episode did, in the units of a report (ml, s)."""

    config: SceneConfig
    particles: ParticleCounts
    particle_ml: float
    task_time_s: float
    finished: bool  # every phase ended before the time limit
    timeline: list[PhaseRecord]
    events: dict[str, list[Interval]]
    failed_cycles: int  # cycles whose controller gave no solution (a zero command)
    target_pos_m: tuple[float, float, float] = (0.0, 0.0, 0.0)  # the target's top centre
    wall_time_s: float = 0.0
    end_time_s: float = 0.0  # [s] the last step, settling included
    scale_ml: float | None = None  # [ml] what the scale reads at the end (glass scenes)

    @property
    def poured_ml(self) -> float:
        return self.particles.poured * self.particle_ml

    @property
    def spilled_ml(self) -> float:
        return self.particles.spilled * self.particle_ml

    @property
    def in_cup_ml(self) -> float:
        return self.particles.in_cup * self.particle_ml

    @property
    def segmentation(self) -> Segmentation:
        """The episode segmented like a demonstration (``cbmc.learners.segmentation``)."""
        return segment(interval_rows(self.events), self.end_time_s)

    @property
    def pouring(self) -> bool:
        """Paper 002's pouring pattern lift < rotation < leaving was seen."""
        return self.segmentation.valid

    @property
    def ok(self) -> bool:
        """Every phase ended in time and every cycle had a solution."""
        return self.finished and self.failed_cycles == 0

    @property
    def success(self) -> bool:
        """Paper 002: a pouring was seen and nothing spilled (by a controller that ran)."""
        return self.ok and self.pouring and self.particles.spilled == 0

    def to_dict(self) -> dict[str, Any]:
        return {
            "scene": self.config.kind,
            "fill": self.config.fill,
            "cup_start_xy_m": list(self.config.cup_xy),
            "poured_ml": round(self.poured_ml, 3),
            "spilled_ml": round(self.spilled_ml, 3),
            "in_cup_ml": round(self.in_cup_ml, 3),
            "scale_ml": None if self.scale_ml is None else round(self.scale_ml, 3),
            "particle_ml": round(self.particle_ml, 4),
            "particles": self.particles.to_dict(),
            "task_time_s": round(self.task_time_s, 3),
            "finished": self.finished,
            "ok": self.ok,
            "pouring": self.pouring,
            "success": self.success,
            "events": {
                name: [i.to_dict() for i in intervals] for name, intervals in self.events.items()
            },
            "timeline": [record.to_dict() for record in self.timeline],
            "failed_cycles": self.failed_cycles,
            "wall_time_s": round(self.wall_time_s, 2),
        }


def format_result(r: EpisodeResult) -> str:
    """A readable block for one episode: its scene, outcome and timeline; a last line
    starting ``FAILED:`` where it did not run cleanly."""
    lines = [
        f"scene {r.config.kind}, fill {r.config.fill:.0%}, cup start "
        f"({r.config.cup_xy[0]:.3f}, {r.config.cup_xy[1]:.3f}) m",
        f"poured {r.poured_ml:.1f} ml, spilled {r.spilled_ml:.1f} ml, left in cup "
        f"{r.in_cup_ml:.1f} ml ({r.particles.total} particles of {r.particle_ml:.2f} ml)",
        *(
            [f"the scale reads {r.scale_ml:.1f} ml (at {r.end_time_s:.2f} s)"]
            if r.scale_ml is not None
            else []
        ),
        f"task time {r.task_time_s:.2f} s, success {r.success}"
        + ("" if r.pouring else f" (no pouring pattern: {r.segmentation.reason})"),
    ]
    for record in r.timeline:
        end = f"{record.end_s:.2f}" if record.end_s is not None else "-"
        lines.append(f"  {record.name:<24} {record.start_s:6.2f} - {end:>6} s  {record.describe()}")
    if not r.finished:
        lines.append("FAILED: the time limit came before the last phase ended")
    if r.failed_cycles:
        lines.append(f"FAILED: {r.failed_cycles} cycles without a solution (zero command)")
    return "\n".join(lines)


def _ms(t: float | None) -> float | None:
    return None if t is None else round(t, 3)


def _rounded(interval: dict[str, Any]) -> dict[str, Any]:
    return {**interval, "start_s": _ms(interval["start_s"]), "end_s": _ms(interval["end_s"])}


def scene_for_seed(
    seed: int, fill: float, kind: str = "pancake", container: str = DEFAULT_CONTAINER
) -> SceneConfig:
    """A random reachable cup start position drawn from ``seed``."""
    rng = np.random.default_rng(seed)
    return SceneConfig(
        kind=kind, fill=fill, container=container, cup_xy=random_cup_xy(rng), seed=seed
    )


class TargetFrames(Mapping[str, Pose]):
    """The scene's target frame, posed anew at every lookup: what the controller observes of
    a target that moves (the turntable's maker), once per cycle."""

    def __init__(self, plant: PouringPlant) -> None:
        self._plant, self._name = plant, plant.scene.target_name

    def __getitem__(self, name: str) -> Pose:
        if name != self._name:
            raise KeyError(name)
        return Pose(*self._plant.target_pose())

    def __iter__(self) -> Iterator[str]:
        return iter((self._name,))

    def __len__(self) -> int:
        return 1


def run_episode(
    frame: MotionFrame,
    config: SceneConfig,
    solver: str = DEFAULT_SOLVER,
    max_time_s: float = 60.0,
    settle_s: float = 1.5,
    on_step: Callable[[PouringPlant], None] | None = None,
    recorder: Callable[[PouringPlant, np.ndarray], None] | None = None,
    monitors: Callable[[PouringPlant], Sequence[Monitor]] | None = None,
    learners: Sequence[Any] = (),
) -> EpisodeResult:
    """Run ``frame`` (bound) in the scene of ``config`` on the one loop (``run_loop``).
    ``on_step(plant)`` is called after every plant step (video frames, progress);
    ``recorder(plant, command)`` too. ``monitors(plant)`` makes the episode's monitors once
    the plant exists (they then see only its sensors); ``learners``: streamed learners."""
    import time

    wall = time.perf_counter()
    check_observed(frame, config.observed_frames)  # before any work: clear errors
    held = held_container(config.cup)
    held_height(frame, held)
    arm = attach_cup(
        load_arm("panda"), config.cup
    )  # the controller's model; also places the cup (IK)
    plant = PouringPlant(build_scene(config, arm=arm))
    phases = compile_motion_frame(frame, arm, solver=solver, dt=plant.dt, held=held)
    sequencer = PhaseSequencer(phases, plant.dt)
    frames: Mapping[str, Pose] = (
        TargetFrames(plant)
        if plant.target_moves
        else {plant.scene.target_name: Pose(*plant.target_pose())}  # fixed to the world
    )
    outcome = run_loop(
        plant,
        sequencer,
        frames,
        max_time_s,
        settle_s,
        monitors=monitors(plant) if monitors is not None else (),
        learners=learners,
        on_step=on_step,
        recorder=recorder,
        reference_velocity=plant.target_velocity if plant.target_moves else None,
    )
    return EpisodeResult(
        config=config,
        particles=plant.counts(),
        particle_ml=plant.particle_volume_m3 * 1e6,
        task_time_s=outcome.task_time_s,
        finished=outcome.finished,
        timeline=sequencer.timeline,
        events=plant.events.intervals(),
        failed_cycles=sequencer.failed_cycles,
        target_pos_m=tuple(float(v) for v in plant.target_pose()[1]),
        wall_time_s=time.perf_counter() - wall,
        end_time_s=plant.time_s,
        scale_ml=scale_volume_ml(plant, plant.sensors().scale_kg),
    )


def scale_volume_ml(plant: PouringPlant, kg: float | None) -> float | None:
    """[ml] a scale reading [kg] as a volume of the scene's liquid; None without a scale."""
    return None if kg is None else kg / plant.liquid_density_kg_m3 * 1e6


def load_bounds(path: str | Path) -> dict[str, object]:
    """Bounds for ``frame.bind`` from a JSON or YAML file: {parameter name: value}, each value
    checked by ``check_param``, the rule of a motion-frame file's bounds. Raises ``CbmcError``
    (``BoundValueError`` for a bad value) in one line, ``FILE:LINE:COL: ...`` where known."""
    import json
    import re

    import yaml

    from cbmc.errors import CbmcError
    from cbmc.motion_frame.load import MotionFrameLoader
    from cbmc.motion_frame.spec import BoundValueError, check_param

    path = Path(path)
    at: dict[str, str] = {}  # parameter name -> ":LINE:COL" of its key
    try:
        text = path.read_text(encoding="utf-8")
        if path.suffix == ".json":
            data = json.loads(text)
            for match in re.finditer(r'"(?:[^"\\]|\\.)*"(?=\s*:)', text):
                start = match.start()
                line = text.count("\n", 0, start) + 1
                column = start - text.rfind("\n", 0, start)
                at.setdefault(json.loads(match.group()), f":{line}:{column}")
        else:
            data = yaml.load(text, Loader=MotionFrameLoader)
            root = yaml.compose(text, Loader=MotionFrameLoader)
            for key, _ in root.value if isinstance(root, yaml.MappingNode) else ():
                mark = key.start_mark
                at.setdefault(str(key.value), f":{mark.line + 1}:{mark.column + 1}")
    except (OSError, UnicodeDecodeError) as exc:
        raise CbmcError(f"{path}: cannot read bounds ({exc})") from exc
    except json.JSONDecodeError as exc:
        raise CbmcError(f"{path}:{exc.lineno}:{exc.colno}: cannot read bounds: {exc.msg}") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"{path}:{mark.line + 1}:{mark.column + 1}" if mark else str(path)
        problem = getattr(exc, "problem", None) or exc
        raise CbmcError(f"{where}: cannot read bounds: {problem}") from None
    if not isinstance(data, dict):
        raise CbmcError(f"{path}: bounds must be a mapping of parameter name to value")
    bounds: dict[str, object] = {}
    for name, value in data.items():
        where = f"{path}{at.get(str(name), '')}"
        if not isinstance(name, str) or "/" not in name:
            raise CbmcError(
                f"{where}: {name!r} is not a parameter name; "
                "'<phase>/<constraint>', '<phase>/<velocity key>' or '<phase>/wait'"
            )
        try:
            bounds[name] = check_param(name, value)
        except BoundValueError as exc:
            raise BoundValueError(f"{where}: bound {name!r} {exc.what}", exc.allowed) from None
    return bounds


def plant_outcome(plant: PouringPlant, finished: bool) -> dict[str, Any]:
    """What an episode poured, spilled and kept, for records made outside ``run_episode``."""
    counts = plant.counts()
    ml = plant.particle_volume_m3 * 1e6
    return {
        "poured_ml": counts.poured * ml,
        "spilled_ml": counts.spilled * ml,
        "in_cup_ml": counts.in_cup * ml,
        "particles": counts.to_dict(),
        "task_time_s": plant.time_s,
        "finished": finished,
    }


def episode_context(
    config: SceneConfig,
    particle_ml: float,
    target_pos_m: Any,
    outcome: dict[str, Any],
    **attrs: Any,
) -> dict[str, Any]:
    """The attributes recorded with every episode: its scene, units and outcome."""
    import json

    from cbmc import __version__

    return {
        "scene": config.kind,
        "fill": config.fill,
        "cup_start_xy_m": list(config.cup_xy),
        "seed": config.seed,
        "particle_ml": particle_ml,
        "container": config.cup.name,
        "capacity_ml": config.cup.capacity_m3 * 1e6,
        "cup_height_m": config.cup.height_m,
        "target_pos_m": [float(v) for v in target_pos_m],
        "dt_s": 0.001,
        "code_version": __version__,
        "result": json.dumps(outcome),
        **attrs,
    }


def record_episode(
    path: str | Path,
    result: EpisodeResult,
    recorder: Any,
    frame_path: str | Path | None = None,
    name: str | None = None,
    **attrs: Any,
) -> str:
    """Append a recorded episode with its context to the HDF5 store at ``path``."""
    from cbmc.robots.recording import EpisodeStore

    store = EpisodeStore(path, attrs={"format": "cbmc-episodes-1"})
    name = name or f"episode_{len(store):05d}"
    context = episode_context(
        result.config,
        result.particle_ml,
        result.target_pos_m,
        result.to_dict(),
        motion_frame=str(frame_path) if frame_path else None,
        **attrs,
    )
    store.write_episode(name, recorder.data(result.events), context)
    return name
