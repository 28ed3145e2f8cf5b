"""The slack-relaxed QP of paper 002 eqs. 2-7, stored once per phase and updated in place.

Decision vector s = [c_dot (m); eps (p)]. The problem is

    min  s^T diag(w) s                                                  (3a, 4)
    s.t. box_lower  <= c_dot         <= box_upper    m controllable bounds (3c, 7)
         task_lower <= J c_dot + eps <= task_upper   p task rows           (3b, 6)
         hard_lower <= G c_dot       <= hard_upper   k hard rows (a frame's velocity limits)
         eps free                                                       (7)

with w = [mu 1_m, (w_t + mu)] (eq. 19). The rows are stacked in that order into one
constraint matrix A_c for c_dot = [I_m; J; G] (the slack part [0; I_p; 0] is constant) with
bounds ``lower``/``upper``. A_c is stored transposed, as ``columns`` (m x (1 + p + k)):
exactly the first m columns of A in CSC order, so the OSQP backend needs no copy. ``J``,
``G`` and the named bound arrays are views into that storage: write them in place.

Bounds at or beyond +-INF mean "none"; every backend treats them so.
"""

from __future__ import annotations

import numpy as np

INF = 1e30
"""Bounds of this magnitude are infinite (OSQP's and DAQP's own convention)."""


class SlackQP:
    """Buffers of one phase's QP: sizes m (controllables), p (task rows), k (hard rows)."""

    def __init__(self, m: int, p: int, k: int, weights: np.ndarray) -> None:
        weights = np.asarray(weights, dtype=float)
        if weights.shape != (m + p,) or np.any(~np.isfinite(weights)) or np.any(weights <= 0):
            raise ValueError(f"weights must be {m + p} finite positive numbers")
        self.m, self.p, self.k = m, p, k
        self.weights = weights.copy()
        rows = 1 + p + k
        # columns and the slack identity, in CSC data order: [col 0 .. col m-1, slack cols]
        self.csc_data = np.ones(m * rows + p)
        self.columns = self.csc_data[: m * rows].reshape(m, rows)
        self.columns[:, 1:] = 0.0
        self.J = self.columns[:, 1 : 1 + p].T
        self.G = self.columns[:, 1 + p :].T
        self.lower = np.full(m + p + k, -INF)
        self.upper = np.full(m + p + k, INF)
        self.box_lower, self.box_upper = self.lower[:m], self.upper[:m]
        self.task_lower, self.task_upper = self.lower[m : m + p], self.upper[m : m + p]
        self.hard_lower, self.hard_upper = self.lower[m + p :], self.upper[m + p :]

    @property
    def n(self) -> int:
        """Size of s."""
        return self.m + self.p

    def csc_pattern(self) -> tuple[np.ndarray, np.ndarray]:
        """(indices, indptr) of the full (m + p + k) x (m + p) matrix A in CSC form."""
        m, p, k = self.m, self.p, self.k
        per_col = 1 + p + k
        indices: list[int] = []
        for j in range(m):  # column j of c_dot: its box row, then every task and hard row
            indices += [j, *range(m, m + p + k)]
        indices += [m + i for i in range(p)]  # slack i: its task row only
        indptr = np.concatenate([np.arange(m + 1) * per_col, m * per_col + np.arange(1, p + 1)])
        return np.asarray(indices, dtype=np.int64), indptr.astype(np.int64)

    def dense_rows(self) -> np.ndarray:
        """[[J, I_p], [G, 0]]: the task and hard rows over all of s, as a new dense array."""
        m, p, k = self.m, self.p, self.k
        rows = np.zeros((p + k, m + p))
        rows[:p, :m], rows[p:, :m] = self.J, self.G
        rows[:p, m:] = np.eye(p)
        return rows

    def cost(self, s: np.ndarray) -> float:
        """s^T diag(w) s."""
        return float(s @ (self.weights * s))

    def violation(self, s: np.ndarray) -> float:
        """Largest violation of any constraint by s (0 when feasible)."""
        c_dot, eps = s[: self.m], s[self.m :]
        value = np.concatenate([c_dot, self.J @ c_dot + eps, self.G @ c_dot])
        return float(
            max(np.max(self.lower - value, initial=0.0), np.max(value - self.upper, initial=0.0))
        )
