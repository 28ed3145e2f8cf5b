"""A streamed pouring skill that reads the container's tilt and the scale under the glass
and commands the tilt rate: the frame of paper 000's LSTM, its constant-velocity baselines
(Table II) and any skill of that kind.

``ScaleTiltSkill`` owns what every such skill does around its rule: the context (the held
container and what to pour), the phase it pours in (parameters streamed on ``channel``),
reading the sensors at ``rate_hz`` (the tilt theta [rad] from the cup's measured axis, the
volume in the glass v [ml] from the scale, tared when the phase begins, with the liquid's
density), the bounds the command becomes (``cbmc.learners.tilt_stream.TiltStream``) and the
pour's end: done once the commanded tilt has passed ``pour_tilt_rad`` and come back within
``done_tilt_rad`` of upright (the phase's wait then ends it). With ``finish_share`` the
rule's tilt back counts once the commanded tilt has come back below that share of its
largest: the skill then brings the cup upright itself at ``RETURN_RAD_S`` (a learned rule
whose tilt back stops short of upright, beyond where its demonstrations ended, would
otherwise hold the cup tilted, its pour over, until the phase times out). With ``pour_low``
the cup's bottom height is streamed too, the lip held just over the rim (``SHAPE``).
With ``surge_guard`` the command passes ``cbmc.learners.surge_guard.SurgeGuard`` (the
wrist F/T's weight caps the tilt after a surge); with ``stream_guard``,
``cbmc.learners.stream_guard.StreamGuard`` (the tilt held where the wetted arc of the lip,
hence the stream, stays within ``stream_reach_share`` of the glass's radius of its axis;
told ``GEOMETRY``). A subclass gives the rule,
``command(tilt_rad, volume_ml) -> omega`` [rad/s], and ``begin_pour()`` to reset its state.
A broken sample (NaN) holds the last values. A skill that pours by time and tilt alone
(``uses_scale = False``: paper 003's tilt profile onto the turntable, where no scale is)
gets NaN for the volume and runs in scenes without one. Plain floats.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from cbmc.learners.base import Sensors, StreamedValue, sensor
from cbmc.learners.lip_height import LipHeight
from cbmc.learners.stream_guard import REACH_SHARE, StreamGuard
from cbmc.learners.surge_guard import SurgeGuard
from cbmc.learners.tilt_stream import TiltStream

RETURN_RAD_S = -1.0
"""The tilt rate [rad/s] at which a skill with ``finish_share`` brings the cup upright once
its rule has begun the tilt back (the demonstrators tilt back faster than 1 rad/s)."""

CONTEXT = (
    "cup_height_m",
    "lip_radius_m",
    "kappa_1_m",
    "volume_ml",
    "v_desired_ml",
    "density_kg_m3",
)
"""What a skill is told before an episode (``cbmc.runner.drinks.learner_context`` and the
goal): the container's height [m], lip radius [m], curvature 2 / d [1/m], the volume in it
and the volume wanted [ml], the liquid's density [kg/m^3]."""

SHAPE = ("outer_radius_m", "shoulder_m")
"""What a skill may also be told of the container [m] (``cbmc.runner.drinks.learner_context``
gives both): a skill with ``pour_low``, told them, in a frame that streams the pour's
height row, holds the cup as low as ``cbmc.learners.lip_height.LipHeight`` lets it (else
the frame's height holds)."""

LOW_POUR: dict[str, Any] = {"pour_low": True, "lip_short_m": 0.01}
"""How paper 000's skills (``PouringLSTM``, ``ConstantVelocityPour``) hold the cup unless
told otherwise: as low as ``LipHeight`` lets, the lip 1 cm short of the glass's centre (as
the demonstrators aim it). With the lip 2.5 cm short, the base's default, M0's Table I
pours spilled 1.9-5.9x as much (docs/results/lstm/lip-short-1cm.json)."""


GEOMETRY = ("inner_wall", "glass_radius_m")
"""What a skill with ``stream_guard`` must be told (``cbmc.runner.drinks.learner_context``
gives both): the held container's inner wall ((z, r) points [m], floor to lip) and the
receiving glass's inner radius [m]."""


class ScaleTiltSkill:
    """Base of the tilt-and-scale pouring skills (see the module)."""

    rate_hz: float
    uses_scale: bool = True

    def __init__(
        self,
        channel: str = "tilt",
        rate_hz: float = 60.0,
        tolerance_m: float = 0.002,
        rate_margin_rad_s: float = 0.2,
        lip_short_m: float = 0.025,
        pour_tilt_rad: float = math.radians(10.0),
        done_tilt_rad: float = math.radians(3.0),
        target: str = "glass",
        finish_share: float | None = None,
        pour_low: bool = False,
        surge_guard: bool = False,
        stream_guard: bool = False,
        stream_reach_share: float = REACH_SHARE,
    ) -> None:
        self.channel, self.rate_hz, self.target = channel, rate_hz, target
        self.tolerance_m, self.rate_margin_rad_s, self.lip_short_m = (
            tolerance_m,
            rate_margin_rad_s,
            lip_short_m,
        )
        self.pour_tilt_rad, self.done_tilt_rad = pour_tilt_rad, done_tilt_rad
        if finish_share is not None and not 0.0 < finish_share < 1.0:
            raise ValueError(f"finish_share must lie in (0, 1), not {finish_share}")
        self.finish_share, self.pour_low = finish_share, pour_low
        self.guard = SurgeGuard() if surge_guard else None
        self.stream_guard = StreamGuard(stream_reach_share) if stream_guard else None
        self._phase: str | None = None

    @staticmethod
    def held_low(skill: dict[str, Any]) -> dict[str, Any]:
        """``skill`` (keyword arguments) with ``LOW_POUR``'s values where it gives none."""
        return {**LOW_POUR, **skill}

    # -- what a subclass gives -----------------------------------------------------------
    def begin_pour(self) -> None:
        """A pour begins (the state of the rule back to its start)."""

    def command(self, tilt_rad: float, volume_ml: float) -> float:
        """The tilt rate [rad/s] for the measured tilt and the volume in the glass."""
        raise NotImplementedError

    # -- the streamed learner's protocol -------------------------------------------------
    def reset(self, context: Mapping[str, Any]) -> None:
        """A new episode: the container and the goal (``CONTEXT``) from ``context``."""
        missing = [k for k in CONTEXT if k not in context]
        if missing:
            raise ValueError(f"the context must give {', '.join(missing)}")
        values = {k: float(context[k]) for k in CONTEXT}
        bad = [k for k, v in values.items() if not math.isfinite(v) or v < 0.0]
        if bad or values["density_kg_m3"] <= 0.0:
            raise ValueError(f"the context's {', '.join(bad or ['density_kg_m3'])} must be >= 0")
        self.context_ = values
        self._shape = tuple(float(context[k]) for k in SHAPE if k in context)
        if len(self._shape) not in (0, len(SHAPE)) or not all(
            math.isfinite(v) and v > 0.0 for v in self._shape
        ):
            raise ValueError(f"the context's {' and '.join(SHAPE)} must both be > 0 if given")
        missing = [k for k in GEOMETRY if k not in context]
        if self.stream_guard is not None and missing:
            raise ValueError(f"the stream guard must be told {' and '.join(missing)}")
        self._geometry = tuple(context[k] for k in GEOMETRY) if not missing else None
        self._phase = None
        if self.guard is not None:
            self.guard.begin(values["density_kg_m3"])

    def begin_phase(self, name: str, streamed: Mapping[str, str]) -> None:
        """A phase begins: the pour if it streams parameters on this channel."""
        c = self.context_
        height = None
        if self.pour_low and self._shape:
            outer, shoulder = self._shape
            height = LipHeight.of(
                c["cup_height_m"], c["lip_radius_m"], c["kappa_1_m"], outer, shoulder
            )
        self._stream = TiltStream(
            c["cup_height_m"],
            c["lip_radius_m"],
            self.tolerance_m,
            self.rate_margin_rad_s,
            self.lip_short_m,
            self.target,
            height,
        )
        self._phase = name if self._stream.begin(name, streamed, self.channel) else None
        self._tare_kg: float | None = None
        self._tilted, self._returning, self._peak_rad = False, False, 0.0
        if self.guard is not None and self._phase is not None:
            self.guard.begin(c["density_kg_m3"])  # its surges stay readable after the pour
        if self.stream_guard is not None and self._phase is not None:
            wall, glass_radius = self._geometry
            self.stream_guard.begin(wall, c["volume_ml"], float(glass_radius), self.lip_short_m)
        self.begin_pour()

    def update(self, sensors: Sensors) -> dict[str, StreamedValue]:
        if self._phase is None:
            return {}
        rotation = np.asarray(sensor(sensors, "cup_rotation"), dtype=float)
        axis = rotation[:, 2].tolist()
        scale = sensor(sensors, "scale_kg") if self.uses_scale else 0.0
        scale_kg = math.nan if scale is None else float(scale)
        if not (math.isfinite(sum(axis)) and math.isfinite(scale_kg)):
            return {}  # a broken sample: hold the last values
        self._stream.observe_axis(axis)
        if self._tare_kg is None:
            self._tare_kg = scale_kg
        tilt = math.acos(min(max(axis[2], -1.0), 1.0))
        volume = (
            (scale_kg - self._tare_kg) / self.context_["density_kg_m3"] * 1e6
            if self.uses_scale
            else math.nan
        )
        if self._returning:
            omega = RETURN_RAD_S
        else:
            omega = float(self.command(tilt, volume))
            if not math.isfinite(omega):
                omega = 0.0  # a rule that breaks holds the tilt
        if self.stream_guard is not None:
            now = float(sensor(sensors, "time_s"))
            omega = self.stream_guard.command(now, tilt, volume, omega)
        if self.guard is not None:
            omega = self.guard.command(sensors, tilt, omega)
        alpha = self._stream.advance(omega, 1.0 / self.rate_hz)
        self._peak_rad = max(self._peak_rad, alpha)
        if alpha >= self.pour_tilt_rad:
            self._tilted = True
        share = self.finish_share
        if self._tilted and share is not None and alpha < share * self._peak_rad:
            self._returning = True
        if self._tilted and alpha <= self.done_tilt_rad:
            self._stream.done = True
        return self._stream.values()

    def fit_report(self) -> list[dict[str, Any]]:
        return [{"model": type(self).__name__}]
