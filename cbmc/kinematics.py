"""The small protocol through which the controller sees what it drives.

The controller never knows whether it drives a Pinocchio arm, a free-floating object
(paper 002 eq. 9: c = chi_cup) or a test double: it only asks, for a configuration q,
for frame poses and frame Jacobians with respect to the controllable velocities c_dot.

Conventions (all SI):
- a pose is a rotation matrix R (3x3, frame axes in world coordinates) and a position
  p (3,) [m] of the frame origin in the world;
- a frame Jacobian is 6 x m: rows 0-2 map c_dot to the linear velocity of the frame
  origin [m/s], rows 3-5 to the angular velocity [rad/s], both in world coordinates
  (Pinocchio's LOCAL_WORLD_ALIGNED).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np


class Pose(NamedTuple):
    """A rigid pose in the world: rotation R (3x3) and position p (3,) [m]."""

    rotation: np.ndarray
    translation: np.ndarray


class TaskLike(Protocol):
    def evaluate(self, state: KinematicState) -> tuple[np.ndarray, np.ndarray]: ...


@runtime_checkable
class KinematicModel(Protocol):
    """What the controller needs from a robot or object model.

    ``update(q)`` is called once per control cycle; the frame queries that follow refer to
    that configuration. Implementations may cache per update.
    """

    @property
    def nq(self) -> int:
        """Size of the configuration vector q."""

    @property
    def nv(self) -> int:
        """Number m of controllable velocities c_dot."""

    @property
    def frame_names(self) -> tuple[str, ...]:
        """Names of the frames this model moves."""

    @property
    def velocity_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """Hard bounds (lower, upper) on c_dot, shape (m,) each; may be +-inf."""

    @property
    def position_limits(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Hard bounds (lower, upper) on q (shape (m,), requires nq == nv), or None."""

    def update(self, q: np.ndarray) -> None:
        """Compute the kinematics of configuration q."""

    def frame_pose(self, name: str) -> Pose:
        """World pose of a frame at the last updated configuration."""

    def frame_jacobian(self, name: str) -> np.ndarray:
        """6 x m world-aligned Jacobian of a frame at the last updated configuration."""

    def integrate(self, q: np.ndarray, c_dot: np.ndarray, dt: float) -> np.ndarray:
        """Configuration reached from q after applying c_dot for dt [s]."""


class KinematicState:
    """One control cycle's view of the world: the driven model plus uncontrolled frames.

    Task functions read poses and Jacobians through this object. Frames of the model move
    with c_dot; frames given in the observation (e.g. the pancake maker) are fixed during
    the cycle and have a zero Jacobian. ``evaluate`` memoises a task's result for the cycle;
    use it (or ``memo``) for parts that are costly and shared by several tasks, like the
    cup's top centre in e2 and e3. Cheap parts may simply be evaluated twice.
    """

    def __init__(self, model: KinematicModel) -> None:
        self.model = model
        self._model_frames = frozenset(model.frame_names)
        self._zero_jacobian = np.zeros((6, model.nv))
        self._zero_jacobian.flags.writeable = False
        self._world: Mapping[str, Pose] = {}
        self.memo: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        """Per-cycle results keyed by ``id(task)``; cleared by ``set``."""
        self.q = np.zeros(model.nq)
        """This cycle's configuration (``set``), for tasks on the joints themselves."""

    def set(self, q: np.ndarray, world_frames: Mapping[str, Pose]) -> None:
        """Start a new cycle at configuration q with these uncontrolled frame poses."""
        self.model.update(q)
        self.q = q
        self._world = world_frames
        self.memo.clear()

    def evaluate(self, task: TaskLike) -> tuple[np.ndarray, np.ndarray]:
        """(e, J) of a task at this cycle's state, computed at most once per cycle."""
        key = id(task)
        hit = self.memo.get(key)
        if hit is None:
            hit = self.memo[key] = task.evaluate(self)
        return hit

    def is_model_frame(self, frame: str) -> bool:
        return frame in self._model_frames

    def pose(self, frame: str) -> Pose:
        if frame in self._model_frames:
            return self.model.frame_pose(frame)
        if frame == "world":
            return _WORLD
        return self._world[frame]

    def jacobian(self, frame: str) -> np.ndarray:
        if frame in self._model_frames:
            return self.model.frame_jacobian(frame)
        return self._zero_jacobian


_WORLD = Pose(np.eye(3), np.zeros(3))
_WORLD.rotation.flags.writeable = False
_WORLD.translation.flags.writeable = False
