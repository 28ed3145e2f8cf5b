"""Paper 003's pour as four numbers, and the streamed skill that pours it.

A pour onto the moving target is the tilt profile paper 003 extracts from every
demonstration (its Sec. 3, Fig. 3a): tilt the container from upright at the angular velocity
omega until the initial tilt alpha, at which the pour begins; pour for t_p, the tilt going
on from alpha to the final tilt alpha_f at a constant rate (the level falls, so people tilt
on); then tilt back upright at ``BACK_RAD_S`` (paper 003: the pour ends when the tilt rate
rises above 30 deg/s back to vertical). ``TiltProfile`` holds the numbers (SI units: rad,
rad/s, s); ``TiltProfileSkill`` pours one as a streamed learner: every update it advances the
commanded tilt along the profile, and ``cbmc.learners.tilt_stream.TiltStream`` turns it into
the tilt rows, lip rows and rotational velocity limits of the frame's pouring phase, so the
QP keeps the lip over the (moving) target while the profile runs. It reads only the cup's
measured axis (kinematics) and the clock; no scale. A profile may also be chosen when the pour
begins (``plan``), from the time the robot knows is left then.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import astuple, dataclass
from typing import Any

import numpy as np

from cbmc.learners.base import Sensors, StreamedValue, sensor
from cbmc.learners.scale_skill import ScaleTiltSkill
from cbmc.learners.tilt_stream import MAX_TILT_RAD

PARAMETERS = ("alpha_rad", "omega_rad_s", "pour_time_s", "final_tilt_rad")
"""Paper 003's parameters (alpha, omega, t_p, alpha_f), in ``TiltProfile``'s order."""
BACK_RAD_S = 2.5
"""How fast the cup is tilted back upright after the pour [rad/s] (as the demonstrators of
``cbmc.robots.demonstrator`` jerk it back)."""


@dataclass(frozen=True)
class TiltProfile:
    """alpha [rad], omega [rad/s], t_p [s], alpha_f [rad] (see the module)."""

    alpha_rad: float
    omega_rad_s: float
    pour_time_s: float
    final_tilt_rad: float

    def __post_init__(self) -> None:
        values = astuple(self)
        if not all(math.isfinite(v) for v in values):
            raise ValueError(f"a tilt profile needs finite numbers, got {values}")
        if (
            not 0.0 < self.alpha_rad <= MAX_TILT_RAD
            or not 0.0 < self.final_tilt_rad <= MAX_TILT_RAD
        ):
            raise ValueError(
                f"tilts must lie in (0, {math.degrees(MAX_TILT_RAD):.0f}] deg, got "
                f"alpha {math.degrees(self.alpha_rad):.1f}, "
                f"alpha_f {math.degrees(self.final_tilt_rad):.1f}"
            )
        if self.omega_rad_s <= 0.0 or self.pour_time_s < 0.0:
            raise ValueError(
                f"omega must be > 0 and t_p >= 0, got {self.omega_rad_s}, {self.pour_time_s}"
            )

    def array(self) -> np.ndarray:
        return np.array(astuple(self), dtype=float)

    @classmethod
    def of(cls, values: Any) -> TiltProfile:
        """From four numbers in ``PARAMETERS`` order, the tilts clipped into their range and
        omega, t_p kept positive (what a search or a refinement proposes may stray)."""
        a, w, t, f = (float(v) for v in values)
        low = math.radians(1.0)
        return cls(
            min(max(a, low), MAX_TILT_RAD),
            max(w, 0.05),
            max(t, 0.0),
            min(max(f, low), MAX_TILT_RAD),
        )

    def to_dict(self) -> dict[str, float]:
        return dict(zip(PARAMETERS, astuple(self), strict=True))


class TiltProfileSkill(ScaleTiltSkill):
    """Pours ``profile`` (set before the episode, or by ``set_profile``) in the phase that
    streams channel ``tilt`` over ``target`` (the suffix of its lip rows' names: ``maker`` in
    motionframes/pour-turntable.yaml). With ``plan`` the profile is chosen when the pour
    begins: ``plan`` gets the sensed time then [s] (the episode's clock) and returns it."""

    uses_scale = False

    def __init__(
        self,
        profile: TiltProfile | None = None,
        target: str = "maker",
        plan: Callable[[float], TiltProfile] | None = None,
        **skill: Any,
    ) -> None:
        super().__init__(target=target, **skill)
        self.profile, self.plan = profile, plan

    def set_profile(self, profile: TiltProfile) -> None:
        self.profile = profile

    def reset(self, context: Any) -> None:
        super().reset(context)
        self.poured_through = False  # the profile reached its tilt-back (not cut short)

    def begin_pour(self) -> None:
        if self._phase is not None:  # the pouring phase (not the phases around it)
            self._stage, self._poured_s, self._planned = "tilt", 0.0, False

    def update(self, sensors: Sensors) -> dict[str, StreamedValue]:
        if self._phase is not None and self.plan is not None and not self._planned:
            self.profile, self._planned = self.plan(float(sensor(sensors, "time_s"))), True
        return super().update(sensors)

    def command(self, tilt_rad: float, volume_ml: float) -> float:
        """The profile's tilt rate now (the stage follows the commanded tilt, not the
        measured one: the profile is a plan in time)."""
        if self.profile is None:
            raise ValueError("TiltProfileSkill has no profile: set_profile() before the episode")
        p, dt = self.profile, 1.0 / self.rate_hz
        alpha = self._stream.alpha_rad
        if self._stage == "tilt":
            if alpha < p.alpha_rad - 1e-9:
                return min(p.omega_rad_s, (p.alpha_rad - alpha) / dt)
            self._stage = "pour"
        if self._stage == "pour":
            if self._poured_s < p.pour_time_s - 1e-9:
                self._poured_s += dt
                return (p.final_tilt_rad - p.alpha_rad) / max(p.pour_time_s, dt)
            self._stage, self.poured_through = "back", True
        return -BACK_RAD_S  # at full rate to upright (the stream holds the tilt at 0)

    def fit_report(self) -> list[dict[str, Any]]:
        return [{"model": "TiltProfileSkill", **(self.profile.to_dict() if self.profile else {})}]
