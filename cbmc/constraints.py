"""Task constraints and controllable (velocity) limits of one motion phase.

A task constraint asks g_l <= e <= g_u for a task function e (paper 002 eqs. 17-18). The QP
sees it as a bound on the instantaneous change of e,

    gain * (g_l - e) <= J c_dot + eps <= gain * (g_u - e),

relaxed by one slack eps per row whose cost is (w_t + mu) eps^2 (eq. 19). The paper writes
l_A = g_l - e, which is ``gain = 1`` [1/s]: a bound violated by d is closed at d per second.

Velocity limits are the phase's controllable constraints (eqs. 10-11): hard bounds on the
linear [m/s] and angular [rad/s] velocity, component-wise in world axes, of one frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from cbmc.errors import ConfigurationError
from cbmc.tasks.task import TaskFunction

DEFAULT_TASK_WEIGHT = 1.0
"""w_t of paper 002 eq. 19."""


def _bound_vector(value: object, dim: int, what: str) -> np.ndarray:
    try:
        array = np.array(value, dtype=float)  # a fresh copy
        if array.ndim == 0:  # a number: the same bound on every row
            array = np.full(dim, float(array))
        elif array.shape != (dim,):
            array = np.broadcast_to(array, (dim,)).copy()
    except (TypeError, ValueError) as exc:
        raise ConfigurationError(
            f"{what} must be a number or {dim} numbers, got {value!r}"
        ) from exc
    if np.isnan(array).any():
        raise ConfigurationError(f"{what} must not be NaN, got {value!r}")
    array.flags.writeable = False
    return array


def check_bounds(lower: np.ndarray, upper: np.ndarray, what: str) -> None:
    """Raise ConfigurationError unless lower <= upper element-wise (no NaN). Called on
    every streamed bound update: array methods, no Python loops."""
    if np.isnan(lower).any() or np.isnan(upper).any():
        raise ConfigurationError(f"{what}: bounds must not be NaN")
    if (lower > upper).any():
        bad = np.flatnonzero(lower > upper)
        i = int(bad[0])
        raise ConfigurationError(
            f"{what}: lower bound {lower[i]:g} > upper bound {upper[i]:g} at row {i}; "
            "lower must not exceed upper"
        )


@dataclass(frozen=True)
class TaskConstraint:
    """g_l <= task(o) <= g_u, softened by a slack of weight ``weight`` (w_t, eq. 19).

    ``lower``/``upper`` are numbers or ``task.dim`` numbers in the task's unit; use +-inf
    for a one-sided bound. ``gain`` [1/s] scales how fast a violated bound is closed.
    """

    task: TaskFunction
    lower: object
    upper: object
    weight: float = DEFAULT_TASK_WEIGHT
    gain: float = 1.0
    name: str = ""
    lower_array: np.ndarray = field(init=False, repr=False, compare=False)
    upper_array: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        label = f"constraint {self.name!r}" if self.name else "task constraint"
        if not isinstance(self.task, TaskFunction):
            raise ConfigurationError(f"{label}: task must be a TaskFunction, got {self.task!r}")
        lower = _bound_vector(self.lower, self.task.dim, f"{label} lower bound")
        upper = _bound_vector(self.upper, self.task.dim, f"{label} upper bound")
        check_bounds(lower, upper, label)
        if not (math.isfinite(self.weight) and self.weight >= 0.0):
            raise ConfigurationError(f"{label}: weight must be finite and >= 0, got {self.weight}")
        if not (math.isfinite(self.gain) and self.gain > 0.0):
            raise ConfigurationError(f"{label}: gain must be finite and > 0 [1/s], got {self.gain}")
        object.__setattr__(self, "lower_array", lower)
        object.__setattr__(self, "upper_array", upper)

    @property
    def dim(self) -> int:
        return self.task.dim


@dataclass(frozen=True)
class VelocityLimits:
    """Hard component-wise bounds on the twist of ``frame`` (eqs. 10-11 of paper 002).

    ``linear`` = (v_min, v_max) [m/s] and ``angular`` = (omega_min, omega_max) [rad/s]; each
    bound is a number (same for x, y, z) or 3 numbers. The limits must admit standing still
    (min <= 0 <= max) so that a safe stop always exists.
    """

    frame: str
    linear: tuple[object, object] = (-math.inf, math.inf)
    angular: tuple[object, object] = (-math.inf, math.inf)
    lower_array: np.ndarray = field(init=False, repr=False, compare=False)
    upper_array: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        label = f"velocity limits of frame {self.frame!r}"
        parts = []
        for kind, pair in (("linear", self.linear), ("angular", self.angular)):
            if len(pair) != 2:
                raise ConfigurationError(f"{label}: {kind} must be a (min, max) pair")
            lo = _bound_vector(pair[0], 3, f"{label} {kind} min")
            hi = _bound_vector(pair[1], 3, f"{label} {kind} max")
            check_bounds(lo, hi, f"{label} ({kind})")
            if np.any(lo > 0.0) or np.any(hi < 0.0):
                raise ConfigurationError(
                    f"{label} ({kind}): min {lo.tolist()} / max {hi.tolist()} exclude zero; "
                    "velocity limits must satisfy min <= 0 <= max"
                )
            parts.append((lo, hi))
        lower = np.concatenate([parts[0][0], parts[1][0]])
        upper = np.concatenate([parts[0][1], parts[1][1]])
        lower.flags.writeable = False
        upper.flags.writeable = False
        object.__setattr__(self, "lower_array", lower)
        object.__setattr__(self, "upper_array", upper)

    @property
    def finite_rows(self) -> np.ndarray:
        """Indices (into [v; omega]) of the rows with at least one finite bound."""
        return np.flatnonzero(np.isfinite(self.lower_array) | np.isfinite(self.upper_array))
