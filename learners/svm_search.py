"""Paper 003's learning from failed and successful demonstrations: a degree-2 polynomial SVM
over task states, the search for initial parameters on its success side (Algorithm 1) and
the refinement rules learned from how demonstrators recovered from failures (Algorithm 2).

A state is one row of numbers: the context (paper 003: the amount to pour p, the table's
speed v, the fill f), held fixed in a search, and the parameters the robot chooses (alpha,
omega, t_p, alpha_f). The classes below work on plain arrays; ``SVMSearch`` puts them
together on the turntable's demonstrations (``data/turntable.csv``, rows as
``cbmc.runner.turntable_demos.read_rows`` gives them): ``plan(context)`` is Algorithm 1,
``refine(state, penalty)`` Algorithm 2, for the retry loop of ``cbmc evaluate --learner svm``.

- ``QuadraticSVM``: scikit-learn's ``SVC(kernel="poly", degree=2)`` on standardised states,
  C, gamma and coef0 chosen by 10-fold cross-validation (paper 003: degree 2 chosen that
  way, 70.7 % accuracy on 170 demonstrations). Its decision function collapses to a
  quadratic form, f(z) = z^T A z + g^T z + c on the standardised state z (with support
  vectors s_i, dual coefficients a_i: (gamma s_i.z + r)^2 summed gives A = gamma^2 sum a_i
  s_i s_i^T, g = 2 gamma r sum a_i s_i, c = r^2 sum a_i + b), evaluated for many states at
  once without the support vectors.
- ``search_parameters`` (Algorithm 1): a grid of ``levels`` values per parameter over the
  demonstrated range, the context held; the candidates classified success; for each, the
  nearest successful demonstration s' (weighted Euclidean distance) and a line search from
  the candidate toward s' (context held) for the success state closest to s'; of those, the
  one nearest to any demonstration.
- ``RefinementRules`` (Algorithm 2): for each failed demonstration and the parameter its
  demonstrator said they would change, the smallest change that the classifier calls a
  success (a line search), normalised by the parameter's value; per parameter a straight
  line of that change against the signed penalty (over-pour +, under-pour -). ``refine``
  takes the failed demonstration nearest to a failed try (in standardised units), its
  parameter, and changes it by the line's value at the try's penalty.
- ``VolumeModel`` (ours, beyond the paper): what the failures also hold is how much each
  pour moved. A Gaussian process (scikit-learn, RBF kernel with a length scale per column
  plus white noise, standardised inputs) regresses the volume out of the cup [ml] on the
  state without p, from every demonstration the turntable's window did not cut short,
  successes and failures alike. ``SVMSearch.plan_volume`` starts from Algorithm 1's omega
  and chooses alpha, t_p and alpha_f on a grid (``SVMSearch._aim``): of the pours that end
  their tilt before the window closes and whose prediction lands within ``TOLERANCE_ML``
  of p with two standard deviations to spare, the one that pours no faster than the
  demonstrators' typical rate (the demonstrations' spill grows with the rate), then the
  surest (where none is that sure: the final tilt allowed past the demonstrated ones, then
  omega weighed too, as it is where the sure pours are all faster than typical; then the
  best chance to land in the band); ``recover_volume`` the
  next try's after a miss (the model shifted by the miss the robot measured). Both take
  the time the window leaves when the pour begins, which the robot knows only then
  (``cbmc.runner.turntable.run_turntable_pour``'s ``plan``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np


class QuadraticSVM:
    """Degree-2 polynomial SVM on standardised states, chosen by cross-validation."""

    def __init__(
        self,
        cs: Sequence[float] = (0.1, 1.0, 10.0, 100.0),
        coef0s: Sequence[float] = (0.0, 1.0),
        gammas: Sequence[float | str] = ("scale", 0.1, 1.0),
        folds: int = 10,
        seed: int = 0,
    ) -> None:
        self.cs, self.coef0s, self.gammas = tuple(cs), tuple(coef0s), tuple(gammas)
        self.folds, self.seed = folds, seed

    def fit(self, states: np.ndarray, success: np.ndarray) -> QuadraticSVM:
        """Fit on (N, D) states and (N,) success flags (1: success, 0: failure)."""
        from sklearn.model_selection import GridSearchCV, StratifiedKFold
        from sklearn.svm import SVC

        x, y = np.asarray(states, dtype=float), np.asarray(success).astype(int)
        if x.ndim != 2 or len(x) != len(y):
            raise ValueError(f"states (N, D) and N flags expected, got {x.shape} and {y.shape}")
        if set(np.unique(y)) != {0, 1}:
            raise ValueError("the demonstrations must hold successes and failures")
        self.mean_, self.scale_ = x.mean(axis=0), x.std(axis=0)
        self.scale_[self.scale_ <= 1e-12] = 1.0
        z = (x - self.mean_) / self.scale_
        folds = min(self.folds, int(np.bincount(y).min()))
        grid = GridSearchCV(
            SVC(kernel="poly", degree=2),
            {"C": list(self.cs), "coef0": list(self.coef0s), "gamma": list(self.gammas)},
            cv=StratifiedKFold(folds, shuffle=True, random_state=self.seed),
        )
        grid.fit(z, y)
        svc = grid.best_estimator_
        self.svc_, self.cv_accuracy_, self.params_ = svc, float(grid.best_score_), grid.best_params_
        gamma, r = float(svc._gamma), float(svc.coef0)
        a, s = svc.dual_coef_[0], svc.support_vectors_
        self.A_ = gamma**2 * (s.T * a) @ s
        self.g_ = 2.0 * gamma * r * (a @ s)
        self.c_ = r**2 * float(a.sum()) + float(svc.intercept_[0])
        return self

    def decision(self, states: np.ndarray) -> np.ndarray:
        """The SVM's decision function for (..., D) raw states (> 0: success)."""
        z = (np.asarray(states, dtype=float) - self.mean_) / self.scale_
        return np.einsum("...i,ij,...j->...", z, self.A_, z) + z @ self.g_ + self.c_

    def success(self, states: np.ndarray) -> np.ndarray:
        return self.decision(states) > 0.0

    def fit_report(self) -> list[dict[str, Any]]:
        return [
            {"model": "SVM, polynomial degree 2", "cv_accuracy": self.cv_accuracy_, **self.params_}
        ]


def distance_weights(states: np.ndarray, success: np.ndarray) -> np.ndarray:
    """Per-dimension weights of the distance (paper 003: from how far the success and failure
    means lie apart), in units of each dimension's spread; all ones where they coincide."""
    x, y = np.asarray(states, dtype=float), np.asarray(success).astype(bool)
    spread = x.std(axis=0)
    spread[spread <= 1e-12] = 1.0
    apart = np.abs(x[y].mean(axis=0) - x[~y].mean(axis=0)) / spread
    return np.where(apart > 1e-12, apart, 1.0) / spread


def search_parameters(
    svm: QuadraticSVM,
    states: np.ndarray,
    success: np.ndarray,
    context: Sequence[float],
    levels: int = 10,
    steps: int = 50,
) -> np.ndarray:
    """Algorithm 1: the parameters (the state's columns after the context) for ``context``
    (its first columns). Where no candidate is classified a success (a context the
    demonstrations' successes did not reach), the candidates of the largest decision value
    (the nearest the boundary, 1 % of the grid) go on in their place."""
    x, ok = np.asarray(states, dtype=float), np.asarray(success).astype(bool)
    k = len(context)
    lo, hi = x[:, k:].min(axis=0), x[:, k:].max(axis=0)
    axes = [np.linspace(a, b, levels) for a, b in zip(lo, hi, strict=True)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(lo))
    candidates = np.column_stack([np.tile(context, (len(grid), 1)), grid])
    decision = svm.decision(candidates)
    if (decision > 0.0).any():
        candidates = candidates[decision > 0.0]
    else:
        candidates = candidates[np.argsort(decision)[-max(1, len(candidates) // 100) :]]
    w = distance_weights(x, ok)
    good = x[ok]
    nearest = good[np.argmin(_distances(candidates, good, w), axis=1)]  # s' of each s
    target = nearest.copy()
    target[:, :k] = context  # the line keeps the context
    gammas = np.linspace(1.0, 0.0, steps + 1)  # from s' back to s: the first success found
    line = candidates[None] + gammas[:, None, None] * (target - candidates)[None]
    # the first success from s' on (s itself, gamma 0, is one); for fallback candidates the
    # first state at least as near the boundary as s
    level = np.minimum(svm.decision(candidates), 0.0)
    first = np.argmax(svm.decision(line) >= level[None], axis=0)
    found = line[first, np.arange(len(candidates))]  # s'' per candidate
    best = int(np.argmin(_distances(found, x, w).min(axis=1)))
    return found[best, k:]


def _distances(a: np.ndarray, b: np.ndarray, w: np.ndarray) -> np.ndarray:
    """(len(a), len(b)) weighted Euclidean distances."""
    return np.sqrt((((a[:, None, :] - b[None, :, :]) * w) ** 2).sum(axis=-1))


@dataclass
class RefinementRules:
    """Algorithm 2's rules: per parameter (a column index) a line of the normalised change
    against the signed penalty (fitted by ``fit``)."""

    svm: QuadraticSVM
    steps: int = 200

    def fit(
        self,
        failures: np.ndarray,
        penalties: np.ndarray,
        chosen: Sequence[int],
        bounds: tuple[np.ndarray, np.ndarray],
    ) -> RefinementRules:
        """``failures`` (M, D) failed demonstrations, their signed ``penalties`` (M,), the
        column each demonstrator chose to change, and the (lower, upper) range of every
        column (where the line search may look)."""
        self.failures_ = np.asarray(failures, dtype=float)
        self.chosen_ = np.asarray(chosen, dtype=int)
        points: dict[int, list[tuple[float, float]]] = {}
        for state, penalty, j in zip(self.failures_, penalties, self.chosen_, strict=True):
            change = self._smallest_change(state, int(j), bounds)
            if change is not None and abs(state[j]) > 1e-12:
                points.setdefault(int(j), []).append((float(penalty), change / state[j]))
        self.lines_ = {}
        for j, pts in points.items():
            p = np.array(pts)
            if len(p) >= 2 and np.ptp(p[:, 0]) > 0:
                self.lines_[j] = tuple(np.polyfit(p[:, 0], p[:, 1], 1))
            else:
                self.lines_[j] = (0.0, float(p[:, 1].mean()))
        return self

    def _smallest_change(
        self, state: np.ndarray, j: int, bounds: tuple[np.ndarray, np.ndarray]
    ) -> float | None:
        """The smallest change of column j (either way) that the classifier calls success
        (None where it calls none on the line: that demonstration gives no point)."""
        values = np.linspace(bounds[0][j], bounds[1][j], self.steps + 1)
        tries = np.tile(state, (len(values), 1))
        tries[:, j] = values
        ok = self.svm.success(tries)
        if not ok.any():
            return None
        changes = values[ok] - state[j]
        return float(changes[np.argmin(np.abs(changes))])

    def refine(self, state: np.ndarray, penalty: float) -> np.ndarray:
        """The next try after a failed ``state`` with signed ``penalty``: the parameter the
        nearest failed demonstration's demonstrator changed, by the rule's relative change."""
        state = np.asarray(state, dtype=float)
        usable = np.isin(self.chosen_, list(self.lines_))
        if not usable.any():
            return state.copy()
        scale = self.svm.scale_  # in the classifier's standardised units
        distances = np.linalg.norm((self.failures_[usable] - state) / scale, axis=1)
        j = int(self.chosen_[usable][np.argmin(distances)])
        slope, offset = self.lines_[j]
        out = state.copy()
        out[j] = state[j] * (1.0 + slope * penalty + offset)
        return out


@dataclass
class RecoveryRules:
    """Our rule beside Algorithm 2, learned from the demonstrators' own recoveries: for each
    parameter, how much the outcome [ml] moved per relative change of it when a demonstrator
    changed it between two pours of a task (least squares through the origin over those
    pairs: the outcome's sensitivity s_j [ml per unit relative change]). ``refine`` changes
    the parameter Algorithm 2 would name (the nearest failed demonstration's, among those
    with ``min_pairs`` pairs whose step, at most +-``max_step`` and within the caller's upper
    limits, mends at least half the miss; else the one that mends most) by -error / s_j."""

    min_pairs: int = 3
    max_step: float = 0.5

    def fit(
        self,
        before: np.ndarray,
        after: np.ndarray,
        moved_ml: np.ndarray,
        named: Sequence[int],
        failures: np.ndarray,
        scale: np.ndarray,
    ) -> RecoveryRules:
        """``before``/``after``: (M, D) states of M pairs of consecutive pours of a task,
        ``moved_ml`` (M,) how much more the second left the cup [ml]; ``named``: the column
        each pair's first demonstrator named (M entries), then each failed demonstration's
        (K entries, for ``failures`` (K, D)); ``scale``: the state's units (distances)."""
        before, after = np.asarray(before, float), np.asarray(after, float)
        m = len(before)
        self.sensitivity_: dict[int, float] = {}
        self.pairs_: dict[int, int] = {}
        relative = (after - before) / np.where(np.abs(before) > 1e-12, before, 1.0)
        for j in sorted(set(int(k) for k in named[:m])):
            rows = [i for i in range(m) if named[i] == j and abs(relative[i, j]) > 1e-9]
            if len(rows) >= self.min_pairs:
                r, dv = relative[rows, j], np.asarray(moved_ml, float)[rows]
                self.sensitivity_[j] = float(r @ dv / (r @ r))
                self.pairs_[j] = len(rows)
        self.failures_ = np.asarray(failures, float)
        self.named_ = np.asarray(named[m:], dtype=int)
        self.scale_ = np.asarray(scale, float)
        return self

    def refine(
        self, state: np.ndarray, error_ml: float, upper: dict[int, float] | None = None
    ) -> np.ndarray:
        """The next try after ``state`` whose outcome missed by ``error_ml`` (out - goal);
        ``upper``: the most a column may become (the pour time the window leaves)."""
        state = np.asarray(state, dtype=float)
        out = state.copy()
        if not self.sensitivity_:
            return out
        upper = upper or {}

        def step(j: int) -> float:
            """The relative change of column j, within max_step and its upper limit."""
            wanted = -error_ml / self.sensitivity_[j] if self.sensitivity_[j] else 0.0
            wanted = float(np.clip(wanted, -self.max_step, self.max_step))
            if j in upper and abs(state[j]) > 1e-12:
                wanted = min(wanted, upper[j] / state[j] - 1.0)
            return wanted

        def mends(j: int) -> float:
            """How much of the miss [ml] the step of column j takes back (signed)."""
            return -self.sensitivity_[j] * step(j) * float(np.sign(error_ml))

        able = [j for j in self.sensitivity_ if mends(j) >= abs(error_ml) / 2]
        usable = np.isin(self.named_, able)
        if usable.any():
            distances = np.linalg.norm((self.failures_[usable] - state) / self.scale_, axis=1)
            j = int(self.named_[usable][np.argmin(distances)])
        else:  # no named parameter can mend half the miss: the strongest one
            j = max(self.sensitivity_, key=mends)
        out[j] = state[j] * (1.0 + step(j))
        return out


class VolumeModel:
    """The volume a pour moves out of the cup [ml] from its state (see the module): a
    Gaussian process on the columns ``columns`` of the states (standardised)."""

    def __init__(self, columns: Sequence[int], seed: int = 0) -> None:
        self.columns, self.seed = tuple(columns), seed

    def fit(self, states: np.ndarray, out_ml: np.ndarray) -> VolumeModel:
        """Fit on (N, D) states and the (N,) volumes out of the cup [ml] they moved."""
        from sklearn.gaussian_process import GaussianProcessRegressor
        from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel

        x = np.asarray(states, dtype=float)[:, self.columns]
        y = np.asarray(out_ml, dtype=float)
        if len(x) != len(y) or len(x) < 2 * x.shape[1]:
            raise ValueError(f"{len(y)} volumes for {len(x)} states of {x.shape[1]} columns")
        self.mean_, self.scale_ = x.mean(axis=0), x.std(axis=0)
        self.scale_[self.scale_ <= 1e-12] = 1.0
        kernel = ConstantKernel() * RBF(np.ones(x.shape[1])) + WhiteKernel()
        self.gp_ = GaussianProcessRegressor(
            kernel, normalize_y=True, n_restarts_optimizer=2, random_state=self.seed
        ).fit((x - self.mean_) / self.scale_, y)
        self.count_ = len(y)
        return self

    def predict(self, states: np.ndarray) -> np.ndarray:
        """The volume out of the cup [ml] for (..., D) states."""
        z, shape = self._inputs(states)
        return self.gp_.predict(z).reshape(shape)

    def predict_std(self, states: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The volume out of the cup [ml] for (..., D) states and its standard deviation
        [ml] (large where the demonstrations are far)."""
        z, shape = self._inputs(states)
        mean, std = self.gp_.predict(z, return_std=True)
        return mean.reshape(shape), std.reshape(shape)

    def _inputs(self, states: np.ndarray) -> tuple[np.ndarray, tuple[int, ...]]:
        """The model's standardised (N, columns) inputs for (..., D) states, and (...)."""
        x = np.asarray(states, dtype=float)
        z = (x[..., self.columns] - self.mean_) / self.scale_
        return z.reshape(-1, len(self.columns)), x.shape[:-1]


class SVMSearch:
    """Paper 003's learner on a demonstration table: the classifier over every pour, the
    search of Algorithm 1 and the rules of Algorithm 2 (see the module).

    ``fit(rows, context, parameters)``: rows with the ``context`` and ``parameters``
    columns, ``success`` (bool), ``penalty_ml`` (signed) and ``changed`` (the parameter the
    demonstrator named after a failure, "" otherwise)."""

    BAND_ML = 15.0
    """The band a pour must land in: p +- this [ml] (paper 003's epsilon, the turntable
    task's ``cbmc.runner.turntable.TOLERANCE_ML``)."""
    TOLERANCE_ML = BAND_ML / 2
    """How near p [ml] ``_aim`` puts a try, two standard deviations of the model's
    prediction included: half the band."""
    MARGIN_S = 0.25
    """How long before the window closes a pour's tilt-back is to begin [s] (the skill's
    60 Hz steps and the arm's lag)."""
    BEYOND_RAD = 0.35
    """How far past the demonstrated final tilts ``_aim`` looks when no pour within them is
    sure to reach the target in the window [rad] (20 degrees)."""
    GRID = (16, 41, 16)
    """How many tilts, pour times and final tilts ``_aim`` weighs, over their demonstrated
    ranges."""
    OMEGA_LEVELS = 6
    """How many tilt speeds ``_aim`` weighs, over their demonstrated range, where none is
    sure at Algorithm 1's."""

    def __init__(self, levels: int = 10, seed: int = 0) -> None:
        self.levels, self.seed = levels, seed

    def fit(
        self,
        rows: Sequence[dict[str, Any]],
        context: Sequence[str],
        parameters: Sequence[str],
    ) -> SVMSearch:
        self.context_, self.parameters_ = tuple(context), tuple(parameters)
        columns = (*self.context_, *self.parameters_)
        self.states_ = np.array([[float(r[c]) for c in columns] for r in rows], dtype=float)
        self.success_ = np.array([bool(r["success"]) for r in rows])
        self.svm_ = QuadraticSVM(seed=self.seed).fit(self.states_, self.success_)
        failed = [i for i, r in enumerate(rows) if not r["success"] and r["changed"]]
        unknown = {rows[i]["changed"] for i in failed} - set(self.parameters_)
        if unknown:
            raise ValueError(f"a changed parameter is not a parameter: {sorted(unknown)}")
        bounds = (self.states_.min(axis=0), self.states_.max(axis=0))
        self.rules_ = RefinementRules(self.svm_).fit(
            self.states_[failed],
            np.array([float(rows[i]["penalty_ml"]) for i in failed]),
            [len(self.context_) + self.parameters_.index(rows[i]["changed"]) for i in failed],
            bounds,
        )
        self.recovery_ = self._recovery(rows, failed)
        return self.fit_volume(rows)

    def fit_volume(
        self,
        rows: Sequence[dict[str, Any]],
        time_column: str = "pour_time_s",
        tilt_column: str = "alpha_rad",
        tilt_rate_column: str = "omega_rad_s",
        final_tilt_column: str = "final_tilt_rad",
    ) -> SVMSearch:
        """The volume model from the rows ``fit`` was given that the window did not cut
        short (rows carry ``sensed_out_ml`` and ``cut_short``; a table without them, or
        without the four columns among the parameters, gives none), and the median rate a
        successful demonstration poured at (volume out / ``time_column``) [ml/s]. Also adds
        them to a search fitted before they existed."""
        if len(rows) != len(self.states_):
            raise ValueError(f"{len(rows)} rows for a search fitted on {len(self.states_)}")
        self.columns_ = (*self.context_, *self.parameters_)
        self.time_column_, self.tilt_column_ = time_column, tilt_column
        self.tilt_rate_column_, self.final_tilt_column_ = tilt_rate_column, final_tilt_column
        self.volume_: VolumeModel | None = None
        fields = all("sensed_out_ml" in r and "cut_short" in r for r in rows)
        named = {time_column, tilt_column, tilt_rate_column, final_tilt_column}
        if fields and named <= set(self.parameters_):
            whole = np.array([not r["cut_short"] for r in rows])
            out = np.array([float(r["sensed_out_ml"]) for r in rows])
            without_p = [j for j, name in enumerate(self.columns_) if name != self.context_[0]]
            model = VolumeModel(without_p, seed=self.seed)
            self.volume_ = model.fit(self.states_[whole], out[whole])
            rate = out / self.states_[:, self.columns_.index(time_column)]
            self.typical_ml_s_ = float(np.median(rate[self.success_ & whole]))
        return self

    def has_volume_model(self) -> bool:
        """Whether the volume model and what ``_aim`` needs beside it are there (a search
        pickled by an earlier version may lack them: ``fit_volume`` adds them)."""
        return getattr(self, "volume_", None) is not None and hasattr(self, "final_tilt_column_")

    def _recovery(self, rows: Sequence[dict[str, Any]], failed: list[int]) -> RecoveryRules:
        """The recovery rules from consecutive pours of a task (rows carry ``task``,
        ``attempt`` and ``sensed_out_ml``; a table without them gives no rule)."""
        k = len(self.context_)
        index = {(r.get("task"), r.get("attempt")): i for i, r in enumerate(rows)}
        pairs = [
            (i, index[(r.get("task"), r.get("attempt") + 1)])
            for i, r in enumerate(rows)
            if r.get("changed")
            and isinstance(r.get("attempt"), int)
            and (r.get("task"), r.get("attempt") + 1) in index
        ]
        before = self.states_[[i for i, _ in pairs]].reshape(-1, self.states_.shape[1])
        after = self.states_[[j for _, j in pairs]].reshape(-1, self.states_.shape[1])
        moved = np.array(
            [float(rows[j]["sensed_out_ml"]) - float(rows[i]["sensed_out_ml"]) for i, j in pairs]
        )
        column = {name: k + n for n, name in enumerate(self.parameters_)}
        named = [column[rows[i]["changed"]] for i, _ in pairs]
        named += [column[rows[i]["changed"]] for i in failed]
        return RecoveryRules().fit(
            before, after, moved, named, self.states_[failed], self.svm_.scale_
        )

    def recover(
        self, state: Sequence[float], error_ml: float, upper: dict[str, float] | None = None
    ) -> np.ndarray:
        """Our recovery rule: the next try's parameters after ``state`` missed the goal by
        ``error_ml`` (volume out - p, as the robot measured it); ``upper``: the most a named
        parameter may become."""
        state = np.asarray(state, dtype=float)
        k = len(self.context_)
        limits = {k + self.parameters_.index(n): v for n, v in (upper or {}).items()}
        return self.recovery_.refine(state, error_ml, limits)[k:]

    def plan(self, context: Sequence[float]) -> np.ndarray:
        """Algorithm 1: the parameters for ``context``."""
        return search_parameters(
            self.svm_, self.states_, self.success_, context, levels=self.levels
        )

    def plan_volume(self, context: Sequence[float], time_left_s: float = math.inf) -> np.ndarray:
        """Ours: Algorithm 1's omega for ``context`` (its first entry p [ml]; a faster one
        where that cannot reach p in time), alpha, t_p and alpha_f chosen by the volume
        model (``_aim``) for a pour that begins ``time_left_s`` before the window closes."""
        state = np.array([*context, *self.plan(context)], dtype=float)
        return self._aim(state, float(context[0]), time_left_s)[len(self.context_) :]

    def recover_volume(
        self,
        state: Sequence[float],
        out_ml: float,
        cut_short: bool,
        time_left_s: float = math.inf,
    ) -> np.ndarray:
        """Ours: the next try after ``state`` moved ``out_ml`` out of the cup (as the robot
        measured it), aimed at p (``_aim``) by the model shifted by its miss on that pour
        (not on a pour the window cut short: its volume is the window's), for a pour that
        begins ``time_left_s`` before the window closes."""
        state = np.array(state, dtype=float)
        self._need_volume_model()
        offset = 0.0 if cut_short else out_ml - float(self.volume_.predict(state))
        return self._aim(state, float(state[0]) - offset, time_left_s)[len(self.context_) :]

    def _need_volume_model(self) -> None:
        if not self.has_volume_model():
            raise ValueError("no volume model: fit_volume() on rows with sensed_out_ml, cut_short")

    def _aim(self, state: np.ndarray, target_ml: float, time_left_s: float) -> np.ndarray:
        """``state`` with alpha, t_p and alpha_f chosen on a ``GRID`` over their
        demonstrated ranges (alpha_f no less than alpha, as in every demonstration), omega
        held (see the module): of the pours whose tilt (alpha / omega) and pour time end
        ``MARGIN_S`` before ``time_left_s`` and whose prediction is within
        ``TOLERANCE_ML`` of ``target_ml`` with two standard deviations to spare, the least
        above the typical rate (p / t_p against ``typical_ml_s_``), then the surest. If none
        is that sure, the final tilts go on up to ``BEYOND_RAD`` past the demonstrated ones
        (the model's doubt grows there) and the choice is made again. If still none is
        sure, or the surest pours only faster than the typical rate, omega too is weighed
        over its demonstrated range (``OMEGA_LEVELS``: a faster tilt leaves more of the
        window to pour in) and the same two choices are made; the one that pours least
        above the typical rate is kept (omega held on a tie). If none is sure then, the
        pour that fits the window with the best chance to land within ``BAND_ML`` of the
        target (the prediction taken as normal); if none fits, the shortest."""
        self._need_volume_model()
        held = float(state[self.columns_.index(self.tilt_rate_column_)])
        column = self.states_[:, self.columns_.index(self.tilt_rate_column_)]
        free = np.union1d(np.linspace(column.min(), column.max(), self.OMEGA_LEVELS), [held])
        chosen: tuple[float, np.ndarray] | None = None  # (rate above typical, state)
        for omegas in (np.array([held]), free):
            states, mean, std, duration, beyond = self._candidates(state, omegas)
            doubt = np.abs(mean - target_ml) + 2.0 * std
            fits = duration <= time_left_s - self.MARGIN_S
            sure = fits & (doubt <= self.TOLERANCE_ML)
            if sure.any():
                within = sure & ~beyond  # the final tilts go beyond only if need be
                sure = within if within.any() else sure
                time = states[:, self.columns_.index(self.time_column_)]
                over = np.maximum(float(state[0]) / time - self.typical_ml_s_, 0.0)
                least = sure & (over <= over[sure].min() + 1e-9)
                best = states[int(np.argmin(np.where(least, doubt, np.inf)))]
                if chosen is None or over[sure].min() < chosen[0] - 1e-9:
                    chosen = (float(over[sure].min()), best)
                if chosen[0] <= 1e-9:  # no faster than typical: omega need not be weighed
                    return chosen[1]
        if chosen is not None:
            return chosen[1]
        if fits.any():
            band = self._band_chance(mean, std, target_ml)
            return states[int(np.argmax(np.where(fits, band, -1.0)))]
        return states[int(np.argmin(duration))]

    def _candidates(
        self, state: np.ndarray, omegas: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The pours ``_aim`` weighs for ``state`` at each of ``omegas`` [rad/s]: their
        states, the model's mean and SD [ml], how long the tilt and the pour take [s], and
        which final tilts lie past the demonstrated ones."""
        names = (self.tilt_column_, self.time_column_, self.final_tilt_column_)
        columns = [self.columns_.index(n) for n in names]
        axes = [
            np.linspace(self.states_[:, j].min(), self.states_[:, j].max(), n)
            for j, n in zip(columns, self.GRID, strict=True)
        ]
        top, step = axes[2][-1], axes[2][1] - axes[2][0]
        beyond = top + step * np.arange(1, int(self.BEYOND_RAD / step) + 1)
        axes[2] = np.concatenate([axes[2], beyond])
        tilt, time, final, omega = (g.ravel() for g in np.meshgrid(*axes, omegas, indexing="ij"))
        keep = final >= tilt
        tilt, time, final, omega = tilt[keep], time[keep], final[keep], omega[keep]
        states = np.tile(state, (len(tilt), 1))
        for j, values in zip(columns, (tilt, time, final), strict=True):
            states[:, j] = values
        states[:, self.columns_.index(self.tilt_rate_column_)] = omega
        mean, std = self.volume_.predict_std(states)
        return states, mean, std, tilt / omega + time, final > top + 1e-12

    def _band_chance(self, mean: np.ndarray, std: np.ndarray, target_ml: float) -> np.ndarray:
        """The chance that a volume predicted as ``mean`` +- ``std`` [ml] (normal) lands
        within ``BAND_ML`` of ``target_ml``."""
        from scipy.stats import norm

        sd = np.maximum(std, 1e-9)
        high, low = (target_ml + self.BAND_ML - mean) / sd, (target_ml - self.BAND_ML - mean) / sd
        return norm.cdf(high) - norm.cdf(low)

    def refine(self, state: Sequence[float], penalty_ml: float) -> np.ndarray:
        """Algorithm 2: the next try's parameters after a failed ``state`` (context and
        parameters) with the signed penalty the robot measured."""
        return self.rules_.refine(np.asarray(state, dtype=float), penalty_ml)[len(self.context_) :]

    def fit_report(self) -> list[dict[str, Any]]:
        names = (*self.context_, *self.parameters_)
        lines = {names[j]: [float(v) for v in line] for j, line in self.rules_.lines_.items()}
        return [
            {
                **self.svm_.fit_report()[0],
                "demonstrations": len(self.success_),
                "successes": int(self.success_.sum()),
                "refinement_lines": lines,  # [slope per ml, offset] of the relative change
                "recovery_sensitivity_ml": {
                    names[j]: round(v, 2) for j, v in self.recovery_.sensitivity_.items()
                },
                "recovery_pairs": {names[j]: n for j, n in self.recovery_.pairs_.items()},
                "volume_model": None
                if not self.has_volume_model()  # none, or fitted before it existed
                else {
                    "demonstrations": self.volume_.count_,
                    "typical_success_ml_s": round(self.typical_ml_s_, 1),
                    "kernel": str(self.volume_.gp_.kernel_),
                },
            }
        ]
