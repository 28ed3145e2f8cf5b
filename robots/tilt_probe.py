"""A scripted quasi-static pour: lift the cup, then tilt it at a constant rate about its lip.

The arm lifts the held cup by 12 cm upright, then tilts it about the horizontal axis through
its lip's lowest point (the hand's axis) at ``rate_deg_s``, by a resolved-rate law on the
Pinocchio arm (not cbmc's controller: this probes the liquid, not the control). What leaves
the cup is read from the plant's ground truth every step. Used by ``benchmarks/liquid.py``
and the liquid's tests to compare the pour with the level-surface geometry.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cbmc.robots.arm import load_arm
from cbmc.robots.level_surface import LevelSurface
from cbmc.robots.liquid import ParticleCounts
from cbmc.robots.plant import PouringPlant
from cbmc.robots.scene import CUP_FRAME, SceneConfig, attach_cup, build_scene

LIFT_M, LIFT_S = 0.12, 1.5  # [m], [s]
LIP_GAIN = 5.0  # [1/s] feedback that keeps the lip on its line


@dataclass(frozen=True)
class TiltPour:
    """What one probe did: the commands [rad/s] per step and (time [s], tilt [deg], out of
    the cup [ml]) per step, with the level surface's onset for the same volume."""

    commands: np.ndarray  # (steps, 7)
    time_s: np.ndarray
    tilt_deg: np.ndarray
    out_ml: np.ndarray
    volume_ml: float
    level_onset_deg: float
    dt: float
    counts: ParticleCounts  # at the end

    @property
    def onset_deg(self) -> float:
        """The tilt at which the first particle had left (nan: none left)."""
        left = np.flatnonzero(self.out_ml > 0)
        return float(self.tilt_deg[left[0]]) if len(left) else math.nan

    def burst_ml(self, window_s: float = 0.1) -> float:
        """The most that left in any ``window_s``."""
        k = int(round(window_s / self.dt))
        return float(np.max(self.out_ml[k:] - self.out_ml[:-k])) if len(self.out_ml) > k else 0.0

    def curve(self, step_deg: float = 1.0) -> list[list[float]]:
        """[[tilt deg, out ml], ...] from 2 deg before the level-surface onset on."""
        out, next_deg = [], math.floor(self.level_onset_deg) - 2
        for deg, ml in zip(self.tilt_deg, self.out_ml, strict=True):
            if deg >= next_deg:
                out.append([round(float(deg), 1), round(float(ml), 2)])
                next_deg += step_deg
        return out


def tilt_pour(
    config: SceneConfig, rate_deg_s: float = 5.0, past_onset_deg: float = 12.0
) -> TiltPour:
    """Lift and tilt the cup of ``config`` until ``past_onset_deg`` beyond the level-surface
    onset (at most 130 deg)."""
    plant = PouringPlant(build_scene(config))
    arm = attach_cup(load_arm("panda"), config.cup)
    volume = plant.reservoir.volume_m3
    level_onset = LevelSurface.of(config.cup.profile()).onset_deg(volume)
    stop_deg = min(level_onset + past_onset_deg, 130.0)
    cup, rate = config.cup, math.radians(rate_deg_s)
    rotation, origin = plant.cup_pose()
    axis = rotation[:, 0]  # the hand's axis (cup x), horizontal while upright
    lip_local = np.array(
        [0.0, -(cup.lip_radius_m + cup.wall_m), cup.height_m]
    )  # lowest under +x tilt
    lip_goal = origin + rotation @ lip_local + np.array([0.0, 0.0, LIFT_M])
    start = plant.counts().in_cup
    commands, samples = [], []
    time_limit = LIFT_S + stop_deg / rate_deg_s + 5.0
    while True:
        s = plant.sensors()
        arm.update(s.q)
        rotation, origin = arm.frame_pose(CUP_FRAME)
        tilt = math.degrees(math.acos(max(-1.0, min(1.0, rotation[2, 2]))))
        samples.append((s.time_s, tilt, plant.ml(start - plant.counts().in_cup)))
        if tilt >= stop_deg or s.time_s > time_limit:
            break
        lip = origin + rotation @ lip_local
        if s.time_s < LIFT_S:  # lift upright
            omega = np.zeros(3)
            v_lip = np.array([0.0, 0.0, LIFT_M / LIFT_S])
            goal = lip_goal - np.array([0.0, 0.0, LIFT_M * (1 - s.time_s / LIFT_S)])
        else:  # tilt about the lip
            omega, v_lip, goal = rate * axis, np.zeros(3), lip_goal
        v_lip = v_lip + LIP_GAIN * (goal - lip)
        twist = np.concatenate([v_lip + np.cross(omega, origin - lip), omega])
        q_dot = np.linalg.lstsq(arm.frame_jacobian(CUP_FRAME), twist, rcond=None)[0]
        commands.append(q_dot)
        plant.step(q_dot)
    t, tilt_deg, out_ml = (np.array(column) for column in zip(*samples, strict=True))
    return TiltPour(
        np.array(commands), t, tilt_deg, out_ml, volume * 1e6, level_onset, plant.dt, plant.counts()
    )
