"""All task rows of a phase in one pass, for rows that are world components of points.

Paper 002's rows (eqs. 12-16) are world-axis components of differences of point features:
row i is e_i = a_i . sum_j c_ij p_j with p_j = R_F(j) o_j + p_F(j), a point fixed in a frame.
Grouping the points by frame, with F the one model frame they move with (the cup), the
observed frames W (the maker) and the world,

    e_i = a_i . (s_i p_F + R_F o_i) + sum_W a_i . (s_iW p_W + R_W o_iW) + a_i . o_i0
    J_i = s_i a_i^T J_v(F) - (a_i x R_F o_i)^T J_omega(F)

where s_i = sum of c_ij over F's points and o_i = sum of c_ij o_j (likewise per W; o_i0 over
points fixed in the world). The J term follows from a point's velocity v_F + omega_F x R o
(``PointFeature``) and a . (r x w) = (a x r) . w. So a phase of any number of such rows needs
one pose and one Jacobian of F, and ``FusedRows`` stores per row only [a, s, o, a . o_i0,
(s_W, o_W) per W]. ``cycle_kernels.fused_rows`` evaluates it; a phase with any other task
keeps the per-row path of ``TaskStack``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from cbmc.kinematics import KinematicModel, Pose
from cbmc.tasks.axis_component import AxisComponent
from cbmc.tasks.point import PointFeature
from cbmc.tasks.relative_position import RelativePosition
from cbmc.tasks.task import TaskFunction

Term = tuple[float, str, np.ndarray]
"""(coefficient, frame, offset [m]) of one point in a row's sum."""

_WORLD_AXES = np.eye(3)


def _terms(task: TaskFunction) -> list[Term] | None:
    """The signed points whose sum a 3-vector task is, or None if it is not such a sum."""
    if isinstance(task, PointFeature):
        return [(1.0, task.frame, np.asarray(task.offset, dtype=float))]
    if isinstance(task, RelativePosition):
        a, b = _terms(task.a), _terms(task.b)
        if a is None or b is None:
            return None
        return a + [(-c, frame, offset) for c, frame, offset in b]
    return None


def _rows(task: TaskFunction) -> list[tuple[np.ndarray, list[Term]]] | None:
    """(world axis, terms) of each row of ``task``, or None if it cannot be fused."""
    if isinstance(task, AxisComponent):
        if task.axis_frame != "world":
            return None
        terms = _terms(task.vector)
        return None if terms is None else [(np.asarray(task.axis, dtype=float), terms)]
    terms = _terms(task)
    return None if terms is None else [(axis, terms) for axis in _WORLD_AXES]


class FusedRows:
    """The per-row plan of a phase whose rows are all world components of points on one
    model frame, observed frames and the world; built by ``FusedRows.build``."""

    def __init__(self, frame: str, world_frames: Sequence[str], plan: np.ndarray) -> None:
        self.frame = frame
        """The model frame every moving point is fixed in."""
        self.world_frames = tuple(world_frames)
        """The observed frames, in the order of ``world``'s rows."""
        self.plan = plan
        self.world = np.zeros((len(self.world_frames), 12))
        """Each cycle's observed poses, one row [R (row-major), p] per frame."""
        self._world_views = [
            (row[:9].reshape(3, 3), row[9:])
            for row in self.world  # views: copied into
        ]

    @staticmethod
    def build(tasks: Sequence[TaskFunction], model: KinematicModel) -> FusedRows | None:
        """The plan of ``tasks`` (in row order) for ``model``, or None if some row is not a
        world component of points or the moving points lie in more (or fewer) than one
        model frame."""
        model_frames = set(model.frame_names)
        rows: list[tuple[np.ndarray, list[Term]]] = []
        for task in tasks:
            task_rows = _rows(task)
            if task_rows is None:
                return None
            rows += task_rows
        frames = {frame for _, terms in rows for _, frame, _ in terms}
        moving = sorted(frames & model_frames)
        if len(moving) != 1:
            return None
        world_frames = sorted(frames - model_frames - {"world"})
        index = {name: w for w, name in enumerate(world_frames)}
        plan = np.zeros((len(rows), 8 + 4 * len(world_frames)))
        for i, (axis, terms) in enumerate(rows):
            plan[i, :3] = axis
            for c, frame, offset in terms:
                if frame == moving[0]:
                    plan[i, 3] += c
                    plan[i, 4:7] += c * offset
                elif frame == "world":
                    plan[i, 7] += c * float(axis @ offset)
                else:
                    col = 8 + 4 * index[frame]
                    plan[i, col] += c
                    plan[i, col + 1 : col + 4] += c * offset
        return FusedRows(moving[0], world_frames, plan)

    def copy_world(self, frames: Mapping[str, Pose]) -> str | None:
        """Copy this cycle's observed poses into ``world``; the first missing frame's name,
        or None. A pose of the wrong shape raises (the controller reports it)."""
        for name, (rotation, origin) in zip(self.world_frames, self._world_views, strict=True):
            pose = frames.get(name)
            if pose is None:
                return name
            if pose[0].shape != (3, 3) or pose[1].shape != (3,):
                raise ValueError(f"pose of frame {name!r} must be a 3x3 R and a 3-vector p")
            rotation[...] = pose[0]
            origin[...] = pose[1]
        return None
