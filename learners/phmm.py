"""A parametric hidden Markov model and Gaussian mixture regression on it (paper 004).

Paper 004 encodes demonstrations of [force-torque; command] with a left-right HMM whose
Gaussian means depend linearly on a task parameter theta (how full the bottle is, read as
the initial F/T): mu_i(theta) = W_i theta + mu_bar_i (eqs. 1-2, after Wilson and Bobick), and
retrieves the command from the perception with GMR (eqs. 3-5), weighting the components by
the HMM's forward variable so that the phase of the motion is tracked online.

``PHMM(n_states, n_params)`` learns W_i, mu_bar_i, Sigma_i and the left-right transitions by
EM in log space on standardised data (``fit(sequences, thetas)``); ``n_params=0`` is the
classic HMM (means independent of theta). ``bic`` gives the model selection of the paper.
``regressor(theta, inputs, outputs)`` caches the closed forms of GMR for one theta (per state:
the inputs' Cholesky factor and log-constant, the regression matrix and offset) and returns a
``StreamedGMR`` whose ``step(x_in)`` does one forward-variable update and one regression
(numpy only, no allocation beyond a few small arrays).

Plain numpy.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

LOG_2PI = math.log(2.0 * math.pi)


def _logsumexp(a: np.ndarray, axis: int) -> np.ndarray:
    peak = np.max(a, axis=axis, keepdims=True)
    peak = np.where(np.isfinite(peak), peak, 0.0)
    with np.errstate(divide="ignore"):  # an impossible transition: log 0 = -inf
        return np.squeeze(peak, axis=axis) + np.log(np.sum(np.exp(a - peak), axis=axis))


def _log_gaussian(x: np.ndarray, means: np.ndarray, covs: np.ndarray) -> np.ndarray:
    """log N(x_t; mean_i, cov_i) for x (T, D), means (K, D) or (K, T, D), covs (K, D, D)."""
    k, d = covs.shape[0], covs.shape[1]
    out = np.empty((x.shape[0], k))
    for i in range(k):
        chol = np.linalg.cholesky(covs[i])
        mean = means[i] if means.ndim == 2 else means[i]
        z = np.linalg.solve(chol, (x - mean).T)
        log_det = 2.0 * np.sum(np.log(np.diag(chol)))
        out[:, i] = -0.5 * (np.sum(z * z, axis=0) + log_det + d * LOG_2PI)
    return out


@dataclass
class _Posterior:
    gamma: np.ndarray  # (T, K) state posteriors
    xi_sum: np.ndarray  # (K, K) expected transitions, summed over t
    log_likelihood: float


def _forward_backward(log_b: np.ndarray, log_a: np.ndarray, log_pi: np.ndarray) -> _Posterior:
    t_len, k = log_b.shape
    log_alpha = np.empty((t_len, k))
    log_alpha[0] = log_pi + log_b[0]
    for t in range(1, t_len):
        log_alpha[t] = _logsumexp(log_alpha[t - 1][:, None] + log_a, axis=0) + log_b[t]
    log_beta = np.zeros((t_len, k))
    for t in range(t_len - 2, -1, -1):
        log_beta[t] = _logsumexp(log_a + (log_b[t + 1] + log_beta[t + 1])[None, :], axis=1)
    log_l = float(_logsumexp(log_alpha[-1], axis=0))
    gamma = np.exp(log_alpha + log_beta - log_l)
    xi = log_alpha[:-1, :, None] + log_a[None] + (log_b[1:] + log_beta[1:])[:, None, :] - log_l
    return _Posterior(
        gamma, np.exp(_logsumexp(xi, axis=0)) if t_len > 1 else np.zeros((k, k)), log_l
    )


class PHMM:
    """Left-right HMM with Gaussian emissions whose means are linear in a task parameter.

    ``n_states`` K, ``n_params`` P (0: the classic HMM). Units: ``fit`` standardises every
    data dimension and every parameter (mean 0, SD 1 over the demonstrations) and keeps the
    scales; means, covariances and regressions are returned in the data's own units.
    ``reg``: added to every covariance's diagonal (standardised units); ``ridge``: on W
    (one demonstration cannot tell W from mu_bar: the ridge makes W 0 then).
    ``covariance``: ``"full"`` or ``"diag"`` (each state's dimensions independent: GMR then
    gives each state's mean output, and a state cannot stretch along a trend of the data
    beyond what was demonstrated)."""

    def __init__(
        self,
        n_states: int,
        n_params: int = 0,
        reg: float = 1e-3,
        ridge: float = 1e-3,
        max_iter: int = 100,
        tol: float = 1e-4,
        covariance: str = "full",
    ) -> None:
        if n_states < 1 or n_params < 0:
            raise ValueError(f"n_states {n_states} >= 1 and n_params {n_params} >= 0 needed")
        if covariance not in ("full", "diag"):
            raise ValueError(f"covariance {covariance!r}: 'full' or 'diag'")
        self.covariance = covariance
        self.n_states, self.n_params = n_states, n_params
        self.reg, self.ridge, self.max_iter, self.tol = reg, ridge, max_iter, tol
        self.log_likelihoods: list[float] = []

    # -- fitting ---------------------------------------------------------------------------
    def fit(
        self,
        sequences: Sequence[np.ndarray],
        thetas: Sequence[np.ndarray] | None = None,
        last_starts: Sequence[int] | None = None,
    ) -> PHMM:
        """EM on demonstrations ``sequences`` ((T_k, D) each) with their parameters
        ``thetas`` ((P,) each; None when P = 0). ``last_starts``: per sequence the sample
        where its last phase begins (a pour's tilt back); EM then starts from that phase as
        the last state and the samples before it cut into K - 1 equal parts (default: every
        sequence cut into K equal parts)."""
        if not sequences:
            raise ValueError("fit needs at least one demonstration")
        thetas = [np.zeros(0)] * len(sequences) if thetas is None else list(thetas)
        if len(thetas) != len(sequences):
            raise ValueError(f"{len(sequences)} sequences but {len(thetas)} thetas")
        xs = [np.asarray(s, dtype=float) for s in sequences]
        ths = [np.asarray(t, dtype=float).reshape(-1) for t in thetas]
        d = xs[0].shape[1]
        if any(x.ndim != 2 or x.shape[1] != d or len(x) < self.n_states for x in xs):
            raise ValueError(f"every sequence must be (T >= {self.n_states}, {d})")
        if any(t.size != self.n_params for t in ths):
            raise ValueError(f"every theta must have {self.n_params} entries")
        k_before = self.n_states - 1  # samples the states before the last one need
        if last_starts is not None and (
            len(last_starts) != len(xs)
            or any(not k_before <= c < len(x) for c, x in zip(last_starts, xs, strict=True))
        ):
            raise ValueError(
                f"last_starts: one per sequence, each at least {self.n_states - 1} samples in "
                "and before its end"
            )
        stacked = np.vstack(xs)
        self.x_mean, self.x_std = stacked.mean(axis=0), stacked.std(axis=0) + 1e-12
        th = np.array(ths).reshape(len(ths), self.n_params)
        self.theta_mean = th.mean(axis=0) if self.n_params else np.zeros(0)
        self.theta_std = th.std(axis=0) + 1e-12 if self.n_params else np.zeros(0)
        zs = [(x - self.x_mean) / self.x_std for x in xs]
        omegas = [np.append((t - self.theta_mean) / self.theta_std, 1.0) for t in ths]
        k = self.n_states
        self._initialise(zs, last_starts)
        self.log_likelihoods = []
        for _ in range(self.max_iter):
            posteriors, total = self._e_step(zs, omegas)
            self.log_likelihoods.append(total)
            self._m_step(zs, omegas, posteriors)
            if len(self.log_likelihoods) > 1:
                gain = self.log_likelihoods[-1] - self.log_likelihoods[-2]
                if abs(gain) < self.tol * abs(self.log_likelihoods[-1]):
                    break
        self.n_samples_ = len(stacked)
        self.n_dims_ = d
        assert self._wb.shape == (k, d, self.n_params + 1)
        return self

    def _initialise(self, zs: list[np.ndarray], last_starts: Sequence[int] | None) -> None:
        """Each sequence cut into K equal parts in time, one per state (left-right); with
        ``last_starts``, the part from there on is the last state's and the rest is cut into
        K - 1."""
        k, d = self.n_states, zs[0].shape[1]
        parts: list[list[np.ndarray]] = [[] for _ in range(k)]
        for n, z in enumerate(zs):
            if last_starts is None or k == 1:
                chunks = np.array_split(z, k)
            else:
                cut = int(last_starts[n])
                chunks = [*np.array_split(z[:cut], k - 1), z[cut:]]
            for i, chunk in enumerate(chunks):
                parts[i].append(chunk)
        self._wb = np.zeros((k, d, self.n_params + 1))
        self.covs = np.empty((k, d, d))
        for i in range(k):
            chunk = np.vstack(parts[i])
            self._wb[i, :, -1] = chunk.mean(axis=0)
            self.covs[i] = self._shaped(np.cov(chunk.T).reshape(d, d)) + self.reg * np.eye(d)
        mean_len = np.mean([len(z) for z in zs]) / k
        stay = 1.0 - 1.0 / max(mean_len, 2.0)
        self.trans = np.diag(np.full(k, stay)) + np.diag(np.full(k - 1, 1.0 - stay), 1)
        self.trans[-1, -1] = 1.0
        self.start = np.zeros(k)
        self.start[0] = 1.0

    def _shaped(self, cov: np.ndarray) -> np.ndarray:
        return np.diag(np.diag(cov)) if self.covariance == "diag" else cov

    def _log_b(self, z: np.ndarray, omega: np.ndarray) -> np.ndarray:
        means = self._wb @ omega  # (K, D)
        return _log_gaussian(z, means, self.covs)

    def _e_step(
        self, zs: list[np.ndarray], omegas: list[np.ndarray]
    ) -> tuple[list[_Posterior], float]:
        with np.errstate(divide="ignore"):
            log_a, log_pi = np.log(self.trans), np.log(self.start)
        posteriors = [
            _forward_backward(self._log_b(z, o), log_a, log_pi)
            for z, o in zip(zs, omegas, strict=True)
        ]
        return posteriors, float(sum(p.log_likelihood for p in posteriors))

    def _m_step(
        self, zs: list[np.ndarray], omegas: list[np.ndarray], posteriors: list[_Posterior]
    ) -> None:
        k, d, p1 = self.n_states, zs[0].shape[1], self.n_params + 1
        ridge = np.diag(np.append(np.full(self.n_params, self.ridge), 0.0))
        for i in range(k):
            numerator, gram = np.zeros((d, p1)), ridge.copy()
            for z, omega, post in zip(zs, omegas, posteriors, strict=True):
                g = post.gamma[:, i]
                numerator += np.outer(g @ z, omega)
                gram += g.sum() * np.outer(omega, omega)
            self._wb[i] = numerator @ np.linalg.inv(gram)
            scatter, weight = np.zeros((d, d)), 0.0
            for z, omega, post in zip(zs, omegas, posteriors, strict=True):
                g = post.gamma[:, i]
                r = z - self._wb[i] @ omega
                scatter += (r * g[:, None]).T @ r
                weight += g.sum()
            self.covs[i] = self._shaped(scatter / max(weight, 1e-12)) + self.reg * np.eye(d)
        counts = sum(p.xi_sum for p in posteriors)
        mask = np.eye(k, dtype=bool) | np.eye(k, k, 1, dtype=bool)  # left-right
        counts = np.where(mask, counts, 0.0) + 1e-12 * mask
        self.trans = counts / counts.sum(axis=1, keepdims=True)

    # -- the model in data units -----------------------------------------------------------
    @property
    def W(self) -> np.ndarray:
        """(K, D, P) dmu_i / dtheta in data units."""
        return self._wb[:, :, :-1] * self.x_std[None, :, None] / self.theta_std[None, None, :]

    def means(self, theta: np.ndarray | None = None) -> np.ndarray:
        """(K, D) mu_i(theta) in data units."""
        omega = np.append(self._standard_theta(theta), 1.0)
        return (self._wb @ omega) * self.x_std + self.x_mean

    def covariances(self) -> np.ndarray:
        """(K, D, D) Sigma_i in data units."""
        return self.covs * np.outer(self.x_std, self.x_std)[None]

    def _standard_theta(self, theta: np.ndarray | None) -> np.ndarray:
        theta = np.zeros(0) if theta is None else np.asarray(theta, dtype=float).reshape(-1)
        if theta.size != self.n_params:
            raise ValueError(f"theta has {theta.size} entries, the model {self.n_params}")
        return (theta - self.theta_mean) / self.theta_std if self.n_params else theta

    def score(
        self, sequences: Sequence[np.ndarray], thetas: Sequence[np.ndarray] | None = None
    ) -> float:
        """Total log-likelihood of the sequences (data units)."""
        thetas = [None] * len(sequences) if thetas is None else list(thetas)
        total = 0.0
        with np.errstate(divide="ignore"):
            log_a, log_pi = np.log(self.trans), np.log(self.start)
        for x, theta in zip(sequences, thetas, strict=True):
            z = (np.asarray(x, dtype=float) - self.x_mean) / self.x_std
            omega = np.append(self._standard_theta(theta), 1.0)
            post = _forward_backward(self._log_b(z, omega), log_a, log_pi)
            total += post.log_likelihood - len(z) * float(np.sum(np.log(self.x_std)))
        return total

    @property
    def n_free_parameters(self) -> int:
        k, d, p = self.n_states, self.n_dims_, self.n_params
        per_state = d if self.covariance == "diag" else d * (d + 1) // 2
        return k * d * (p + 1) + k * per_state + (k - 1)  # means, covariances, a_ii

    def bic(
        self, sequences: Sequence[np.ndarray], thetas: Sequence[np.ndarray] | None = None
    ) -> float:
        """-2 log L + (free parameters) log N: lower is better."""
        n = sum(len(s) for s in sequences)
        return -2.0 * self.score(sequences, thetas) + self.n_free_parameters * math.log(n)

    def regressor(
        self,
        theta: np.ndarray | None,
        inputs: Sequence[int],
        outputs: Sequence[int],
        clip_inputs: bool = False,
    ) -> StreamedGMR:
        """GMR from the data dimensions ``inputs`` to ``outputs`` for task parameter theta
        (``clip_inputs``: see ``StreamedGMR``)."""
        return StreamedGMR(
            self.means(theta),
            self.covariances(),
            self.trans,
            self.start,
            inputs,
            outputs,
            clip_inputs,
        )


class StreamedGMR:
    """Online GMR on an HMM (paper 004 eqs. 3-5): each ``step(x_in)`` advances the forward
    variable with the input part of the emissions and returns the conditional mean of the
    outputs, sum_i h_i (mu_O,i + A_i (x_in - mu_I,i)), A_i = Sigma_OI,i Sigma_II,i^-1. Every
    matrix is computed once here (Cholesky factors, log-constants, A_i, offsets).

    ``clip_inputs``: the forward variable reads each input clipped to the range of the
    states' means. An input past every state's mean (a weight that has fallen further than
    in any demonstration) then counts as at the outermost state's mean, not in the Gaussians'
    tails, where the state with the widest spread would win however far the phase has gone
    (the forward variable would stay in a state the demonstrations had left)."""

    def __init__(
        self,
        means: np.ndarray,
        covs: np.ndarray,
        trans: np.ndarray,
        start: np.ndarray,
        inputs: Sequence[int],
        outputs: Sequence[int],
        clip_inputs: bool = False,
    ) -> None:
        i_idx, o_idx = np.asarray(inputs, dtype=int), np.asarray(outputs, dtype=int)
        k = means.shape[0]
        self.k, self.d_in = k, len(i_idx)
        self.mu_in = means[:, i_idx].copy()
        self.clip_inputs = clip_inputs
        self._in_low, self._in_high = self.mu_in.min(axis=0), self.mu_in.max(axis=0)
        inverse_chol, log_const, gain, offset = [], [], [], []
        for i in range(k):
            s_ii = covs[i][np.ix_(i_idx, i_idx)]
            s_oi = covs[i][np.ix_(o_idx, i_idx)]
            chol = np.linalg.cholesky(s_ii)
            inverse_chol.append(np.linalg.inv(chol))
            log_const.append(-np.sum(np.log(np.diag(chol))) - 0.5 * len(i_idx) * LOG_2PI)
            a = np.linalg.solve(s_ii, s_oi.T).T  # Sigma_OI Sigma_II^-1
            gain.append(a)
            offset.append(means[i, o_idx] - a @ means[i, i_idx])
        # stacked so that one step is two matrix-vector products: whitened inputs of every
        # state (K*I, I) @ x - L_i^-1 mu_i, and every state's regression (K*O, I) @ x + b_i
        inv = np.array(inverse_chol)  # (K, I, I)
        self._whiten = inv.reshape(k * len(i_idx), len(i_idx))
        self._whiten_shift = np.einsum("kij,kj->ki", inv, self.mu_in).reshape(-1)
        self._log_const = np.array(log_const)
        self.n_out = len(o_idx)
        self._gain = np.array(gain).reshape(k * len(o_idx), len(i_idx))
        self._offset = np.array(offset).reshape(-1)
        self._trans_t = trans.T.copy()
        self._start = start.copy()
        self.reset()

    def reset(self) -> None:
        """Back to the first step (the forward variable at the start distribution)."""
        self.h: np.ndarray | None = None

    def weights(self, x_in: np.ndarray) -> np.ndarray:
        """Advance the forward variable by one step with input ``x_in``; its weights h (K,)."""
        if self.clip_inputs:  # minimum/maximum: np.clip is slower on inputs this small
            x_in = np.minimum(np.maximum(x_in, self._in_low), self._in_high)
        z = (self._whiten @ x_in - self._whiten_shift).reshape(self.k, self.d_in)
        log_b = self._log_const - 0.5 * (z * z).sum(axis=1)
        prior = self._start if self.h is None else self._trans_t @ self.h
        h = prior * np.exp(log_b - log_b.max())  # linear space: the prior is a mixture
        total = h.sum()
        # an input no state explains (all densities underflow): keep the phase, not NaN
        self.h = h / total if total > 0.0 else prior / prior.sum()
        return self.h

    def predict(self, x_in: np.ndarray, h: np.ndarray) -> np.ndarray:
        """sum_i h_i (offset_i + A_i x_in): the regression for weights h."""
        return h @ (self._offset + self._gain @ x_in).reshape(self.k, self.n_out)

    def step(self, x_in: np.ndarray) -> np.ndarray:
        """One online update: the outputs for the input ``x_in`` at this step."""
        x = np.asarray(x_in, dtype=float)
        return self.predict(x, self.weights(x))
