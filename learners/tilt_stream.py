"""A commanded tilt rate turned into the bounds a pouring phase streams (channel ``tilt``).

The streamed pouring learners (paper 004's PHMM + GMR, ``cbmc.learners.tilt_gmr``; paper
000's peephole LSTM and its constant-velocity baselines, ``cbmc.learners.lstm``) each give
a tilt rate omega [rad/s] at their own rate. ``TiltStream`` is the one owner of what that
becomes in the QP: the commanded tilt alpha is omega integrated (0 .. ``MAX_TILT_RAD``), and

- the tilt rows (``cup-top-behind-bottom``, ``cup-top-above-bottom``: the cup's axis times
  its height h) = h (sin alpha, cos alpha) +- ``tolerance_m``;
- the lip rows (``cup-bottom-behind-<target>``, ``cup-bottom-left-<target>``; the target
  is the glass unless told, ``maker`` in paper 003's turntable frame): the
  cup's bottom placed so that its lip, the rim's lowest point, stays ``lip_short_m`` short
  of the target's centre along the direction the cup leans, as the demonstrators held it
  (``cbmc.robots.demonstrator``). From the cup's measured axis a (kinematics): u = the
  direction of a_xy + (sin 10 deg, 0) (a cup near upright: toward the glass, the frame's
  tilt direction), bottom - glass = -(lip_short_m + r cos alpha) u - h a_xy. (Near its
  joint limits the arm cannot keep the axis in the x-z plane: measured on paper 002's cup,
  it leaned 15 degrees sideways, and a lip row that assumed the x-z plane spilled 26 ml
  beside the glass.)
- the height row (``cup-bottom-above-<target>``), where the skill was given the container's
  ``LipHeight`` (``cbmc.learners.lip_height``): the bottom as low as lets the lip pour just
  over the rim with the wall clear of it; a frame that does not stream it keeps its height;
- the rotational velocity limits: +-(|omega| + ``rate_margin_rad_s``);
- the phase's wait: ``HOLD_WAIT_S`` while the pour runs (the phase cannot end by
  converging), 0.2 s once the learner says it is done, so the phase ends.

Parameters the running phase does not stream are left out. The arithmetic, at the skills' 60 Hz,
is one compiled kernel (``cbmc.learners.stream_kernels``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from cbmc.learners.base import StreamedValue
from cbmc.learners.lip_height import LipHeight

MAX_TILT_RAD = math.radians(150.0)
TILT_ROWS = ("cup-top-behind-bottom", "cup-top-above-bottom")


def stream_rows(target: str = "glass") -> tuple[str, ...]:
    """The parameters a pouring phase over ``target`` may stream, in the order ``values``
    gives them: the tilt rows, the lip rows, the height row, the rotational velocity
    limits, the wait."""
    lip = (f"cup-bottom-behind-{target}", f"cup-bottom-left-{target}")
    height = f"cup-bottom-above-{target}"
    return (*TILT_ROWS, *lip, height, "min-rot-velocity", "max-rot-velocity", "wait")


HEIGHT_ROW = 4  # the height row's place in ``stream_rows``
HOLD_WAIT_S = 3600.0  # the wait while a pour runs: the phase cannot end by converging
DONE_WAIT_S = 0.2  # the wait once the learner is done: the phase ends when the cup is still
LEAN_PRIOR = (math.sin(math.radians(10.0)), 0.0)
"""Added to the axis's horizontal part before it gives the lean's direction: the frame tilts
toward +x; a cup within a few degrees of upright leans any way its servos let it."""


class TiltStream:
    """The commanded tilt of one pouring phase and the bounds it gives (see the module)."""

    def __init__(
        self,
        height_m: float,
        lip_radius_m: float,
        tolerance_m: float = 0.002,
        rate_margin_rad_s: float = 0.2,
        lip_short_m: float = 0.025,
        target: str = "glass",
        lip_height: LipHeight | None = None,
    ) -> None:
        self.height_m, self.lip_radius_m = height_m, lip_radius_m
        self.rows = stream_rows(target)
        self.tolerance_m, self.rate_margin_rad_s = tolerance_m, rate_margin_rad_s
        self.lip_short_m, self.lip_height = lip_short_m, lip_height
        from cbmc.learners import stream_kernels  # numba, on the first stream

        self._kernels = stream_kernels
        self._bounds = stream_kernels.stream_bounds
        self.lean_x, self.lean_y = LEAN_PRIOR
        self._geometry = np.zeros(len(stream_kernels.STREAM))  # begin() fills it
        self._out = np.zeros(stream_kernels.STREAM_OUT)
        self._no_lip = np.zeros(0)
        self.dt_s = 0.0
        self.keys: tuple[str | None, ...] = (None,) * len(self.rows)
        self._pairs: tuple[tuple[str, int], ...] = ()
        self._limits: tuple[tuple[str, int], ...] = ()
        self._lip = self._no_lip
        self._descent_m_s = 0.0
        self.alpha_rad, self.omega_rad_s = 0.0, 0.0
        self.axis = [0.0, 0.0, 1.0]
        self.done = False

    def begin(self, name: str, streamed: Mapping[str, str], channel: str) -> bool:
        """A phase begins: upright, nothing commanded yet. True if it streams parameters on
        ``channel`` (a pouring phase); its parameters are then the ones ``values`` gives."""
        mine = {p for p, ch in streamed.items() if ch == channel}
        self.keys = tuple(f"{name}/{row}" if f"{name}/{row}" in mine else None for row in self.rows)
        self._geometry = np.array([getattr(self, k) for k in self._kernels.STREAM])
        if self.lip_height is not None:
            self.lip_height.reset()
        height = self.lip_height if self.keys[HEIGHT_ROW] is not None else None
        slots = [
            (key, k)
            for k, key in enumerate(self.keys)
            if key is not None and (k != HEIGHT_ROW or height is not None)
        ]  # where ``stream_bounds`` writes each: (low, high) at 2k for the rows, then one each
        self._pairs = tuple((key, 2 * k) for key, k in slots if k <= HEIGHT_ROW)
        self._limits = tuple((key, k + HEIGHT_ROW + 1) for key, k in slots if k > HEIGHT_ROW)
        self._lip = self._no_lip if height is None else height.numbers  # empty: no height row
        self._descent_m_s = 0.0 if height is None else height.descent_m_s
        self.alpha_rad, self.omega_rad_s, self.done = 0.0, 0.0, False
        self.axis = [0.0, 0.0, 1.0]
        return bool(mine)

    def observe_axis(self, axis: list[float]) -> None:
        """The cup's measured axis (world, unit), kept unless a sample is broken."""
        if math.isfinite(sum(axis)):
            self.axis = axis

    def advance(self, omega_rad_s: float, dt_s: float) -> float:
        """Command ``omega_rad_s`` for ``dt_s``; returns the commanded tilt alpha [rad]."""
        self.omega_rad_s, self.dt_s = omega_rad_s, dt_s
        self.alpha_rad = min(max(self.alpha_rad + omega_rad_s * dt_s, 0.0), MAX_TILT_RAD)
        return self.alpha_rad

    def values(self) -> dict[str, StreamedValue]:
        """The streamed parameters of the running phase for the present command (computed
        by ``cbmc.learners.stream_kernels.stream_bounds``)."""
        ax, ay, az = self.axis
        self._bounds(
            self._out,
            self._geometry,
            self._lip,
            ax,
            ay,
            az,
            self.alpha_rad,
            self.omega_rad_s,
            DONE_WAIT_S if self.done else HOLD_WAIT_S,
            self._descent_m_s * self.dt_s,
        )
        out = self._out.tolist()
        values: dict[str, StreamedValue] = {key: (out[k], out[k + 1]) for key, k in self._pairs}
        for key, k in self._limits:
            values[key] = out[k]
        return values
