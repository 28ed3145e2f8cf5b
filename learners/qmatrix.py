"""Paper 001's reward matrix and Q-matrix of discrete tilt steps, on plain arrays (the
groundwork of issue 18: the streamed skill, the glass scene's runner and the GP comparison
are not built yet).

The robot tilts the bottle in steps of ``ACTIONS_DEG`` (2-8 degrees, paper 001 Sec. 5); the
state is the amount already in the receiving cup, in ``states`` bins of the cup's capacity
(paper 001: the amount after each 2-degree step of a demonstration); the reward of an
action in a state is the amount it pours [ml] (paper 001 Sec. 10).

- ``reward_matrix(steps, edges)``: from demonstrations, each a list of (amount in the cup
  before the step [ml], action index, amount the step poured [ml]): the mean amount per
  (state, action) seen, ``NOT_ALLOWED`` (-100, as the paper) where none was.
- ``estimated_reward_matrix(two_deg, three_deg)``: Approach II, two demonstrations (2 and 3
  degrees) and paper 001's Table 4 for the rest: 4 deg = 2[i] + 2[i+1], 6 deg = the sum of
  three, 8 deg = of four consecutive 2-degree rewards, 5 and 7 deg the means of their
  neighbours; ``NOT_ALLOWED`` where the sums run past the demonstration.
- ``QMatrixPolicy``: the Q-matrix, initialised from a reward matrix; ``choose(amount,
  goal)`` the action whose predicted pour comes nearest to the goal without passing it
  (the smallest step once none fits); ``update(amount, action, poured)`` the online update
  from the scale after each step (paper 001 Sec. 11: where the actual amount differs from
  the predicted by more than ``threshold_ml``, the entry moves toward it by
  ``learning_rate``; 1.0 replaces it, as the paper's updated tables show).
- ``QMatrixPolicy.fine_share(amount, goal)`` (ours): the share of a 2-degree step that the
  Q-matrix predicts pours the rest, for a last step finer than paper 001's 2 degrees.
- ``onset_tilt_rad(volume_ml)``: the initial tilt at which the pour begins, from the bottle's
  fill, a straight line through the demonstrations' onsets (paper 001: "depending on the
  initial amount of liquid in a bottle the algorithm determines the initial tilt angle").
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

ACTIONS_DEG = (2, 3, 4, 5, 6, 7, 8)
"""Paper 001's tilt steps [deg]."""
NOT_ALLOWED = -100.0
"""A reward matrix's mark of an action that is not allowed in a state (paper 001)."""

Step = tuple[float, int, float]
"""One step of a demonstration: amount in the cup before [ml], action index, amount poured."""


def state_of(amount_ml: float, edges: np.ndarray) -> int:
    """The state (bin) of an amount in the cup: ``edges`` are the bins' upper edges [ml]."""
    return int(min(np.searchsorted(edges, amount_ml, side="right"), len(edges) - 1))


def reward_matrix(demonstrations: Sequence[Sequence[Step]], edges: Sequence[float]) -> np.ndarray:
    """(states, actions) mean amount poured [ml] per state and action over the steps seen,
    ``NOT_ALLOWED`` where no step was."""
    edges = np.asarray(edges, dtype=float)
    total = np.zeros((len(edges), len(ACTIONS_DEG)))
    count = np.zeros_like(total)
    for steps in demonstrations:
        for amount, action, poured in steps:
            if not 0 <= action < len(ACTIONS_DEG):
                raise ValueError(f"action index {action}: use 0-{len(ACTIONS_DEG) - 1}")
            s = state_of(amount, edges)
            total[s, action] += poured
            count[s, action] += 1
    out = np.full_like(total, NOT_ALLOWED)
    seen = count > 0
    out[seen] = total[seen] / count[seen]
    return out


def estimated_reward_matrix(two_deg: Sequence[float], three_deg: Sequence[float]) -> np.ndarray:
    """Approach II (paper 001 Table 4): ``two_deg[i]``, ``three_deg[i]`` the amounts the i-th
    2- and 3-degree steps of the two demonstrations poured [ml]; one state per 2-degree step."""
    r2 = np.asarray(two_deg, dtype=float)
    k = len(r2)
    out = np.full((k, len(ACTIONS_DEG)), NOT_ALLOWED)
    out[:, 0] = r2
    r3 = np.asarray(three_deg, dtype=float)[:k]
    out[: len(r3), 1] = r3

    def run_sum(n: int) -> np.ndarray:
        """The sum of n consecutive 2-degree rewards from each state (NaN past the end)."""
        sums = np.full(k, np.nan)
        for i in range(k - n + 1):
            sums[i] = r2[i : i + n].sum()
        return sums

    four, six, eight = run_sum(2), run_sum(3), run_sum(4)
    for column, values in ((2, four), (4, six), (6, eight)):
        out[~np.isnan(values), column] = values[~np.isnan(values)]
    for column, (a, b) in ((3, (four, six)), (5, (six, eight))):
        both = ~np.isnan(a) & ~np.isnan(b)
        out[both, column] = 0.5 * (a[both] + b[both])
    return out


@dataclass
class QMatrixPolicy:
    """The Q-matrix over ``edges`` (the states' upper edges [ml]), initialised from a reward
    matrix, choosing tilt steps and updated online from the scale (see the module)."""

    rewards: np.ndarray
    edges: np.ndarray
    threshold_ml: float = 2.0
    learning_rate: float = 1.0
    updates: list[tuple[int, int, float, float]] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.q = np.array(self.rewards, dtype=float)
        self.edges = np.asarray(self.edges, dtype=float)
        if self.q.shape != (len(self.edges), len(ACTIONS_DEG)):
            raise ValueError(
                f"a reward matrix of {len(self.edges)} states x {len(ACTIONS_DEG)} actions "
                f"expected, got {self.q.shape}"
            )
        if not 0.0 < self.learning_rate <= 1.0:
            raise ValueError(f"learning rate {self.learning_rate} must lie in (0, 1]")

    def choose(self, amount_ml: float, goal_ml: float) -> int:
        """The action index for ``amount_ml`` in the cup and ``goal_ml`` wanted: the allowed
        action whose predicted pour lands nearest to the goal without passing it; the
        smallest allowed one when every one passes it."""
        row = self.q[state_of(amount_ml, self.edges)]
        allowed = np.flatnonzero(row > NOT_ALLOWED)
        if not len(allowed):
            return 0
        left = goal_ml - amount_ml
        fits = allowed[row[allowed] <= left]
        if len(fits):
            return int(fits[np.argmax(row[fits])])
        return int(allowed[np.argmin(row[allowed])])

    def fine_share(self, amount_ml: float, goal_ml: float) -> float | None:
        """Ours, beyond paper 001: the share of a 2-degree step predicted to pour what is left
        to the goal (the state's 2-degree reward scaled by the angle: a step from a still
        pour tips out a wedge that grows with it), in (0, 1]; None where the state has no
        2-degree reward or nothing is left."""
        reward = float(self.q[state_of(amount_ml, self.edges), 0])
        left = goal_ml - amount_ml
        if reward <= 0.0 or left <= 0.0:
            return None
        return min(1.0, left / reward)

    def update(self, amount_ml: float, action: int, poured_ml: float) -> bool:
        """After a step from ``amount_ml`` with ``action`` that poured ``poured_ml`` (the
        scale's difference): the entry moves toward what happened where it missed by more
        than ``threshold_ml``. True if it changed."""
        s = state_of(amount_ml, self.edges)
        predicted = self.q[s, action]
        if predicted > NOT_ALLOWED and abs(poured_ml - predicted) <= self.threshold_ml:
            return False
        base = predicted if predicted > NOT_ALLOWED else poured_ml
        self.q[s, action] = base + self.learning_rate * (poured_ml - base)
        self.updates.append((s, action, float(predicted), float(self.q[s, action])))
        return True


def onset_tilt_rad(volumes_ml: Sequence[float], onsets_rad: Sequence[float]) -> np.poly1d:
    """The onset tilt [rad] as a straight line in the volume in the bottle [ml], fitted to the
    demonstrations' (volume, tilt at which liquid first left)."""
    v, t = np.asarray(volumes_ml, dtype=float), np.asarray(onsets_rad, dtype=float)
    if len(v) < 2 or np.ptp(v) <= 0.0:
        raise ValueError("the onset line needs demonstrations at two volumes or more")
    return np.poly1d(np.polyfit(v, t, 1))
