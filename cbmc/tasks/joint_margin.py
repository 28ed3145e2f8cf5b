"""Each joint's distance to its nearer position limit (ours, beyond paper 002).

    e_i = min(q_i - q_min_i, q_max_i - q_i)   [rad],
    J_i = +u_i^T if q_i is nearer its lower limit, else -u_i^T   (u_i the i-th unit row).

Bounded below (``bounds: [margin, ...]``, slack-relaxed like any task row), it keeps the
joints a margin off their limits while the other rows allow it, so the QP's min-norm path
does not drive the wrist into its hard limits and stall there (where a pose further along
exists with the joints elsewhere). The fused cycle evaluates the same formula in
``cycle_kernels.joint_margin_rows``. e is continuous; J switches sign only at a joint's mid
range, where e is largest and a margin bound is inactive. The hard joint-limit box
(``PhaseController``) stays as it is: this row only asks to stay clear of it early.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cbmc.errors import ConfigurationError
from cbmc.kinematics import KinematicState
from cbmc.tasks.task import TaskFunction


@dataclass(frozen=True)
class JointMargin(TaskFunction):
    """Distance [rad] of each of the model's joints to its nearer limit, for 1-dof joints
    (nq == nv) with position limits ``lower`` < ``upper`` [rad]."""

    lower: tuple[float, ...]
    upper: tuple[float, ...]
    lower_array: np.ndarray = field(init=False, repr=False, compare=False)
    upper_array: np.ndarray = field(init=False, repr=False, compare=False)
    _middle: np.ndarray = field(init=False, repr=False, compare=False)
    _jacobian: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        lower = np.array(self.lower, dtype=float).ravel()
        upper = np.array(self.upper, dtype=float).ravel()
        if lower.shape != upper.shape or lower.size == 0:
            raise ConfigurationError(
                f"joint margin: {lower.size} lower and {upper.size} upper limits; "
                "one pair per joint"
            )
        if not (np.all(np.isfinite(lower)) and np.all(np.isfinite(upper))):
            raise ConfigurationError("joint margin: every joint needs finite position limits")
        if np.any(lower >= upper):
            i = int(np.flatnonzero(lower >= upper)[0])
            raise ConfigurationError(
                f"joint margin: joint {i} has lower limit {lower[i]:g} >= upper {upper[i]:g}"
            )
        object.__setattr__(self, "lower", tuple(lower.tolist()))
        object.__setattr__(self, "upper", tuple(upper.tolist()))
        object.__setattr__(self, "lower_array", lower)
        object.__setattr__(self, "upper_array", upper)
        object.__setattr__(self, "_middle", 0.5 * (lower + upper))
        object.__setattr__(self, "_jacobian", np.zeros((lower.size, lower.size)))

    @property
    def dim(self) -> int:
        return len(self.lower)

    def frames(self) -> frozenset[str]:
        return frozenset()

    def values(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(e, J) at joint positions ``q`` [rad]; J is this task's buffer, rewritten on the
        next call (callers copy what they keep)."""
        if q.shape != self.lower_array.shape:
            raise ValueError(
                f"joint margin: q has shape {q.shape}, expected {self.lower_array.shape}"
            )
        upper_half = q > self._middle
        e = np.where(upper_half, self.upper_array - q, q - self.lower_array)
        np.fill_diagonal(self._jacobian, np.where(upper_half, -1.0, 1.0))
        return e, self._jacobian

    def evaluate(self, state: KinematicState) -> tuple[np.ndarray, np.ndarray]:
        return self.values(state.q)
