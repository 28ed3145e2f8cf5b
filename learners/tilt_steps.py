"""Paper 001's pour as a streamed skill: tilt to the onset, then discrete tilt steps, each
followed by a wait until the scale is still; the Q-matrix chooses each step and learns from
the scale after it (``cbmc.learners.qmatrix``).

``TiltStepSkill`` is a ``ScaleTiltSkill`` (the glass scene's scale, tared when the pour
phase begins; the tilt streamed through ``TiltStream`` into the QP). Stages:

1. onset: tilt at ``onset_rate_rad_s`` to the onset tilt for the volume in the bottle
   (``onset_rad``: a number or a function of the volume [ml], e.g. ``qmatrix.onset_tilt_rad``),
   or, with ``onset_rad=None``, probe for it as a demonstrator does: tilt at
   ``probe_rate_rad_s`` until the scale has seen ``probe_ml`` (``onset_found_rad`` keeps the
   tilt then: a demonstration's onset, what ``qmatrix.onset_tilt_rad`` is fitted to); then
   settle (below) without counting a step, so the first step starts from a still scale;
2. step: the step's action (the policy's ``choose(amount, goal)``, or ``fixed_action`` for a
   demonstration in steps of one size), tilted at ``step_rate_rad_s``;
3. settle: hold until the scale has moved less than ``still_ml`` over ``still_s`` (or for
   ``max_settle_s`` at most: a pour that still trickles is read then); the step poured the
   scale's change; the policy is updated with it (paper 001's online update);
4. back to 2 unless the policy's next step would pass the goal (or the goal is reached,
   or ``max_steps`` were taken, or the tilt would pass ``max_tilt_rad``): then back upright.
   With ``fine_steps=n`` (ours, beyond paper 001, whose finest step is 2 degrees) up to n
   finer steps come first while more than ``fine_min_ml`` is left: each a share of a
   2-degree step, ``policy.fine_share``, settled and read like the others; they are kept in
   ``fine_steps`` (amount before, share, amount poured) and do not update the Q-matrix.
   With ``top_up=True`` (ours, also beyond the paper) the pour ends instead by a slow tilt
   at ``top_up_rate_rad_s`` while the scale is watched, and the tilt back begins once it
   reads the goal less ``lag_ml``: what arrived after the tilt back began in the last
   top-up (the stream in the air, the scale's own lag), learned from pour to pour as the
   Q-matrix is (0 before the first; ``top_ups`` keeps (amount at the start, at the tilt
   back, lag used)).

``steps`` keeps every step as (amount before [ml], action index, amount poured [ml]): a
demonstration's steps are what ``qmatrix.reward_matrix`` learns from. Plain floats.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from typing import Any

from cbmc.learners.qmatrix import ACTIONS_DEG, QMatrixPolicy, state_of
from cbmc.learners.scale_skill import ScaleTiltSkill

BACK_RAD_S = 1.5
"""How fast the bottle goes back upright after the last step [rad/s]."""


class TiltStepSkill(ScaleTiltSkill):
    """See the module. ``goal_slack_ml``: how far past the goal a step may be predicted to
    land and still be taken."""

    def __init__(
        self,
        policy: QMatrixPolicy | None = None,
        onset_rad: float | Callable[[float], float] | None = 0.0,
        fixed_action: int | None = None,
        onset_rate_rad_s: float = 0.6,
        step_rate_rad_s: float = 0.4,
        still_ml: float = 0.5,
        still_s: float = 0.6,
        max_settle_s: float = 2.0,
        goal_slack_ml: float = 2.0,
        max_steps: int = 40,
        max_tilt_rad: float = math.radians(130.0),
        probe_rate_rad_s: float = 0.1,
        probe_ml: float = 1.0,
        fine_steps: int = 0,
        fine_min_ml: float = 1.5,
        top_up: bool = False,
        top_up_rate_rad_s: float = 0.01,
        **skill: Any,
    ) -> None:
        super().__init__(**skill)
        if policy is None and fixed_action is None:
            raise ValueError("TiltStepSkill needs a policy or a fixed action")
        if fixed_action is not None and not 0 <= fixed_action < len(ACTIONS_DEG):
            raise ValueError(f"fixed action {fixed_action}: use 0-{len(ACTIONS_DEG) - 1}")
        self.policy, self.onset_rad, self.fixed_action = policy, onset_rad, fixed_action
        self.onset_rate_rad_s, self.step_rate_rad_s = onset_rate_rad_s, step_rate_rad_s
        self.still_ml, self.still_s, self.goal_slack_ml = still_ml, still_s, goal_slack_ml
        self.max_settle_s = max_settle_s
        self.max_steps, self.max_tilt_rad = max_steps, max_tilt_rad
        self.probe_rate_rad_s, self.probe_ml = probe_rate_rad_s, probe_ml
        if fine_steps and policy is None:
            raise ValueError("fine steps are sized by a policy's Q-matrix")
        self.fine_steps_max, self.fine_min_ml = fine_steps, fine_min_ml
        if top_up and (policy is None or fine_steps):
            raise ValueError("a top-up ends a policy's pour, and not with fine steps as well")
        self.top_up, self.top_up_rate_rad_s = top_up, top_up_rate_rad_s
        self.lag_ml = 0.0
        self.top_ups: list[tuple[float, float, float]] = []
        self._last_ml = 0.0  # the scale's last reading of the pour (while tilting back)
        self.steps: list[tuple[float, int, float]] = []
        self.fine_steps: list[tuple[float, float, float]] = []
        self.onset_found_rad: float | None = None

    def begin_pour(self) -> None:
        if self._phase is None:
            return
        if self.top_ups and math.isfinite(self.top_ups[-1][1]):  # the last pour's top-up
            self.lag_ml = max(0.0, self._last_ml - self.top_ups[-1][1])  # what came after it
        self._stage, self.steps, self.onset_found_rad = "onset", [], None
        self.fine_steps, self._share, self.top_ups = [], None, []
        self._target, self._start_ml = 0.0, 0.0
        self._action: int | None = None
        self._recent: deque[float] = deque(maxlen=max(2, round(self.still_s * self.rate_hz)))

    def _onset(self) -> float:
        volume = self.context_["volume_ml"]
        return float(self.onset_rad(volume) if callable(self.onset_rad) else self.onset_rad)

    def _next_step(self, amount_ml: float) -> None:
        """Choose the next step from ``amount_ml`` in the glass, or go back."""
        goal = self.context_["v_desired_ml"]
        if self.fixed_action is not None:
            action = self.fixed_action
            stop = amount_ml >= goal
        else:
            assert self.policy is not None
            action = self.policy.choose(amount_ml, goal)
            predicted = self.policy.q[state_of(amount_ml, self.policy.edges), action]
            stop = amount_ml + max(predicted, 0.0) > goal + self.goal_slack_ml
        share = None
        if stop and len(self.fine_steps) < self.fine_steps_max:
            assert self.policy is not None
            if goal - amount_ml > self.fine_min_ml:
                share = self.policy.fine_share(amount_ml, goal)
            stop, action = share is None, 0
        if stop and self.top_up and not self.top_ups and len(self.steps) < self.max_steps:
            self.top_ups.append((amount_ml, math.nan, self.lag_ml))
            self._stage = "top-up"
            return
        degrees = ACTIONS_DEG[action] * (1.0 if share is None else share)
        target = self._stream.alpha_rad + math.radians(degrees)
        if stop or len(self.steps) >= self.max_steps or target > self.max_tilt_rad:
            self._stage = "back"
            return
        self._stage, self._target, self._start_ml, self._action = "step", target, amount_ml, action
        self._share = share

    def command(self, tilt_rad: float, volume_ml: float) -> float:
        dt, alpha = 1.0 / self.rate_hz, self._stream.alpha_rad
        if self._stage == "onset":
            if self.onset_rad is None:
                if volume_ml < self.probe_ml and alpha < self.max_tilt_rad:
                    return self.probe_rate_rad_s
                self.onset_found_rad = alpha
            else:
                onset = self._onset()
                if alpha < onset - 1e-9:
                    return min(self.onset_rate_rad_s, (onset - alpha) / dt)
            self._stage, self._settled_s, self._action = "settle", 0.0, None
            self._recent.clear()
        if self._stage == "step":
            if alpha < self._target - 1e-9:
                return min(self.step_rate_rad_s, (self._target - alpha) / dt)
            self._stage, self._settled_s = "settle", 0.0
            self._recent.clear()
        if self._stage == "top-up":
            goal = self.context_["v_desired_ml"]
            if volume_ml < goal - self.lag_ml and alpha < self.max_tilt_rad:
                return self.top_up_rate_rad_s
            start, _, lag = self.top_ups[-1]
            self.top_ups[-1] = (start, volume_ml, lag)
            self._stage = "back"
        if self._stage == "back":
            self._last_ml = volume_ml
        if self._stage == "settle":
            self._recent.append(volume_ml)
            self._settled_s += dt
            full = len(self._recent) == self._recent.maxlen
            still = full and max(self._recent) - min(self._recent) <= self.still_ml
            if still or self._settled_s >= self.max_settle_s:
                poured = volume_ml - self._start_ml
                if self._share is not None:  # a fine step: kept apart, no update
                    self.fine_steps.append((self._start_ml, self._share, poured))
                elif self._action is not None:  # after a step (not the onset)
                    self.steps.append((self._start_ml, self._action, poured))
                    if self.policy is not None:
                        self.policy.update(self._start_ml, self._action, poured)
                self._next_step(volume_ml)
            return 0.0
        return -BACK_RAD_S

    def fit_report(self) -> list[dict[str, Any]]:
        return [{"model": "TiltStepSkill", "steps": len(self.steps)}]
