"""The slack-relaxed QP of paper 002 eqs. 2-7, stored once per phase and updated in place.

Decision vector s = [c_dot (m); eps (p)]. The problem is

    min  s^T diag(w) s                                                  (3a, 4)
    s.t. box_lower  <= c_dot         <= box_upper    m controllable bounds (3c, 7)
         hard_lower <= G c_dot       <= hard_upper   k hard rows (a frame's velocity limits)
         task_lower <= J c_dot + eps <= task_upper   p task rows           (3b, 6)
         eps free                                                       (7)

with w = [mu 1_m, (w_t + mu)] (eq. 19).

One layout, which every backend reads as it stands:

- ``A``: the general rows over all of s, dense and row-major, ``[[G, 0], [J, I_p]]``
  ((k + p) x n); ``G`` and ``J`` are views into it (the slack identity is written once);
- ``bounds``: (2, m + k + p), row 0 the lower and row 1 the upper bounds of [box; hard;
  task] (the box bounds c_dot only; the slacks have none). ``lower``/``upper`` and the named
  parts (``box_lower``, ``hard_upper``, ...) are views into it, and so are the two-sided
  blocks ``box``, ``hard``, ``task`` ((2, size) each) that one ufunc fills at once.

This is DAQP's own layout (simple bounds on the first m variables, then the general rows),
so its backend passes the arrays unchanged; OSQP's CSC matrix [[I 0]; A] needs A's first m
columns in column order, which its backend copies (one strided copy of (k + p) x m numbers).
Write the views in place; never rebind them.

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
        self.A = np.zeros((k + p, m + p))
        self.A[k:, m:] = np.eye(p)
        self.G = self.A[:k, :m]
        self.J = self.A[k:, :m]
        self.bounds = np.empty((2, m + k + p))
        self.bounds[0], self.bounds[1] = -INF, INF
        self.lower, self.upper = self.bounds[0], self.bounds[1]
        self.box = self.bounds[:, :m]
        self.hard = self.bounds[:, m : m + k]
        self.task = self.bounds[:, m + k :]
        self.box_lower, self.box_upper = self.box
        self.hard_lower, self.hard_upper = self.hard
        self.task_lower, self.task_upper = self.task

    @property
    def n(self) -> int:
        """Size of s."""
        return self.m + self.p

    def cost(self, s: np.ndarray) -> float:
        """s^T diag(w) s."""
        return float(s @ (self.weights * s))

    def violation(self, s: np.ndarray) -> float:
        """Largest violation of any constraint by s (0 when feasible)."""
        value = np.concatenate([s[: self.m], self.A @ s])
        return float(
            max(np.max(self.lower - value, initial=0.0), np.max(value - self.upper, initial=0.0))
        )
