"""The task-function interface: e = f_e(o) and its Jacobian J = de/dc (paper 002 eq. 6).

A task function maps the current kinematic state to a vector e of ``dim`` values and the
p x m matrix J with J[i, j] = d e_i / d c_j, where c_dot are the controllables of the
driven model. Subclass ``TaskFunction`` to add your own task without touching the core:
implement ``dim``, ``frames`` and ``evaluate``; ``tests/test_jacobians.py`` shows how to
check a new Jacobian against finite differences.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from cbmc.kinematics import KinematicState


class TaskFunction(ABC):
    """A differentiable function of the kinematic state."""

    @property
    @abstractmethod
    def dim(self) -> int:
        """Number of rows of e."""

    @abstractmethod
    def frames(self) -> frozenset[str]:
        """Names of every frame the task reads (checked when a controller is built)."""

    @abstractmethod
    def evaluate(self, state: KinematicState) -> tuple[np.ndarray, np.ndarray]:
        """Return (e, J): e of shape (dim,), J of shape (dim, m).

        The returned arrays may be shared with caches; callers must not modify them.
        """
