"""The task rows of one phase, evaluated in blocks into e (p,) and J (p x m) each cycle.

Paper 002's phases constrain world components of e1/e2/e3 one row at a time (eqs. 15-16).
Evaluating each row on its own would compute the same vector three times; instead, rows that
are world-axis components of the same vector task form one block, evaluated as
``e[rows] = A v`` and ``J[rows] = A J_v`` with A the stacked axes. Every other task is a
block of its own.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from cbmc.kinematics import KinematicState
from cbmc.tasks.axis_component import AxisComponent
from cbmc.tasks.task import TaskFunction


class _Block:
    """Rows of e filled from one task: the task itself (``pick`` and ``axes`` None), the
    world components ``pick`` of a vector (axes along x, y, z), or its projections on
    ``axes``."""

    def __init__(
        self, task: TaskFunction, rows: slice | np.ndarray, axes: np.ndarray | None = None
    ) -> None:
        self.task, self.rows, self.axes = task, rows, axes
        self.pick: slice | np.ndarray | None = None
        if axes is not None and np.all(np.isin(axes, (0.0, 1.0))) and np.all(axes.sum(1) == 1):
            picked = [int(i) for i in np.argmax(axes, axis=1)]
            self.pick = _as_slice(picked)
            self.axes = None
            if isinstance(self.pick, slice) and self.pick == slice(0, task.dim):  # x, y, z in order
                self.pick = None


def _as_slice(rows: list[int]) -> slice | np.ndarray:
    if rows == list(range(rows[0], rows[0] + len(rows))):
        return slice(rows[0], rows[0] + len(rows))
    return np.asarray(rows)


class TaskStack:
    """Row layout and per-cycle evaluation of a sequence of task functions."""

    def __init__(self, tasks: Sequence[TaskFunction]) -> None:
        self.rows: list[slice] = []
        start = 0
        groups: dict[int, tuple[TaskFunction, list[int], list[np.ndarray]]] = {}
        singles: list[_Block] = []
        for task in tasks:
            self.rows.append(slice(start, start + task.dim))
            if isinstance(task, AxisComponent) and task.axis_frame == "world":
                vector, rows, axes = groups.setdefault(id(task.vector), (task.vector, [], []))
                rows.append(start)
                axes.append(np.asarray(task.axis))
            else:
                singles.append(_Block(task, slice(start, start + task.dim)))
            start += task.dim
        self.size = start
        self._blocks = singles + [
            _Block(vector, _as_slice(rows), np.vstack(axes))
            for vector, rows, axes in groups.values()
        ]

    def evaluate(self, state: KinematicState, e: np.ndarray, jacobian: np.ndarray) -> None:
        """Write every row's value into e and its Jacobian row into ``jacobian``."""
        for block in self._blocks:
            value, jac = block.task.evaluate(state)
            if block.pick is not None:
                e[block.rows] = value[block.pick]
                jacobian[block.rows] = jac[block.pick]
            elif block.axes is None:
                e[block.rows] = value
                jacobian[block.rows] = jac
            else:
                e[block.rows] = block.axes @ value
                jacobian[block.rows] = block.axes @ jac
