"""QP backends for ``SlackQP``: native DAQP (the default), warm-started OSQP, ProxQP, and any
qpsolvers solver by name.

Every backend reads the SlackQP buffers, solves, and returns ``(s, outcome)``; ``s`` is
None unless the outcome is SOLVED. No backend raises from ``solve``: the controller turns a
failure into a zero command (the control loop never raises).
"""

from __future__ import annotations

import ctypes
import enum
import warnings
from abc import ABC, abstractmethod
from typing import Any

import numpy as np
import scipy.sparse as sp

from cbmc.errors import SolverUnavailableError
from cbmc.qp.slack_qp import INF, SlackQP


class SolveOutcome(enum.IntEnum):
    SOLVED = 0
    INFEASIBLE = 1
    FAILED = 2


class QPBackend(ABC):
    """One solver instance bound to one SlackQP (one motion phase)."""

    name: str = ""

    def __init__(self, qp: SlackQP) -> None:
        self.qp = qp
        self.message = ""  # solver's own words for the last non-SOLVED outcome

    @abstractmethod
    def solve(self) -> tuple[np.ndarray | None, SolveOutcome]:
        """Solve the QP as its buffers stand now."""

    def reset(self) -> None:  # noqa: B027 - backends without a warm start have nothing to do
        """Forget any warm start (e.g. when a phase is re-entered)."""

    def _fail(self, outcome: SolveOutcome, message: str) -> tuple[None, SolveOutcome]:
        self.message = message
        return None, outcome


class OsqpBackend(QPBackend):
    """Native OSQP: set up once per phase, then ``update`` + warm-started ``solve``.

    OSQP's constraint matrix is [[I_m, 0], A] in CSC form, with the bounds exactly
    ``qp.lower``/``qp.upper``; per cycle the backend copies A's first m columns (J and G)
    into its CSC data (OSQP reads columns, the shared layout stores rows) and nothing else.
    """

    name = "osqp"
    DEFAULTS: dict[str, Any] = {
        "verbose": False,
        "warm_starting": True,
        "polishing": False,
        "eps_abs": 1e-6,
        "eps_rel": 1e-6,
        "check_termination": 5,
        "max_iter": 400,  # bounds a cycle to ~0.2 ms; the controller's fallback takes over
    }

    def __init__(self, qp: SlackQP, **options: Any) -> None:
        super().__init__(qp)
        import osqp

        m, p, k = qp.m, qp.p, qp.k
        per_column = 1 + k + p
        # CSC data: column j < m is [its box row; A[:, j]], slack column i its task row only
        self._data = np.ones(m * per_column + p)
        self._columns = self._data[: m * per_column].reshape(m, per_column)
        self._columns[:, 1:] = qp.A[:, :m].T
        indices = np.concatenate(
            [np.r_[j, m : m + k + p] for j in range(m)] + [np.arange(m + k, m + k + p)]
        )
        indptr = np.concatenate(
            [np.arange(m + 1) * per_column, m * per_column + np.arange(1, p + 1)]
        )
        shape = (m + k + p, qp.n)
        # set up with all-ones values so that no structural entry is taken for a zero
        a_matrix = sp.csc_matrix(
            (np.ones_like(self._data), indices.astype(np.int64), indptr.astype(np.int64)),
            shape=shape,
        )
        p_matrix = sp.csc_matrix(sp.diags(2.0 * qp.weights))
        settings = {**self.DEFAULTS, **options}
        self._osqp = osqp.OSQP()
        self._osqp.setup(
            P=p_matrix, q=np.zeros(qp.n), A=a_matrix, l=qp.lower, u=qp.upper, **settings
        )
        self._solver = self._osqp._solver  # native object: skips the wrapper's per-call cost
        status = osqp.SolverStatus
        self._ok = (int(status.OSQP_SOLVED), int(status.OSQP_SOLVED_INACCURATE))
        self._infeasible = (
            int(status.OSQP_PRIMAL_INFEASIBLE),
            int(status.OSQP_PRIMAL_INFEASIBLE_INACCURATE),
        )
        self._status_names = {int(v): k for k, v in status.__members__.items()}

    def solve(self) -> tuple[np.ndarray | None, SolveOutcome]:
        qp, solver = self.qp, self._solver
        self._columns[:, 1:] = qp.A[:, : qp.m].T
        solver.update_data_vec(q=None, l=qp.lower, u=qp.upper)
        solver.update_data_mat(P_x=None, P_i=None, A_x=self._data, A_i=None)
        solver.solve()
        status = solver.info.status_val
        if status in self._ok:
            return solver.solution.x, SolveOutcome.SOLVED
        name = self._status_names.get(int(status), str(status))
        if status in self._infeasible:
            return self._fail(SolveOutcome.INFEASIBLE, f"OSQP: {name}")
        return self._fail(SolveOutcome.FAILED, f"OSQP: {name}")

    def reset(self) -> None:
        self._solver.warm_start(x=np.zeros(self.qp.n), y=np.zeros(self.qp.lower.size))


class DaqpBackend(QPBackend):
    """DAQP (dual active set, exact on small dense QPs) on a workspace set up once per phase.

    DAQP reads the shared layout as it is: ``qp.A`` for its general rows and
    ``qp.upper``/``qp.lower`` with the first m entries as simple bounds on c_dot. Each cycle
    updates A and the bounds and starts from the previous cycle's active set (``reset``
    forgets it)."""

    name = "daqp"
    _MESSAGES = {
        -1: "primal infeasible",
        -2: "cycling",
        -3: "unbounded",
        -4: "iteration limit",
        -5: "non-convex",
        -6: "initial point infeasible",
    }

    def __init__(self, qp: SlackQP, **options: Any) -> None:
        super().__init__(qp)
        import daqp

        self._daqp = daqp
        self._H = np.diag(2.0 * qp.weights)
        self._f = np.zeros(qp.n)
        self._options = options
        self._setup()

    def _setup(self) -> None:
        """A new workspace (no active set yet); a failed set-up shows in the next solve."""
        qp = self.qp
        self._model = self._daqp.Model()
        sense = np.zeros(qp.lower.size, dtype=ctypes.c_int)
        self._model.setup(self._H, self._f, qp.A, qp.upper, qp.lower, sense)
        if self._options:
            self._model.settings = {**self._model.settings, **self._options}
        self._update = self._model.update
        self._solve = self._model.solve

    def solve(self) -> tuple[np.ndarray | None, SolveOutcome]:
        qp = self.qp
        updated = self._update(A=qp.A, bupper=qp.upper, blower=qp.lower)
        if updated < 0:  # the workspace kept the previous data: never solve those
            return self._fail(SolveOutcome.FAILED, f"DAQP: update failed (exit flag {updated})")
        x, _, exitflag, _ = self._solve()
        if exitflag in (1, 2):
            return x, SolveOutcome.SOLVED
        reason = self._MESSAGES.get(exitflag, f"exit flag {exitflag}")
        outcome = SolveOutcome.INFEASIBLE if exitflag == -1 else SolveOutcome.FAILED
        return self._fail(outcome, f"DAQP: {reason}")

    def reset(self) -> None:
        self._setup()


class _DenseBackend(QPBackend):
    """Backends that bound every variable: simple bounds over all of s (the slack part
    +-INF, the c_dot part copied from ``qp.box`` each cycle) and the rows of ``qp.A``."""

    def __init__(self, qp: SlackQP) -> None:
        super().__init__(qp)
        self._H = np.diag(2.0 * qp.weights)
        self._simple = np.empty((2, qp.n))
        self._simple[0], self._simple[1] = -INF, INF
        self._box_lower, self._box_upper = self._simple
        m = qp.m
        self._row_lower, self._row_upper = qp.lower[m:], qp.upper[m:]

    def _fill(self) -> None:
        self._simple[:, : self.qp.m] = self.qp.box


class ProxqpBackend(_DenseBackend):
    """ProxQP (proxsuite) dense, with box constraints, started from the previous x and y."""

    name = "proxqp"

    def __init__(self, qp: SlackQP, **options: Any) -> None:
        super().__init__(qp)
        from proxsuite import proxqp

        self._proxqp = proxqp
        self._solver = proxqp.dense.QP(qp.n, 0, qp.p + qp.k, True)
        # eps_primal_inf 1e-9 (default 1e-4): fewer false "infeasible" reports on these
        # ill-conditioned QPs (mu = 0.001 vs w_t = 1); a truly infeasible hard set then ends
        # at max_iter, reported as a failure. 200 iterations bound a cycle; 3-7 are typical.
        settings = {
            "eps_abs": 1e-6,
            "eps_primal_inf": 1e-9,
            "max_iter": 200,
            "verbose": False,
            **options,
        }
        for key, value in settings.items():
            setattr(self._solver.settings, key, value)
        self._fill()
        self._solver.init(
            self._H,
            np.zeros(qp.n),
            None,
            None,
            self.qp.A,
            self._row_lower,
            self._row_upper,
            self._box_lower,
            self._box_upper,
        )
        # Warm-starting the proximal parameters too (WARM_START_WITH_PREVIOUS_RESULT) made
        # ProxQP 0.8 report false infeasibility and wrong "solved" points in ~3% of the cycles
        # of tests/test_controller.py's stress test; reusing only the previous x, y does not.
        self._warm = proxqp.InitialGuess.COLD_START_WITH_PREVIOUS_RESULT
        self._solver.settings.initial_guess = self._warm
        self._solved = proxqp.QPSolverOutput.PROXQP_SOLVED
        self._infeasible = proxqp.QPSolverOutput.PROXQP_PRIMAL_INFEASIBLE

    def solve(self) -> tuple[np.ndarray | None, SolveOutcome]:
        self._fill()
        self._solver.update(
            C=self.qp.A,
            l=self._row_lower,
            u=self._row_upper,
            l_box=self._box_lower,
            u_box=self._box_upper,
        )
        self._solver.solve()
        status = self._solver.results.info.status
        if status == self._solved:
            return self._solver.results.x, SolveOutcome.SOLVED
        outcome = SolveOutcome.INFEASIBLE if status == self._infeasible else SolveOutcome.FAILED
        return self._fail(outcome, f"ProxQP: {status.name}")

    def reset(self) -> None:
        self._solver.settings.initial_guess = self._proxqp.InitialGuess.NO_INITIAL_GUESS
        self._solver.solve()
        self._solver.settings.initial_guess = self._warm


class QpsolversBackend(_DenseBackend):
    """Any solver of qpsolvers, through ``qpsolvers.solve_problem``: set up anew each cycle.

    Two-sided rows become G s <= h with infinite sides dropped. General, but slow (setup
    every cycle); use it to compare solvers, not in a real-time loop.
    """

    def __init__(self, qp: SlackQP, solver: str, **options: Any) -> None:
        super().__init__(qp)
        import qpsolvers

        self._qpsolvers = qpsolvers
        self.name = f"qpsolvers:{solver}"
        self._solver_name = solver
        self._sparse = solver in qpsolvers.sparse_solvers
        self._options = options

    def solve(self) -> tuple[np.ndarray | None, SolveOutcome]:
        self._fill()
        n = self.qp.n
        lo, hi = self._row_lower, self._row_upper
        up, down = hi < INF, lo > -INF
        g = np.vstack([self.qp.A[up], -self.qp.A[down]])
        h = np.concatenate([hi[up], -lo[down]])
        lb = np.where(self._box_lower > -INF, self._box_lower, -np.inf)
        ub = np.where(self._box_upper < INF, self._box_upper, np.inf)
        p_matrix = sp.csc_matrix(self._H) if self._sparse else self._H
        if h.size:
            g_matrix = sp.csc_matrix(g) if self._sparse else g
            problem = self._qpsolvers.Problem(p_matrix, np.zeros(n), g_matrix, h, lb=lb, ub=ub)
        else:
            problem = self._qpsolvers.Problem(p_matrix, np.zeros(n), lb=lb, ub=ub)
        try:
            with warnings.catch_warnings():  # failures are reported through the outcome
                warnings.simplefilter("ignore")
                solution = self._qpsolvers.solve_problem(
                    problem, solver=self._solver_name, **self._options
                )
        except Exception as exc:  # a third-party solver may raise anything
            return self._fail(SolveOutcome.FAILED, f"{self.name}: {exc}")
        if solution.found and solution.x is not None and np.all(np.isfinite(solution.x)):
            return np.asarray(solution.x), SolveOutcome.SOLVED
        return self._fail(SolveOutcome.FAILED, f"{self.name}: no solution found")


DEFAULT_SOLVER = "daqp"
"""The backend every controller, episode and command uses unless told otherwise: DAQP is
exact and the fastest measured here (docs/controller.md)."""

NATIVE_BACKENDS: dict[str, type[QPBackend]] = {
    "osqp": OsqpBackend,
    "daqp": DaqpBackend,
    "proxqp": ProxqpBackend,
}


def available_solvers() -> list[str]:
    """Every name ``make_backend`` accepts on this installation."""
    import qpsolvers

    native = [name for name in NATIVE_BACKENDS if _importable(name)]
    return native + [f"qpsolvers:{name}" for name in qpsolvers.available_solvers]


def _importable(name: str) -> bool:
    module = {"osqp": "osqp", "daqp": "daqp", "proxqp": "proxsuite"}[name]
    try:
        __import__(module)
    except ImportError:
        return False
    return True


def make_backend(name: str, qp: SlackQP, **options: Any) -> QPBackend:
    """Backend by name: ``daqp`` (``DEFAULT_SOLVER``), ``osqp``, ``proxqp``, or
    ``qpsolvers:<solver>`` (a bare qpsolvers name that is not native also works)."""
    import qpsolvers

    if name in NATIVE_BACKENDS and _importable(name):
        return NATIVE_BACKENDS[name](qp, **options)
    generic = name.removeprefix("qpsolvers:")
    if generic in qpsolvers.available_solvers:
        return QpsolversBackend(qp, generic, **options)
    raise SolverUnavailableError(
        f"unknown or uninstalled QP solver {name!r}; available here: "
        + ", ".join(available_solvers())
    )
