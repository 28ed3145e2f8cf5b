"""Paper 000's pouring skill as a streamed learner: the peephole LSTM's tilt rate from the
tilt and the scale (``cbmc evaluate --learner lstm``, ``cbmc practice``).

At the model's 60 Hz the loop calls ``update``; ``ScaleTiltSkill`` reads theta_t (the
cup's measured tilt) and v_t (the scale, tared at the pour's start), this class steps the
network (``cbmc.learners.lstm.PeepholeCell``, numpy, no torch) on x_t = [theta_t, v_t, h,
kappa, v_initial, v_desired] (eq. 9: h, kappa, v_initial from the context of the held
container, v_desired the goal) and its omega_t becomes the tilt's bounds in the QP (held
between updates by the loop). ``fit`` trains in torch (``cbmc.learners.lstm_training``:
the ``lstm`` extra); ``from_weights`` runs a weights file without it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from cbmc.learners.lstm import PeepholeCell, PeepholeWeights, load_weights
from cbmc.learners.scale_skill import ScaleTiltSkill
from cbmc.learners.sequence_set import Pour

FINISH_SHARE = 0.5
"""The skill brings the cup upright itself once the network's tilt back has passed half of
its largest tilt (``ScaleTiltSkill``'s ``finish_share``): closed loop, the network's tilt
back can stop short of upright and drift (a pour of M0's stood tilted 0.4 rad for 30 s,
its pour over, until the 40 s limit: docs/results/lstm/finish/finish.json)."""


class PouringLSTM(ScaleTiltSkill):
    """The peephole LSTM pouring skill (see the module); ``training``: keyword arguments of
    ``cbmc.learners.lstm_training.TrainingSettings`` for ``fit``; ``goal_offset_ml``: the
    network is asked for v_desired - this [ml] (ours, beyond paper 000: a model that pours
    too much by the same amount everywhere, as weighed by the scale over its practice pours,
    ``cbmc.runner.practice.goal_offset_ml``, is asked for that much less; 0: the paper's)."""

    def __init__(
        self,
        relabel: bool = True,
        training: dict[str, Any] | None = None,
        goal_offset_ml: float = 0.0,
        **skill: Any,
    ):
        skill.setdefault("finish_share", FINISH_SHARE)
        super().__init__(**self.held_low(skill))
        if not math.isfinite(goal_offset_ml):
            raise ValueError(f"goal_offset_ml must be finite, not {goal_offset_ml}")
        self.relabel = relabel
        self.training = dict(training or {})
        self.goal_offset_ml = float(goal_offset_ml)

    @classmethod
    def from_weights(cls, path: str | Path, **skill: Any) -> PouringLSTM:
        """The skill running the weights in ``path`` (``cbmc.learners.lstm.save_weights``);
        a calibrated model's offset (``cbmc.runner.practice.calibrate``: its provenance's
        ``calibration.goal_offset_ml``) is its ``goal_offset_ml`` unless ``skill`` gives one."""
        weights = load_weights(path)
        calibration = weights.provenance.get("calibration", {})
        skill.setdefault("goal_offset_ml", float(calibration.get("goal_offset_ml", 0.0)))
        learner = cls(**skill)
        learner.weights_ = weights
        return learner

    def fit(self, sequences: Sequence[Pour]) -> PouringLSTM:
        """Train from scratch on the pours (torch needed)."""
        from cbmc.learners.lstm_training import TrainingSettings, pour_arrays, train

        arrays = [pour_arrays(p, self.relabel) for p in sequences]
        self.weights_, self.report_ = train(arrays, TrainingSettings(**self.training))
        return self

    def begin_pour(self) -> None:
        weights: PeepholeWeights = self.weights_
        if getattr(self, "_cell_of", None) is not weights:
            self._cell, self._cell_of = PeepholeCell(weights), weights
        self._cell.reset()
        c = self.context_
        asked = max(c["v_desired_ml"] - self.goal_offset_ml, 0.0)
        self._setting = (c["cup_height_m"], c["kappa_1_m"], c["volume_ml"], asked)

    def command(self, tilt_rad: float, volume_ml: float) -> float:
        return self._cell.step_floats((tilt_rad, volume_ml, *self._setting))

    def fit_report(self) -> list[dict[str, Any]]:
        report = getattr(self, "report_", {})
        return [
            {
                "model": "peephole LSTM",
                "hidden": self.weights_.hidden,
                "provenance": self.weights_.provenance,
                **{k: v for k, v in report.items() if k != "history"},
            }
        ]
