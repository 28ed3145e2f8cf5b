"""Benchmark of the liquid: a quasi-static pour against the level-surface geometry.

In the plant's own scene (its cup, liquid and contact settings) the arm lifts the cup by
12 cm and then tilts it at 5 deg/s about the horizontal axis through its lip's lowest point
(the hand's axis; a resolved-rate law on the Pinocchio arm), for fills 0.2 ... 0.84 of the
cup's capacity. Reports for each fill the tilt at which the first particle leaves (onset)
beside the angle at which the level surface reaches the lip, the most that leaves in any
0.1 s (burst), the volume out against the tilt, and the plant's speed alone on the
half-full pour (the same commands replayed open loop). One JSON object.

    python benchmarks/liquid.py --json [--liquid batter] [--rate-deg-s 5]
"""

from __future__ import annotations

import argparse
import json
import math
import time
from typing import Any

import numpy as np

from cbmc.robots.level_surface import LevelSurface
from cbmc.robots.liquid import LIQUIDS
from cbmc.robots.plant import PouringPlant
from cbmc.robots.scene import SceneConfig, build_scene
from cbmc.robots.tilt_probe import tilt_pour

FILLS = (0.2, 0.36, 0.52, 0.68, 0.84)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--liquid", choices=sorted(LIQUIDS), default=None)
    parser.add_argument("--rate-deg-s", type=float, default=5.0)
    parser.add_argument("--past-onset-deg", type=float, default=20.0)
    args = parser.parse_args()
    liquid = LIQUIDS[args.liquid] if args.liquid else None
    base = SceneConfig(liquid=liquid)
    result: dict[str, Any] = {
        "cup": {"radius_m": base.cup.lip_radius_m, "height_m": base.cup.inner_height_m},
        "liquid": base.liquid_spec.name,
        "particle_ml": round(base.liquid_spec.particle_ml, 4),
        "rate_deg_s": args.rate_deg_s,
        "onset_deg": {},
        "level_surface_onset_deg": {},
        "burst_ml_per_100ms": {},
        "poured_vs_tilt": {},
        "level_surface_vs_tilt": {},
    }
    for fill in FILLS:
        config = SceneConfig(fill=fill, liquid=liquid)
        run = tilt_pour(config, args.rate_deg_s, args.past_onset_deg)
        surface = LevelSurface.of(config.cup.profile())
        volume = run.volume_ml * 1e-6
        key = str(fill)
        result["onset_deg"][key] = round(run.onset_deg, 2)
        result["level_surface_onset_deg"][key] = round(run.level_onset_deg, 2)
        result["burst_ml_per_100ms"][key] = round(run.burst_ml(), 2)
        result["poured_vs_tilt"][key] = run.curve()
        result["level_surface_vs_tilt"][key] = [
            [round(surface.tilt_for_outflow_deg(volume, ml * 1e-6), 2), float(ml)]
            for ml in np.arange(0.0, min(100.0, run.volume_ml) + 1e-9, 5.0)
        ]
    # the plant alone on a half-full pour: the same commands replayed open loop
    half = SceneConfig(fill=0.5, liquid=liquid)
    commands = tilt_pour(half, args.rate_deg_s, args.past_onset_deg).commands
    best = math.inf
    for _ in range(2):
        replay = PouringPlant(build_scene(half))
        start = time.perf_counter()
        for q_dot in commands:
            replay.step(q_dot)
        best = min(best, time.perf_counter() - start)
    counts = replay.counts()
    result["plant_steps_per_s"] = {"0.5": round(len(commands) / best, 1)}
    result["plant_particles_out"] = {"0.5": counts.total - counts.in_cup}
    print(json.dumps(result, indent=None if args.json else 2))


if __name__ == "__main__":
    main()
