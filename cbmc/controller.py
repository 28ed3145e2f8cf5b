"""The phase controller c_dot = f(o) of paper 002 eq. 1, built on the slack QP (eqs. 2-7).

Typical use, in your own loop::

    controller = PhaseController(model, constraints, limits)   # DAQP by default
    while running:
        c_dot, status = controller.compute(Observation(q, {"maker": maker_pose}))
        send(c_dot)   # zero (a safe stop) whenever status is not OK

``compute`` never raises: a NaN/inf observation, a missing frame, an infeasible hard set or
a solver failure returns a zero command and a ``ControllerStatus`` saying why (each kind is
logged once per controller). Mistakes in the set-up itself raise ``ConfigurationError`` at
construction.

Bounds that change every cycle (streamed learners, monitors) are written in place between
cycles: ``write_bounds(controller.row_map[name], lower, upper)`` and
``write_velocity_limits(lower, upper, rows)`` (~1 us each); a NaN or inverted bound is
refused (False, nothing written), so it never reaches the solver.
"""

from __future__ import annotations

import enum
import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from cbmc import cycle_kernels
from cbmc.constraints import TaskConstraint, VelocityLimits, check_bounds
from cbmc.errors import ConfigurationError
from cbmc.fused_rows import FusedRows
from cbmc.kinematics import KinematicModel, KinematicState, Pose
from cbmc.qp.backends import DEFAULT_SOLVER, QPBackend, SolveOutcome, make_backend
from cbmc.qp.slack_qp import INF, SlackQP
from cbmc.task_stack import TaskStack
from cbmc.tasks.joint_margin import JointMargin
from cbmc.tasks.task import TaskFunction

logger = logging.getLogger(__name__)

DEFAULT_MU = 0.001
"""mu of paper 002 eq. 19: the weight of every controllable (and added to each task weight)."""


_SCALARS = (float, int)
"""Bound types the in-place writes take without NumPy (np.float64 is a float)."""

TWIST_ROWS = slice(0, 6)
"""Every component of a frame's twist [v (m/s); omega (rad/s)]."""
LINEAR_ROWS = slice(0, 3)
"""The linear components v of a twist [m/s]."""
ANGULAR_ROWS = slice(3, 6)
"""The angular components omega of a twist [rad/s]."""

BoundValue = float | np.ndarray | Sequence[float]
"""A bound for a write: one number for every row, or one number per row."""


def _clip(value: float) -> float:
    """A bound as the QP stores it: +-inf (and beyond +-INF) as +-INF."""
    return -INF if value < -INF else (INF if value > INF else value)


def _values(value: BoundValue, count: int, what: str) -> np.ndarray:
    """``value`` as a float array of shape () or (count,); ConfigurationError otherwise."""
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        array = None
    if array is None or array.shape not in ((), (count,)):
        raise ConfigurationError(f"{what} must be a number or {count} numbers, got {value!r}")
    return array


def _span(rows: slice) -> str:
    return f"{rows.start}:{rows.stop}"


_PROTOCOL = (
    "nq",
    "nv",
    "frame_names",
    "velocity_limits",
    "position_limits",
    "update",
    "frame_pose",
    "frame_jacobian",
    "integrate",
)


def _trailing_joint_rows(
    tasks: Sequence[TaskFunction], rows: Sequence[slice]
) -> list[tuple[JointMargin, slice]] | None:
    """The ``JointMargin`` tasks (with their rows) that end the phase's rows, or None if one
    comes before another kind of task (the fused path takes joint rows only at the end)."""
    joints = []
    for task, span in zip(tasks, rows, strict=True):
        if isinstance(task, JointMargin):
            joints.append((task, span))
        elif joints:
            return None
    return joints


def _all_finite(vector: np.ndarray) -> bool:
    """True iff no entry is NaN or +-inf (one dot product: cheaper than isfinite().all();
    an overflow of the squares, at |x| > 1e154, also counts as not finite)."""
    return math.isfinite(vector @ vector)


def _finite(bounds: np.ndarray) -> np.ndarray:
    """Infinite bounds as the QP's INF (solvers take +-1e30 as "none")."""
    return bounds.clip(-INF, INF)


class ControllerStatus(enum.Enum):
    OK = "ok"
    INVALID_OBSERVATION = "invalid observation"
    INFEASIBLE = "infeasible hard constraints"
    SOLVER_FAILED = "solver failed"

    @property
    def ok(self) -> bool:
        return self is ControllerStatus.OK


@dataclass(frozen=True)
class Observation:
    """What the controller observes in one cycle.

    ``q``: configuration of the driven model (joint angles [rad] of an arm, or position and
    quaternion of a floating object). ``frames``: world poses of uncontrolled frames that
    tasks refer to, e.g. ``{"maker": Pose(R, p)}``.
    """

    q: np.ndarray
    frames: Mapping[str, Pose] = field(default_factory=dict)


class PhaseController:
    """One motion phase: task constraints + velocity limits -> c_dot, once per cycle.

    Parameters
    ----------
    model: the driven kinematic model (``cbmc.kinematics.KinematicModel``).
    constraints: the phase's task constraints (p rows in total).
    limits: the phase's velocity limits on a frame (hard rows), or None.
    solver: QP backend name (``daqp``, the default; ``osqp``, ``proxqp``,
        ``qpsolvers:<name>``).
    fallback: backend that solves a cycle the main solver did not (e.g. OSQP at its
        iteration limit), or None for a zero command instead. DAQP by default (an exact
        active-set method, ~5 us on a phase of this size); none when it is the solver.
    dt: control period [s]; joint position limits are kept for one period ahead.
    mu: controllable weight of eq. 19.
    solver_options, fallback_options: passed to the backends (e.g. OSQP settings).
    fused: evaluate the task rows, bounds and guard in one compiled pass (``FusedRows``,
        ``cycle_kernels``) when every row is a world component of points on one model
        frame (paper 002's rows are), ``JointMargin`` rows allowed after them (filled by
        ``cycle_kernels.joint_margin_rows``); False (or rows of another kind) keeps the
        per-row NumPy path: the same QP to rounding (tests/test_fused_rows.py), easier to
        step through.
        ``fused_rows`` is the plan in use, or None.
    """

    def __init__(
        self,
        model: KinematicModel,
        constraints: Sequence[TaskConstraint],
        limits: VelocityLimits | None = None,
        solver: str = DEFAULT_SOLVER,
        fallback: str | None = "daqp",
        dt: float = 0.001,
        mu: float = DEFAULT_MU,
        solver_options: Mapping[str, Any] | None = None,
        fallback_options: Mapping[str, Any] | None = None,
        name: str = "",
        fused: bool = True,
    ) -> None:
        if not isinstance(model, KinematicModel):
            missing = [name for name in _PROTOCOL if not hasattr(model, name)]
            raise ConfigurationError(
                f"{type(model).__name__} is not a KinematicModel: it lacks {', '.join(missing)}"
            )
        if not constraints:
            raise ConfigurationError("a phase needs at least one task constraint")
        if not (math.isfinite(dt) and dt > 0):
            raise ConfigurationError(f"dt must be a positive period [s], got {dt}")
        if not (math.isfinite(mu) and mu > 0):
            raise ConfigurationError(f"mu must be finite and > 0 (paper: 0.001), got {mu}")
        self.model = model
        self.constraints = tuple(constraints)
        self.limits = limits
        self.dt = float(dt)
        self.mu = float(mu)
        self.name = name
        m = model.nv
        self._stack = TaskStack([c.task for c in self.constraints])
        p = self._stack.size
        self._check_frames(model)

        # rows g_l, g_u, gain k (1/s), e: the task rows' numbers, one array for the kernel
        self._task = np.empty((4, p))
        self._g_lower, self._g_upper, gain, self._e = self._task
        self._g_lower[:] = _finite(np.concatenate([c.lower_array for c in self.constraints]))
        self._g_upper[:] = _finite(np.concatenate([c.upper_array for c in self.constraints]))
        gain[:] = np.concatenate([np.full(c.dim, c.gain) for c in self.constraints])
        self._gain = None if np.all(gain == 1.0) else gain  # None: the paper's 1/s
        self._e[:] = 0.0
        task_weights = np.concatenate([np.full(c.dim, c.weight) for c in self.constraints])
        weights = np.concatenate([np.full(m, self.mu), task_weights + self.mu])  # eq. 19

        hard_rows = limits.finite_rows if limits is not None else np.zeros(0, int)
        self.qp = SlackQP(m, p, hard_rows.size, weights)
        if limits is not None:
            self.qp.hard_lower[:] = _finite(limits.lower_array[hard_rows])
            self.qp.hard_upper[:] = _finite(limits.upper_array[hard_rows])
        # rows of the frame Jacobian that are hard rows (a slice when all six: no gather)
        self._hard_rows: slice | np.ndarray = slice(0, 6) if hard_rows.size == 6 else hard_rows
        self._hard_all = hard_rows.size == 6  # twist component i is hard row i
        self._hard_index = np.full(6, -1)  # twist component -> its hard row (-1: none)
        self._hard_index[hard_rows] = np.arange(hard_rows.size)

        v_lo, v_hi = (np.asarray(b, dtype=float) for b in model.velocity_limits)
        check_bounds(v_lo, v_hi, "model velocity limits")
        if np.any(v_lo > 0) or np.any(v_hi < 0):
            raise ConfigurationError("model velocity limits must satisfy lower <= 0 <= upper")
        self._v_lo, self._v_hi = _finite(v_lo), _finite(v_hi)
        self._q_limits = model.position_limits
        if self._q_limits is not None and model.nq != m:
            raise ConfigurationError("position limits need nq == nv (1-dof joints)")
        # rows q_min/dt, q_max/dt, v_min, v_max [rad/s]; inv_dt 0: no position limits
        self._box_limits = np.zeros((4, m))
        self._box_limits[2], self._box_limits[3] = self._v_lo, self._v_hi
        self._inv_dt = 0.0
        self._q_min_rate, self._q_max_rate = self._box_limits[0], self._box_limits[1]
        if self._q_limits is None:
            self.qp.box_lower[:], self.qp.box_upper[:] = self._v_lo, self._v_hi
        else:
            self._inv_dt = 1.0 / self.dt
            self._q_min_rate[:] = np.asarray(self._q_limits[0], dtype=float) * self._inv_dt
            self._q_max_rate[:] = np.asarray(self._q_limits[1], dtype=float) * self._inv_dt

        self._state = KinematicState(model)
        self.fused_rows: FusedRows | None = None
        tasks = [c.task for c in self.constraints]
        for task in tasks:
            if isinstance(task, JointMargin) and task.dim != m:
                raise ConfigurationError(
                    f"a joint margin of {task.dim} joints on a model of {m}; "
                    "give one limit pair per joint (model.position_limits)"
                )
        joints = _trailing_joint_rows(tasks, self._stack.rows)
        self._joint_rows = joints or []
        """(task, rows) of the ``JointMargin`` rows after the fused ones (their own kernel)."""
        if fused and joints is not None:
            self.fused_rows = FusedRows.build(tasks[: len(tasks) - len(joints)], model)
        if self.fused_rows is not None:
            self._kernel_rows, self._kernel_guard, self._kernel_joints = cycle_kernels.kernels()
        self._hard_components = np.asarray(hard_rows, dtype=np.int64)  # of each hard row
        # the hard rows' Jacobian is the rows' own frame's unless the limits name another
        self._limits_frame = (
            limits.frame
            if limits is not None
            and hard_rows.size
            and self.fused_rows is not None
            and limits.frame != self.fused_rows.frame
            else ""
        )
        self._zero = np.zeros(m)
        self._zero.flags.writeable = False
        self.backend: QPBackend = make_backend(solver, self.qp, **dict(solver_options or {}))
        self.fallback: QPBackend | None = None
        if fallback is not None and fallback != solver:
            self.fallback = make_backend(fallback, self.qp, **dict(fallback_options or {}))
        self.fallback_cycles = 0
        """Cycles solved by the fallback backend after the main one failed."""
        row_map: dict[str, slice] = {}
        for constraint, rows in zip(self.constraints, self._stack.rows, strict=True):
            if constraint.name:
                row_map.setdefault(constraint.name, rows)
        self.row_map: Mapping[str, slice] = MappingProxyType(row_map)
        """Constraint name -> its task rows (a slice into e, g_l, g_u; the first constraint
        of a name wins), for ``write_bounds``."""
        self.refused_writes = 0
        """Bound writes refused (NaN, lower > upper, a velocity limit excluding zero)."""
        self.refusal = ""
        """Why the last refused write was refused."""
        self.status = ControllerStatus.OK
        self.message = ""
        self._ok_cycles = 0
        self._failed_cycles: dict[ControllerStatus, int] = {}
        self._logged: set[ControllerStatus] = set()

    # -- set-up checks --------------------------------------------------------------------
    def _check_frames(self, model: KinematicModel) -> None:
        referenced = set().union(*(c.task.frames() for c in self.constraints))
        if self.limits is not None:
            referenced.add(self.limits.frame)
            if self.limits.frame not in model.frame_names:
                raise ConfigurationError(
                    f"velocity limits refer to frame {self.limits.frame!r}, which the model "
                    f"does not move; model frames: {', '.join(sorted(model.frame_names))}"
                )
        self.world_frames = frozenset(referenced - set(model.frame_names) - {"world"})
        """Frames the observation must provide each cycle."""

    # -- the loop -------------------------------------------------------------------------
    @property
    def task_values(self) -> np.ndarray:
        """e of the last cycle (p,), in task units; read-only view."""
        view = self._e.view()
        view.flags.writeable = False
        return view

    @property
    def status_counts(self) -> dict[ControllerStatus, int]:
        """How many cycles ended with each status since construction."""
        counts = {status: self._failed_cycles.get(status, 0) for status in ControllerStatus}
        counts[ControllerStatus.OK] = self._ok_cycles
        return counts

    def bounds_excess(self, speed_tolerance: float = 0.0, floor: float = 1e-4) -> dict[str, float]:
        """How far the last cycle's task values e lie outside [g_l, g_u], per constraint
        (its largest row, in task units: m for positions), for the constraints outside.

        A phase can stand still outside its bounds (an unreachable goal: the slacks yield),
        so an end on convergence alone does not say the task was met. A row counts as
        outside beyond ``floor + speed_tolerance / k``: a bound that pulls the row back at
        k * excess slower than ``speed_tolerance`` [task units/s] is as close as a test of
        stillness at that speed can tell. Empty before the first solved cycle."""
        if self._ok_cycles == 0:
            return {}
        e = self._e
        excess = np.maximum(np.maximum(self._g_lower - e, e - self._g_upper), 0.0)
        allowed = floor + speed_tolerance / (1.0 if self._gain is None else self._gain)
        out = {}
        for position, constraint in enumerate(self.constraints):
            rows = self._stack.rows[position]
            if np.any(excess[rows] > np.broadcast_to(allowed, excess.shape)[rows]):
                out[constraint.name or f"constraint {position}"] = float(np.max(excess[rows]))
        return out

    def set_task_bounds(self, index: int | str, lower: object, upper: object) -> None:
        """Replace the bounds g_l, g_u of one constraint (by position or name), validated
        (raises ``ConfigurationError``) and kept in ``constraints``; takes effect at the next
        ``compute``. ~15 us: for bounds that change every cycle use ``write_bounds``."""
        position = self._constraint_index(index)
        constraint = self.constraints[position]
        updated = TaskConstraint(
            constraint.task, lower, upper, constraint.weight, constraint.gain, constraint.name
        )
        rows = self._stack.rows[position]
        self._g_lower[rows] = _finite(updated.lower_array)
        self._g_upper[rows] = _finite(updated.upper_array)
        self.constraints = (
            *self.constraints[:position],
            updated,
            *self.constraints[position + 1 :],
        )

    def set_row_bounds(self, lower: np.ndarray, upper: np.ndarray) -> None:
        """Replace g_l, g_u of every task row at once ((p,) arrays, task units): the cheap way
        for bounds that change every cycle (a streamed learner, a teleoperator). The
        constraints keep their original bounds in ``constraints``."""
        lower = np.asarray(lower, dtype=float)
        upper = np.asarray(upper, dtype=float)
        p = self._g_lower.size
        if lower.shape != (p,) or upper.shape != (p,):
            raise ConfigurationError(f"row bounds must be {p} numbers each")
        check_bounds(lower, upper, f"row bounds of phase {self.name!r}")
        np.clip(lower, -INF, INF, out=self._g_lower)
        np.clip(upper, -INF, INF, out=self._g_upper)

    # -- bounds written in place, every cycle ---------------------------------------------
    def rows(self, index: int | str) -> slice:
        """The task rows of one constraint (by position or name): a slice into
        ``task_values``, ``lower_bounds`` and ``upper_bounds``, for ``write_bounds``."""
        return self._stack.rows[self._constraint_index(index)]

    @property
    def lower_bounds(self) -> np.ndarray:
        """g_l as the next ``compute`` uses it (p,), task units; read-only view (+-1e30 is
        no bound). ``constraints`` keep the bounds of construction / ``set_task_bounds``."""
        view = self._g_lower.view()
        view.flags.writeable = False
        return view

    @property
    def upper_bounds(self) -> np.ndarray:
        """g_u as the next ``compute`` uses it (p,), task units; read-only view."""
        view = self._g_upper.view()
        view.flags.writeable = False
        return view

    def write_bounds(self, rows: slice | int | str, lower: BoundValue, upper: BoundValue) -> bool:
        """Write g_l, g_u of task ``rows`` in place (a slice from ``row_map``/``rows``, or a
        constraint's position or name), task units; used from the next ``compute``. The fast
        path for bounds that change every cycle (~1 us for numbers).

        Returns False and leaves the bounds as they were (counted in ``refused_writes``, the
        reason in ``refusal``, logged once) when a bound is NaN, lower > upper, lower is +inf
        or upper -inf: such a bound never reaches the solver. +-inf is a one-sided bound.
        Raises ``ConfigurationError`` for a mistake in the call (unknown constraint, wrong
        number of values). Not thread-safe: write between cycles, from the loop's thread."""
        if type(rows) is not slice:
            rows = self.rows(rows)  # type: ignore[arg-type]
        # hi - lo >= 0 is False for NaN, lower > upper, lower +inf and upper -inf
        if isinstance(lower, _SCALARS) and isinstance(upper, _SCALARS):
            lo, hi = float(lower), float(upper)
            if not hi - lo >= 0.0:
                return self._refuse(f"task bounds [{lo:g}, {hi:g}] of rows {_span(rows)}")
            self._g_lower[rows] = _clip(lo)
            self._g_upper[rows] = _clip(hi)
            return True
        lo_array = self._row_values(lower, rows, "lower")
        hi_array = self._row_values(upper, rows, "upper")
        # NaN fails the first two; after them, hi - lo is never inf - inf
        if not (
            lo_array.max() < math.inf
            and hi_array.min() > -math.inf
            and (hi_array - lo_array).min() >= 0.0
        ):
            return self._refuse(f"task bounds [{lo_array}, {hi_array}] of rows {_span(rows)}")
        np.minimum(np.maximum(lo_array, -INF), INF, out=self._g_lower[rows])
        np.minimum(np.maximum(hi_array, -INF), INF, out=self._g_upper[rows])
        return True

    def _row_values(self, value: BoundValue, rows: slice, side: str) -> np.ndarray:
        return _values(
            value,
            len(range(*rows.indices(self._g_lower.size))),
            f"{side} bounds of rows {_span(rows)}",
        )

    @property
    def velocity_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """The hard twist limits the next ``compute`` uses, (lower (6,), upper (6,)) over
        [v (m/s); omega (rad/s)] of ``limits.frame``; +-inf where there is none (new arrays)."""
        lower, upper = np.full(6, -math.inf), np.full(6, math.inf)
        if self.qp.k:
            lower[self._hard_rows] = self.qp.hard_lower
            upper[self._hard_rows] = self.qp.hard_upper
            lower[lower <= -INF], upper[upper >= INF] = -math.inf, math.inf
        return lower, upper

    def write_velocity_limits(
        self,
        lower: BoundValue | None,
        upper: BoundValue | None,
        rows: slice = TWIST_ROWS,
    ) -> bool:
        """Write the hard limits of twist components ``rows`` (of [v; omega]: ``LINEAR_ROWS``
        [m/s], ``ANGULAR_ROWS`` [rad/s], or all six) in place; ``None`` keeps a side. Used
        from the next ``compute``.

        Returns False and changes nothing (``refused_writes``, ``refusal``) unless every new
        lower limit is <= 0 and every upper >= 0 (no NaN): the hard set always admits standing
        still. Raises ``ConfigurationError`` for a phase without velocity limits, a wrong
        number of values, or a finite limit on a component built without one (it has no hard
        row: give it a finite limit at construction)."""
        qp = self.qp
        if not qp.k:
            raise ConfigurationError(f"phase {self.name!r} has no velocity limits to write")
        if (
            self._hard_all
            and (lower is None or isinstance(lower, _SCALARS))
            and (upper is None or isinstance(upper, _SCALARS))
        ):
            lo = None if lower is None else float(lower)
            hi = None if upper is None else float(upper)
            if (lo is not None and not lo <= 0.0) or (hi is not None and not hi >= 0.0):
                return self._refuse(f"velocity limits [{lo}, {hi}] exclude zero or are NaN")
            if lo is not None:
                qp.hard_lower[rows] = _clip(lo)
            if hi is not None:
                qp.hard_upper[rows] = _clip(hi)
            return True
        count = len(range(*rows.indices(6)))
        values = []
        for side, value, ok in (
            ("lower", lower, np.less_equal),
            ("upper", upper, np.greater_equal),
        ):
            if value is None:
                values.append(None)
                continue
            array = _values(value, count, f"velocity {side} limits of components {_span(rows)}")
            array = np.broadcast_to(array, (count,))
            if not ok(array, 0.0).all():
                return self._refuse(f"velocity {side} limits {array} exclude zero or are NaN")
            values.append(array)
        index = self._hard_index[rows]
        has_row = index >= 0
        sides = list(
            zip(values, (qp.hard_lower, qp.hard_upper), (-math.inf, math.inf), strict=True)
        )
        for value, _, none in sides:
            if value is not None and np.any(value[~has_row] != none):
                raise ConfigurationError(
                    f"phase {self.name!r}: twist components without a hard row (no finite "
                    "limit at construction) take only +-inf"
                )
        for value, target, _ in sides:
            if value is not None:
                target[index[has_row]] = np.clip(value[has_row], -INF, INF)
        return True

    def _refuse(self, what: str) -> bool:
        self.refused_writes += 1
        self.refusal = f"refused {what}; kept the previous bounds"
        if self.refused_writes == 1:
            logger.warning("phase %r: %s (logged once)", self.name, self.refusal)
        return False

    def _constraint_index(self, index: int | str) -> int:
        if isinstance(index, str):
            names = [c.name for c in self.constraints]
            if index not in names:
                raise ConfigurationError(
                    f"no constraint named {index!r}; constraints: {', '.join(map(repr, names))}"
                )
            return names.index(index)
        if not 0 <= index < len(self.constraints):
            raise ConfigurationError(f"constraint index {index} out of range")
        return index

    def reset(self) -> None:
        """Forget the warm start, e.g. before the phase is entered again."""
        self.backend.reset()

    def compute(self, observation: Observation) -> tuple[np.ndarray, ControllerStatus]:
        """One control cycle: returns (c_dot of shape (m,), status). Never raises."""
        try:
            return self._compute(observation)
        except Exception as exc:  # the loop must survive anything a plant can send
            return self._stop(ControllerStatus.INVALID_OBSERVATION, f"{type(exc).__name__}: {exc}")

    def _compute(self, observation: Observation) -> tuple[np.ndarray, ControllerStatus]:
        q = observation.q
        if type(q) is not np.ndarray or q.dtype != np.float64:
            q = np.asarray(q, dtype=float)
        if q.shape != (self.model.nq,):
            return self._stop(
                ControllerStatus.INVALID_OBSERVATION,
                f"q has shape {q.shape}, expected ({self.model.nq},)",
            )
        if not _all_finite(q):
            return self._stop(ControllerStatus.INVALID_OBSERVATION, "q contains NaN or inf")
        qp = self.qp
        fused = self.fused_rows
        if fused is None:
            stop = self._fill_per_row(q, observation.frames)
            if stop is not None:
                return self._stop(ControllerStatus.INVALID_OBSERVATION, stop)
        else:
            missing = fused.copy_world(observation.frames)
            if missing is not None:
                return self._stop(
                    ControllerStatus.INVALID_OBSERVATION, f"observation lacks frame {missing!r}"
                )
            model = self.model
            model.update(q)
            rotation, origin = model.frame_pose(fused.frame)
            jacobian = model.frame_jacobian(fused.frame)
            limits = model.frame_jacobian(self._limits_frame) if self._limits_frame else jacobian
            code = self._kernel_rows(
                q,
                rotation,
                origin,
                jacobian,
                limits,
                fused.world,
                fused.plan,
                self._hard_components,
                self._task,
                self._box_limits,
                self._inv_dt,
                qp.A,
                qp.bounds,
            )
            if code:
                return self._stop(
                    ControllerStatus.INVALID_OBSERVATION,
                    f"pose of frame {fused.world_frames[code - 1]!r} contains NaN or inf",
                )
            for task, rows in self._joint_rows:  # e, J and eqs. 17-18 for the joint rows
                self._kernel_joints(
                    q,
                    task.lower_array,
                    task.upper_array,
                    rows.start,
                    qp.k,
                    self._task,
                    qp.A,
                    qp.bounds,
                )

        s, outcome = self.backend.solve()
        if outcome is not SolveOutcome.SOLVED and self.fallback is not None:
            self._note_fallback()
            s, outcome = self.fallback.solve()
        if outcome is not SolveOutcome.SOLVED:
            status = (
                ControllerStatus.INFEASIBLE
                if outcome is SolveOutcome.INFEASIBLE
                else ControllerStatus.SOLVER_FAILED
            )
            failed = self.fallback if self.fallback is not None else self.backend
            return self._stop(status, failed.message)
        if fused is None:
            c_dot = self._make_safe(s[: qp.m])
        else:
            c_dot = np.empty(qp.m)
            if not self._kernel_guard(s, qp.bounds, qp.A, qp.k, c_dot):
                self.message = "solver returned a non-finite command"
                c_dot = None
        if c_dot is None:
            return self._stop(ControllerStatus.SOLVER_FAILED, self.message)
        self.status = ControllerStatus.OK
        self._ok_cycles += 1
        return c_dot, ControllerStatus.OK

    def _fill_per_row(self, q: np.ndarray, frames: Mapping[str, Pose]) -> str | None:
        """The per-row path: the task stack, then the bounds in NumPy; why the observation
        is refused, or None."""
        for frame in self.world_frames:
            pose = frames.get(frame)
            if pose is None:
                return f"observation lacks frame {frame!r}"
            if not (_all_finite(pose[0].ravel()) and _all_finite(pose[1])):
                return f"pose of frame {frame!r} contains NaN or inf"
        qp, state = self.qp, self._state
        state.set(q, frames)
        e = self._e
        self._stack.evaluate(state, e, qp.J)
        # eqs. 17-18: l_A = g_l - e, u_A = g_u - e (times the gain, 1/s in the paper)
        np.subtract(self._task[:2], e, out=qp.task)
        if self._gain is not None:
            qp.task *= self._gain
        if qp.k:
            qp.G[:] = state.jacobian(self.limits.frame)[self._hard_rows]
        if self._q_limits is not None:
            self._update_box(q)
        return None

    def _update_box(self, q: np.ndarray) -> None:
        """Controllable bounds: model velocity limits intersected with the joint position
        limits one period ahead, (limit - q) / dt. Zero stays inside the box, so the hard set
        is never empty: a joint already beyond a limit may stop or move back."""
        lo, hi = self.qp.box_lower, self.qp.box_upper
        t = q * self._inv_dt
        np.subtract(self._q_min_rate, t, out=lo)  # (q_min - q) / dt
        np.maximum(lo, self._v_lo, out=lo)
        np.minimum(lo, 0.0, out=lo)  # beyond a limit: stay or move back, never further out
        np.subtract(self._q_max_rate, t, out=hi)
        np.minimum(hi, self._v_hi, out=hi)
        np.maximum(hi, 0.0, out=hi)

    def _make_safe(self, c_dot: np.ndarray) -> np.ndarray | None:
        """Remove the solver's tolerance-level excursions from the hard set.

        The box is enforced exactly by clipping; hard rows G c_dot in [lo, hi] (which admit
        zero) by scaling c_dot toward zero. Returns None if c_dot is not finite."""
        qp = self.qp
        c_dot = np.minimum(np.maximum(c_dot, qp.box_lower), qp.box_upper)
        if not _all_finite(c_dot):
            self.message = "solver returned a non-finite command"
            return None
        if qp.k:
            rows = qp.G @ c_dot
            above, below = rows > qp.hard_upper, rows < qp.hard_lower
            if above.any() or below.any():
                with np.errstate(divide="ignore", invalid="ignore"):
                    ratio = np.where(rows > 0, qp.hard_upper, qp.hard_lower) / rows
                c_dot = c_dot * max(0.0, float(np.min(ratio[above | below])))
        return c_dot

    def _note_fallback(self) -> None:
        self.fallback_cycles += 1
        if self.fallback_cycles == 1:
            logger.info(
                "phase %r: %s; cycle solved by fallback %s (logged once)",
                self.name,
                self.backend.message,
                self.fallback.name,
            )

    def _stop(self, status: ControllerStatus, message: str) -> tuple[np.ndarray, ControllerStatus]:
        self.status = status
        self.message = message
        self._failed_cycles[status] = self._failed_cycles.get(status, 0) + 1
        if status not in self._logged:
            self._logged.add(status)
            logger.warning(
                "phase %r: %s (%s); commanding zero velocity (logged once)",
                self.name,
                status.value,
                message,
            )
        return self._zero, status
