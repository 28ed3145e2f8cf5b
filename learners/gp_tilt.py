"""Paper 001's comparison (Sec. 13): Gaussian-process regression of the tilt trajectory from
demonstrations, replayed against the scale.

``GPTiltTrajectory`` regresses the container's tilt [rad] on the share of the demonstration's
final amount that is in the glass (x = scale / final amount, in [0, 1]): paper 001 relates
"the gripper angle and the amount of liquid" (its Figs. 18-20). Only the samples from the
pour's onset on (the scale has seen ``onset_ml``) up to the largest tilt are used: before
the onset the tilt climbs at x = 0 and would pull the regression's start down; after the
largest tilt comes the tilt back, at x = 1, which would pull its end down. The kernel is
a constant times an RBF plus white noise (scikit-learn's ``GaussianProcessRegressor``,
hyperparameters by maximum likelihood); the posterior mean is cached on a grid of ``GRID``
points, so the 60 Hz path is one linear interpolation.

``GPTiltSkill`` (a ``ScaleTiltSkill``: the command goes through ``TiltStream`` into the QP)
follows it: the tilt target is the mean at x = scale / goal, reached at ``gain_1_s`` within
``max_rate_rad_s``; once the scale reads the goal it tilts back upright. It has no step and
no online update: the trajectory is what the demonstrations did. The tilt alone does not
know the fill: from a bottle less full than the demonstrations' the regressed start lies
below the onset, nothing pours and x never grows. With ``onsets`` (ours, beyond paper
001's GP) the regression is of the tilt past each demonstration's onset, and the skill
shifts it to start at the onset of its own fill (``onset_rad``: a function of the volume
[ml], e.g. ``qmatrix.onset_tilt_rad``, the Q-matrix's line): the smooth mean lies below the
demonstrations' steep start, so unshifted it would begin short of pouring.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from cbmc.learners.scale_skill import ScaleTiltSkill
from cbmc.learners.tilt_steps import BACK_RAD_S

GRID = 201
"""Points of x in [0, 1] the posterior mean is cached on."""
MAX_SAMPLES = 400
"""At most this many samples are regressed on (evenly thinned): exact GP costs O(n^3)."""


class GPTiltTrajectory:
    """Tilt [rad] over the share of the goal in the glass, from demonstrations."""

    def __init__(self, onset_ml: float = 1.0, seed: int = 0) -> None:
        self.onset_ml, self.seed = onset_ml, seed

    def fit(
        self,
        traces: Sequence[tuple[Sequence[float], Sequence[float]]],
        onsets_rad: Sequence[float] | None = None,
    ) -> GPTiltTrajectory:
        """``traces``: per demonstration (scale [ml], tilt [rad]) sampled over the pour;
        ``onsets_rad``: each one's onset tilt, to regress the tilt past it instead."""
        if onsets_rad is not None and len(onsets_rad) != len(traces):
            raise ValueError(f"{len(onsets_rad)} onsets for {len(traces)} demonstrations")
        from sklearn.gaussian_process import GaussianProcessRegressor
        from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel

        xs, ys = [], []
        for i, (scale, tilt) in enumerate(traces):
            scale, tilt = np.asarray(scale, dtype=float), np.asarray(tilt, dtype=float)
            if scale.shape != tilt.shape or scale.ndim != 1:
                raise ValueError("a trace needs scale and tilt samples of one length")
            final = float(scale[-1]) if scale.size else 0.0
            if final <= self.onset_ml:
                raise ValueError(f"a demonstration poured {final:.1f} ml: nothing to regress")
            before_back = np.arange(len(tilt)) <= int(np.argmax(tilt))
            poured = (scale >= self.onset_ml) & before_back
            xs.append(np.clip(scale[poured] / final, 0.0, 1.0))
            ys.append(tilt[poured] - (0.0 if onsets_rad is None else onsets_rad[i]))
        if not xs:
            raise ValueError("the GP needs one demonstration or more")
        x, y = np.concatenate(xs), np.concatenate(ys)
        keep = np.linspace(0, len(x) - 1, min(len(x), MAX_SAMPLES)).round().astype(int)
        kernel = ConstantKernel(0.5) * RBF(0.2, (0.02, 5.0)) + WhiteKernel(1e-3, (1e-6, 1.0))
        self.gp_ = GaussianProcessRegressor(kernel, normalize_y=True, random_state=self.seed)
        self.gp_.fit(x[keep, None], y[keep])
        self.grid_ = np.linspace(0.0, 1.0, GRID)
        self.mean_rad_ = self.gp_.predict(self.grid_[:, None])
        self.n_samples_, self.n_demos_ = int(len(keep)), len(xs)
        self.relative_ = onsets_rad is not None
        return self

    def tilt_rad(self, share: float) -> float:
        """The regressed tilt [rad] at ``share`` (clipped to [0, 1]) of the goal poured."""
        return float(np.interp(share, self.grid_, self.mean_rad_))

    def fit_report(self) -> dict[str, Any]:
        return {
            "model": "GPTiltTrajectory",
            "demonstrations": self.n_demos_,
            "samples": self.n_samples_,
            "kernel": str(self.gp_.kernel_),
            "past_the_onset": self.relative_,
            "tilt_at_start_deg": round(float(np.degrees(self.mean_rad_[0])), 2),
            "tilt_at_goal_deg": round(float(np.degrees(self.mean_rad_[-1])), 2),
        }


class GPTiltSkill(ScaleTiltSkill):
    """See the module."""

    def __init__(
        self,
        trajectory: GPTiltTrajectory,
        onset_rad: Callable[[float], float] | None = None,
        gain_1_s: float = 4.0,
        max_rate_rad_s: float = 0.4,
        **skill: Any,
    ) -> None:
        super().__init__(**skill)
        if gain_1_s <= 0.0 or max_rate_rad_s <= 0.0:
            raise ValueError("the GP skill's gain and rate must be positive")
        if trajectory.relative_ != (onset_rad is not None):
            raise ValueError("a GP of the tilt past the onset needs the onset, and only it")
        self.trajectory, self.gain_1_s, self.max_rate_rad_s = trajectory, gain_1_s, max_rate_rad_s
        self.onset_rad = onset_rad

    def begin_pour(self) -> None:
        self._back = False
        volume = self.context_["volume_ml"]
        self._offset_rad = (
            0.0
            if self.onset_rad is None
            else float(self.onset_rad(volume)) - self.trajectory.tilt_rad(0.0)
        )

    def command(self, tilt_rad: float, volume_ml: float) -> float:
        goal = self.context_["v_desired_ml"]
        if self._back or volume_ml >= goal:
            self._back = True
            return -BACK_RAD_S
        target = self._offset_rad + self.trajectory.tilt_rad(
            volume_ml / goal if goal > 0.0 else 1.0
        )
        error = target - self._stream.alpha_rad
        return float(np.clip(self.gain_1_s * error, -self.max_rate_rad_s, self.max_rate_rad_s))

    def fit_report(self) -> list[dict[str, Any]]:
        return [self.trajectory.fit_report()]
