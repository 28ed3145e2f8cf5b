"""Interactive teleoperation: a person moves and tilts the cup with the keyboard in the MuJoCo
viewer; the episode is recorded like the generated demonstrations.

Keys (held keys repeat; each press moves the target one step):

    arrow keys          cup forward/back (x) and left/right (y), 1 cm
    page up / page down cup up / down, 1 cm
    T / G               tilt the cup down (towards +x) / back, 5 degrees
    enter               finish and record the episode
    escape              finish without recording

``KeyboardTeleop.on_key`` is the viewer's key callback; it only changes the target, so it is
tested headless by calling it with key codes.
"""

from __future__ import annotations

import math
import os
import sys
import time
from dataclasses import dataclass, field

import numpy as np

# GLFW key codes (what mujoco.viewer passes to key_callback)
KEY_RIGHT, KEY_LEFT, KEY_DOWN, KEY_UP = 262, 263, 264, 265
KEY_PAGE_UP, KEY_PAGE_DOWN = 266, 267
KEY_ENTER, KEY_ESCAPE = 257, 256
KEY_T, KEY_G = ord("T"), ord("G")

STEP_M = 0.01
TILT_STEP_RAD = math.radians(5.0)
MAX_TILT_RAD = math.radians(150.0)
MAX_SESSION_S = 3600.0  # [s] of simulated time a recording may last


@dataclass
class KeyboardTeleop:
    """The cup target a person sets with keys: bottom-centre position [m] and tilt [rad]."""

    position: np.ndarray
    tilt_rad: float = 0.0
    finished: bool = False
    save: bool = False
    keys_seen: list[int] = field(default_factory=list)

    @property
    def axis(self) -> np.ndarray:
        return np.array([math.sin(self.tilt_rad), 0.0, math.cos(self.tilt_rad)])

    @property
    def done(self) -> bool:
        return self.finished

    def target(self, perception: object = None) -> tuple[np.ndarray, np.ndarray]:
        """Where the person wants the cup: bottom-centre position [m], axis (unit)."""
        return self.position, self.axis

    def on_key(self, key: int) -> None:
        self.keys_seen.append(key)
        moves = {
            KEY_UP: (STEP_M, 0, 0),
            KEY_DOWN: (-STEP_M, 0, 0),
            KEY_LEFT: (0, STEP_M, 0),
            KEY_RIGHT: (0, -STEP_M, 0),
            KEY_PAGE_UP: (0, 0, STEP_M),
            KEY_PAGE_DOWN: (0, 0, -STEP_M),
        }
        if key in moves:
            self.position = self.position + np.array(moves[key], dtype=float)
        elif key == KEY_T:
            self.tilt_rad = min(MAX_TILT_RAD, self.tilt_rad + TILT_STEP_RAD)
        elif key == KEY_G:
            self.tilt_rad = max(0.0, self.tilt_rad - TILT_STEP_RAD)
        elif key == KEY_ENTER:
            self.finished, self.save = True, True
        elif key == KEY_ESCAPE:
            self.finished, self.save = True, False


def display_available() -> bool:
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def record_interactive(
    out: str, fill: float = 0.5, seed: int = 0, participant: str = "human"
) -> int:
    """Open the viewer, let a person pour, append the episode to ``out``. Returns an exit
    status: 2 where no display exists."""
    if not display_available():
        print(
            "cbmc: error: no display here (DISPLAY is not set); interactive recording "
            "needs one. `cbmc demos generate` makes demonstrations without a person.",
            file=sys.stderr,
        )
        return 2
    import mujoco.viewer

    from cbmc.kinematics import Pose
    from cbmc.robots.arm import load_arm
    from cbmc.robots.plant import PouringPlant
    from cbmc.robots.recording import EpisodeRecorder, EpisodeStore
    from cbmc.robots.scene import attach_cup, build_scene
    from cbmc.runner.demonstrations import TrackingCommander, tracking_controller
    from cbmc.runner.episode import episode_context, plant_outcome, scene_for_seed
    from cbmc.runner.loop import run_loop

    config = scene_for_seed(seed, fill)
    arm = attach_cup(load_arm("panda"), config.cup)
    plant = PouringPlant(build_scene(config, arm=arm))
    controller = tracking_controller(arm)
    teleop = KeyboardTeleop(plant.cup_pose()[1] + [0.0, 0.0, 0.002])
    frames = {plant.scene.target_name: Pose(*plant.target_pose())}
    recorder = EpisodeRecorder(particle_rate_hz=20.0)
    commander = TrackingCommander(controller, lambda: None, teleop, config)
    with mujoco.viewer.launch_passive(
        plant.model, plant.data, key_callback=teleop.on_key
    ) as viewer:
        wall = time.perf_counter()

        def show(plant: PouringPlant) -> None:
            if not viewer.is_running():  # the window was closed: finish, unrecorded
                teleop.finished = True
            if plant.data.time % 0.02 < plant.dt:  # ~50 Hz redraws, paced to real time
                viewer.sync()
                lag = plant.time_s - (time.perf_counter() - wall)
                if lag > 0:
                    time.sleep(lag)

        run_loop(
            plant, commander, frames, MAX_SESSION_S, settle_s=0.0, recorder=recorder, on_step=show
        )
    if not teleop.save:
        print("not recorded (escape or window closed)", file=sys.stderr)
        return 1
    particle_ml = plant.particle_volume_m3 * 1e6
    outcome = plant_outcome(plant, finished=True)
    store = EpisodeStore(out, attrs={"format": "cbmc-episodes-1", "kind": "demonstrations"})
    name = f"{participant}_{len(store):04d}"
    store.write_episode(
        name,
        recorder.data(plant.events.intervals()),
        episode_context(
            config,
            particle_ml,
            plant.target_pose()[1],
            outcome,
            participant=participant,
            condition=f"fill-{fill:.2f}",
        ),
    )
    print(
        f"recorded {name!r} in {out}: poured {outcome['poured_ml']:.1f} ml, spilled "
        f"{outcome['spilled_ml']:.1f} ml",
        file=sys.stderr,
    )
    return 0
