"""Where the spill of M0's pours comes from: each spilled particle's emission (time, the cup's
tilt, where it left the lip and how fast, relative to the glass's axis) and where it came to
rest (on the glass's rim, on the table, elsewhere), for pours of the committed campaign's
contexts (``cbmc.runner.evaluation.pours``: the same names, fills and goals), with the lip
``--lip-short`` [m] short of the glass's centre (the skill's ``lip_short_m``; 0.025 is its
default). ``--weights`` pours another model (its pours still named ``m0_...``, as the
campaigns name the model they start from), ``--options`` the skill's keyword arguments as
JSON (e.g. ``'{"stream_guard": true, "finish_share": 0.9}'``), ``--indices`` chosen
contexts instead of the first ``--pours``.

Ground truth (the particles), for evaluation only: the skill sees none of it.

    python docs/results/lstm/spill_sites.py docs/results/lstm/spill-sites.json \
        --containers paper002-cup,similar-cup --pours 3 --lip-short 0.025,0.01 --workers 2
"""

from __future__ import annotations

import argparse
import json
import math
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
from committed import M0, SEED

from cbmc.robots.scene import DEFAULT_GRASP, GRASPS

RIM_BAND_M = 0.015  # a particle at rest this close to the glass's top height, over its wall
TABLE_M = 0.03  # ... at rest below this height: on the table


class SpillWatch:
    """A monitor by its call only: every ``every`` cycles, the particles whose state
    changed; keeps each emission and, for those that were spilled, where they rest."""

    def __init__(self, plant: Any, every: int = 5) -> None:
        from cbmc.robots.liquid import ParticleState

        self.plant, self.every, self.k = plant, every, 0
        self.state = ParticleState
        self.prev = plant.classifier.state.copy()
        self.emitted: dict[int, tuple[float, float, list[float], list[float]]] = {}
        self.spilled: list[dict[str, Any]] = []

    def __call__(self, sensors: Any, bounds: Any) -> frozenset[str]:
        self.k += 1
        if self.k % self.every:
            return frozenset()
        now = self.plant.classifier.state
        changed = np.flatnonzero(now != self.prev)
        if len(changed):
            positions = self.plant.particle_positions()
            velocities = self.plant.particle_velocities()
            axis = np.asarray(sensors.cup_rotation)[:, 2]
            tilt_deg = math.degrees(math.acos(min(max(float(axis[2]), -1.0), 1.0)))
            for i in (int(j) for j in changed):
                if now[i] == self.state.IN_FLIGHT and self.prev[i] == self.state.IN_CUP:
                    self.emitted[i] = (
                        sensors.time_s,
                        tilt_deg,
                        positions[i].tolist(),
                        velocities[i].tolist(),
                    )
                elif now[i] == self.state.SPILLED and i in self.emitted:
                    self.spilled.append({"particle": i, "rest": positions[i].tolist()})
            self.prev = now.copy()
        return frozenset()


def _site(rest: np.ndarray, glass: Any, rim_outer_m: float) -> str:
    r = math.hypot(rest[0] - glass.center_xy[0], rest[1] - glass.center_xy[1])
    if abs(rest[2] - glass.z_max) <= RIM_BAND_M and r <= rim_outer_m:
        return "glass rim"
    return "table" if rest[2] < TABLE_M else "elsewhere"


def spill_sites(
    container: str,
    index: int,
    lip_short_m: float,
    frame_path: str | None = None,
    weights: str | Path = M0,
    options: dict[str, Any] | None = None,
    grasp: str = DEFAULT_GRASP,
) -> dict[str, Any]:
    """One pour of the campaign's context ``m0_<container>_<index>`` in the motion frame
    ``frame_path`` (default: ``pour-stream.yaml``) by ``weights`` with the skill's
    ``options``; its spilled particles."""
    from cbmc.learners.lstm_skill import PouringLSTM
    from cbmc.motion_frame import load_motion_frame
    from cbmc.robots.containers import GLASS
    from cbmc.runner.evaluation.pours import EVAL_STREAM
    from cbmc.runner.pour_trial import default_frame, draw_pour_context, run_pour

    context = replace(draw_pour_context(container, SEED, index, EVAL_STREAM), grasp=grasp)
    skill = PouringLSTM.from_weights(weights, lip_short_m=lip_short_m, **(options or {}))
    frame = load_motion_frame(frame_path or default_frame()).bind({}, use_defaults=True)
    made: list[SpillWatch] = []

    def watchers(plant: Any) -> list[Any]:
        made.append(SpillWatch(plant))
        return made

    _, pour = run_pour(frame, context, skill, f"m0_{container}_{index:03d}", watchers)
    watch = made[0]
    glass = watch.plant.target_region
    rim_outer = GLASS.lip_radius_m + GLASS.wall_m + context.config().liquid_spec.particle_radius_m
    cx, cy = glass.center_xy
    particles = []
    for spill in watch.spilled:
        t, tilt, at, v = watch.emitted[spill["particle"]]
        rest = np.asarray(spill["rest"])
        particles.append(
            {
                "emitted_s": round(t, 3),
                "tilt_deg": round(tilt, 1),
                "from_glass_axis_m": [round(at[0] - cx, 4), round(at[1] - cy, 4)],
                "height_over_glass_m": round(at[2] - glass.z_max, 4),
                "velocity_m_s": [round(x, 3) for x in v],
                "rest_from_glass_axis_m": round(math.hypot(rest[0] - cx, rest[1] - cy), 4),
                "rest_site": _site(rest, glass, rim_outer),
            }
        )
    return {
        "name": f"m0_{container}_{index:03d}",
        "lip_short_m": lip_short_m,
        "v_desired_ml": context.v_desired_ml,
        "fill": context.fill,
        **{k: pour.attrs[k] for k in ("poured_ml", "spilled_ml", "ended_by")},
        "spilled_particles": particles,
    }


def _summary(pours: list[dict[str, Any]], containers: list[str]) -> dict[str, Any]:
    """Mean |error| and spill [ml] of ``pours``, their spilled particles by where they rest,
    and per container the same with the timeouts."""

    def mean(ps: list[dict[str, Any]], of: Any) -> float:
        return round(sum(of(p) for p in ps) / len(ps), 2)

    def error(p: dict[str, Any]) -> float:
        return abs(p["poured_ml"] - p["v_desired_ml"])

    def spill(p: dict[str, Any]) -> float:
        return p["spilled_ml"]

    sites = [s["rest_site"] for p in pours for s in p["spilled_particles"]]
    per = {c: [p for p in pours if p["name"].startswith(f"m0_{c}_")] for c in containers}
    return {
        "pours": len(pours),
        "mean_spilled_ml": mean(pours, spill),
        "mean_abs_error_ml": mean(pours, error),
        "spilled_particles_by_site": {s: sites.count(s) for s in sorted(set(sites))},
        "by_container": {
            c: {
                "pours": len(ps),
                "mean_abs_error_ml": mean(ps, error),
                "mean_spilled_ml": mean(ps, spill),
                "timed_out": sum(p["ended_by"] != "converged" for p in ps),
            }
            for c, ps in per.items()
            if ps
        },
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out")
    parser.add_argument("--containers", default="paper002-cup")
    parser.add_argument("--pours", type=int, default=3, help="the first N contexts of each")
    parser.add_argument("--lip-short", default="0.025", help="comma-separated [m]")
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--frame", help="the pours' motion frame (default: pour-stream.yaml)")
    parser.add_argument("--weights", default=str(M0), help="the model (default: the M0)")
    parser.add_argument("--options", default="{}", help="the skill's options, JSON")
    parser.add_argument("--indices", help="comma-separated contexts (default: 0..pours-1)")
    parser.add_argument("--grasp", choices=sorted(GRASPS), default=DEFAULT_GRASP)
    args = parser.parse_args()
    containers = args.containers.split(",")
    lips = [float(x) for x in args.lip_short.split(",")]
    options = json.loads(args.options)
    indices = [int(x) for x in args.indices.split(",")] if args.indices else list(range(args.pours))
    tasks = [
        (c, i, lip, args.frame, args.weights, options, args.grasp)
        for lip in lips
        for c in containers
        for i in indices
    ]
    with ProcessPoolExecutor(args.workers) as pool:
        pours = list(pool.map(spill_sites, *zip(*tasks, strict=True)))
    summary = {
        str(lip): _summary([p for p in pours if p["lip_short_m"] == lip], containers)
        for lip in lips
    }
    report = {
        "made_by": f"python docs/results/lstm/spill_sites.py {args.out} --containers "
        f"{args.containers} --pours {args.pours} --lip-short {args.lip_short} "
        f"--workers {args.workers}"
        + (f" --frame {args.frame}" if args.frame else "")
        + (f" --weights {args.weights}" if args.weights != str(M0) else "")
        + (f" --options '{args.options}'" if options else "")
        + (f" --indices {args.indices}" if args.indices else "")
        + (f" --grasp {args.grasp}" if args.grasp != DEFAULT_GRASP else ""),
        "summary_by_lip_short_m": summary,
        "pours": pours,
    }
    Path(args.out).write_text(json.dumps(report, indent=1) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
