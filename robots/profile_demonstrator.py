"""A model of paper 003's human demonstrators: how they choose a pour onto the turntable,
and what they change after a failure.

Paper 003's participants poured by hand; the paper extracted four parameters from each
recorded tilt trajectory (alpha, omega, t_p, alpha_f) and asked after every failure which
parameter the participant would change. This model chooses those four numbers directly, as
a person would from what they see (the fill, the amount asked for, the table's speed), and
pours them through the robot (teleoperation by parameters: the correspondence problem of
the paper is absent here). Each participant has habits:

- alpha: the tilt where they expect the liquid to start, from the fill they see (the level
  surface's quasi-static onset, misjudged by ``ONSET_MISJUDGED_RAD``), plus their own
  margin ``over_onset_rad``;
- alpha_f: the tilt at which they believe p will have left (the quasi-static tilt for p,
  their impression of the amount biased by ``amount_bias``) plus their ``flow_margin_rad``
  (experience: a pour in motion lags the still level), misjudged by a few degrees, never
  below alpha;
- omega: their tilt speed, faster on a faster table;
- t_p: their habit of a pour time per 100 ml, shortened to what they think the window
  leaves (they see the table turn) minus the carry and the tilt.

After a failure with a signed penalty (over-pour +; they see what landed, with
``impression_noise``), they name the parameter they would change (``name_change``: a cut
short or a clear under-pour makes them tilt more or pour longer, an over-pour pour shorter
or tilt less, by their own rule) and retry with that parameter changed by
``gain`` times the relative penalty. Leaf module: numpy and the level surface only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cbmc.robots.level_surface import LevelSurface

ONSET_MISJUDGED_RAD = math.radians(4.0)
"""The spread of where people expect the liquid (1 sigma), as robots.demonstrator."""
ALPHA_F_MISJUDGED_RAD = math.radians(3.0)
"""The spread of their guess of the final tilt (1 sigma)."""
CARRY_S = 2.5
"""How long they expect to need to bring the container over the moving target [s]."""
CHANGEABLE = ("alpha_rad", "omega_rad_s", "pour_time_s", "final_tilt_rad")


@dataclass(frozen=True)
class ProfileStyle:
    """One participant's habits (SI units)."""

    name: str
    over_onset_rad: float  # how far past the expected onset they start the pour
    omega_rad_s: float  # their tilt speed on a table at 0.3 rad/s
    pour_s_per_100ml: float  # their pour time habit
    amount_bias: float  # relative error of their sense of the amount (+: they think more)
    flow_margin_rad: float  # how much further than the still level says they tilt to pour
    hurry: float  # the share of what they think the window leaves that they use
    gain: float  # how strongly they correct after a failure
    impression_noise: float  # relative noise of what they see landed


PROFILE_PARTICIPANTS = (
    ProfileStyle("p1-careful", math.radians(8.0), 0.7, 1.6, 0.00, math.radians(10), 0.8, 0.8, 0.10),
    ProfileStyle("p2-quick", math.radians(14.0), 1.1, 1.2, -0.10, math.radians(12), 0.9, 1.0, 0.15),
    ProfileStyle("p3-high", math.radians(18.0), 0.9, 1.3, 0.10, math.radians(14), 0.85, 1.2, 0.15),
    ProfileStyle("p4-steady", math.radians(10.0), 0.8, 1.5, 0.05, math.radians(11), 0.8, 0.9, 0.10),
    ProfileStyle("p5-hasty", math.radians(20.0), 1.3, 1.0, -0.15, math.radians(16), 1.0, 1.4, 0.20),
    ProfileStyle("p6-slow", math.radians(6.0), 0.6, 1.8, 0.15, math.radians(8), 0.7, 0.7, 0.10),
)


@dataclass(frozen=True)
class Choice:
    """A pour as a participant chose it: the four parameters, in ``CHANGEABLE`` order."""

    alpha_rad: float
    omega_rad_s: float
    pour_time_s: float
    final_tilt_rad: float

    def values(self) -> tuple[float, float, float, float]:
        return (self.alpha_rad, self.omega_rad_s, self.pour_time_s, self.final_tilt_rad)


class ProfileDemonstrator:
    """One participant pouring tasks (p [ml], v [rad/s], volume [ml]) from one container."""

    def __init__(self, style: ProfileStyle, surface: LevelSurface, rng: np.random.Generator):
        self.style, self.surface, self.rng = style, surface, rng

    def choose(self, p_ml: float, v_rad_s: float, volume_ml: float, window_s: float) -> Choice:
        """Their first try at a task."""
        s, rng = self.style, self.rng
        onset = math.radians(self.surface.onset_deg(volume_ml * 1e-6))
        alpha = onset + s.over_onset_rad + ONSET_MISJUDGED_RAD * rng.normal()
        believed = min(p_ml * (1.0 + s.amount_bias), 0.95 * volume_ml)
        final = math.radians(self.surface.tilt_for_outflow_deg(volume_ml * 1e-6, believed * 1e-6))
        final += s.flow_margin_rad + ALPHA_F_MISJUDGED_RAD * rng.normal()
        final = max(final, alpha + math.radians(1.0))
        omega = s.omega_rad_s * math.sqrt(v_rad_s / 0.3) * (1.0 + 0.1 * rng.normal())
        omega = max(omega, 0.2)
        left = window_s - CARRY_S - alpha / omega
        habit = s.pour_s_per_100ml * p_ml / 100.0 * (1.0 + 0.15 * rng.normal())
        pour = max(0.2, min(habit, s.hurry * left))
        return Choice(alpha, omega, pour, final)

    def name_change(self, choice: Choice, penalty_ml: float, cut_short: bool) -> str:
        """The parameter they would change after a failure (paper 003 asked them)."""
        if cut_short:  # the target left before they were done: get the liquid out sooner
            return "alpha_rad" if self.rng.random() < 0.6 else "omega_rad_s"
        if penalty_ml > 0.0:  # too much: pour shorter, or tilt less far
            return "pour_time_s" if self.rng.random() < 0.6 else "final_tilt_rad"
        return "final_tilt_rad" if self.rng.random() < 0.5 else "pour_time_s"

    def retry(
        self, choice: Choice, p_ml: float, penalty_ml: float, cut_short: bool
    ) -> tuple[str, Choice]:
        """(the parameter they name, their next try) after a failed ``choice``: that
        parameter changed by ``gain`` x the penalty they perceive relative to p, the
        direction that pours more when short (or cut short), less when over."""
        s = self.style
        name = self.name_change(choice, penalty_ml, cut_short)
        seen = penalty_ml * (1.0 + s.impression_noise * self.rng.normal())
        relative = -seen / max(p_ml, 1.0)  # > 0: they want more out
        if cut_short:
            relative = abs(relative) + 0.1
        relative = float(np.clip(s.gain * relative, -0.5, 0.5))
        values = dict(zip(CHANGEABLE, choice.values(), strict=True))
        if name in ("alpha_rad", "final_tilt_rad"):
            values[name] *= 1.0 + 0.5 * relative  # a tilt changes the flow strongly
        else:
            values[name] *= 1.0 + relative
        values["final_tilt_rad"] = max(values["final_tilt_rad"], values["alpha_rad"])
        return name, Choice(**values)
