"""Paper 000's baseline (Table II): tilt at a constant rate until the scale reads the volume
wanted, then back at a constant rate until upright.

The paper's two: omega_1 = 20 deg/s forward, -30 deg/s back (``forward_deg_s``,
``backward_deg_s``), and omega_2 = 5 / -7.5 deg/s (registry name ``constant-velocity-slow``).
Nothing is learned (``fit`` keeps nothing); the command passes through the QP like any
streamed skill's (``cbmc.learners.scale_skill``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from cbmc.learners.scale_skill import ScaleTiltSkill


class ConstantVelocityPour(ScaleTiltSkill):
    """Forward at ``forward_deg_s`` until the glass holds v_desired, then back at
    ``backward_deg_s`` (a magnitude) until upright."""

    def __init__(
        self, forward_deg_s: float = 20.0, backward_deg_s: float = 30.0, **skill: Any
    ) -> None:
        super().__init__(**self.held_low(skill))  # held as the LSTM is (Table II's comparison)
        if forward_deg_s <= 0.0 or backward_deg_s <= 0.0:
            raise ValueError("forward_deg_s and backward_deg_s must be > 0")
        self.forward_deg_s, self.backward_deg_s = forward_deg_s, backward_deg_s

    def fit(self, sequences: Sequence[Any] = ()) -> ConstantVelocityPour:
        """Nothing to learn: the baseline's rates are its parameters."""
        return self

    def begin_pour(self) -> None:
        self._back = False

    def command(self, tilt_rad: float, volume_ml: float) -> float:
        if volume_ml >= self.context_["v_desired_ml"]:
            self._back = True
        if self._back:
            return -math.radians(self.backward_deg_s)
        return math.radians(self.forward_deg_s)

    def fit_report(self) -> list[dict[str, Any]]:
        return [
            {
                "model": "constant velocity",
                "forward_deg_s": self.forward_deg_s,
                "backward_deg_s": -self.backward_deg_s,
            }
        ]


class SlowConstantVelocityPour(ConstantVelocityPour):
    """Paper 000's omega_2 baseline: 5 deg/s forward, 7.5 deg/s back."""

    def __init__(self, forward_deg_s: float = 5.0, backward_deg_s: float = 7.5, **skill: Any):
        super().__init__(forward_deg_s, backward_deg_s, **skill)
