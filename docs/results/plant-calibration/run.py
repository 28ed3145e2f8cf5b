"""The three calibration pours of docs/plant.md (tests/test_plant.py's scenes), as JSON.

python docs/results/plant-calibration/run.py > docs/results/plant-calibration/pours.json
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

from cbmc import load_motion_frame, motionframes
from cbmc.robots.scene import SceneConfig
from cbmc.runner.episode import run_episode, scene_for_seed

DATA = Path(__file__).resolve().parents[3] / "tests" / "data" / "motionframes"


def main() -> None:
    test_scene = SceneConfig(fill=0.3, cup_xy=(0.45, -0.11), seed=1)
    pours = {
        "careful-pour.yaml": (load_motion_frame(DATA / "careful-pour.yaml"), test_scene),
        "fast-high-pour.yaml": (load_motion_frame(DATA / "fast-high-pour.yaml"), test_scene),
        "pour.yaml defaults, seed 3": (
            load_motion_frame(motionframes.directory() / "pour.yaml").bind({}, use_defaults=True),
            scene_for_seed(3, 0.5),
        ),
    }
    out = {}
    for name, (frame, config) in pours.items():
        result = run_episode(frame, config)
        ml = result.particle_ml
        out[name] = {
            "fill": config.fill,
            "poured_ml": round(result.particles.poured * ml, 1),
            "spilled_ml": round(result.particles.spilled * ml, 1),
            "counts": dataclasses.asdict(result.particles),
        }
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
