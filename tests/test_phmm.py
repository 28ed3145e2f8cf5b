"""The parametric HMM and its GMR (paper 004): EM recovers a known W, GMR agrees with the
gmr library, the online regression follows the phase of a demonstration."""

from __future__ import annotations

import numpy as np
import pytest

from cbmc.learners.phmm import PHMM, StreamedGMR

K, D = 3, 2
TRUE_W = np.array([[[1.0], [0.5]], [[-2.0], [0.0]], [[0.0], [1.5]]])  # (K, D, P = 1)
TRUE_MU = np.array([[0.0, 0.0], [3.0, 1.0], [6.0, -1.0]])


def _demonstrations(n: int, seed: int = 0, noise: float = 0.1):
    """Left-right sequences through three states whose means move with theta."""
    rng = np.random.default_rng(seed)
    sequences, thetas = [], []
    for _ in range(n):
        theta = rng.uniform(-1.0, 1.0, 1)
        parts = [
            TRUE_MU[i] + TRUE_W[i] @ theta + noise * rng.normal(size=(rng.integers(25, 40), D))
            for i in range(K)
        ]
        sequences.append(np.vstack(parts))
        thetas.append(theta)
    return sequences, thetas


def test_em_recovers_the_means_linear_in_theta():
    sequences, thetas = _demonstrations(8)
    model = PHMM(K, n_params=1).fit(sequences, thetas)
    np.testing.assert_allclose(model.W, TRUE_W, atol=0.05)
    np.testing.assert_allclose(model.means(np.zeros(1)), TRUE_MU, atol=0.05)
    # EM never lowers the likelihood, and the left-right structure holds
    assert np.all(np.diff(model.log_likelihoods) >= -1e-6 * abs(model.log_likelihoods[-1]))
    assert np.allclose(np.tril(model.trans, -1), 0.0) and np.allclose(np.triu(model.trans, 2), 0.0)
    np.testing.assert_allclose(model.trans.sum(axis=1), 1.0)
    # the classic HMM cannot follow theta: it fits these demonstrations worse
    classic = PHMM(K).fit(sequences)
    assert model.score(sequences, thetas) > classic.score(sequences) + 100.0
    # BIC prefers three states to two or five on data made with three
    bics = {k: PHMM(k, n_params=1).fit(sequences, thetas).bic(sequences, thetas) for k in (2, 3, 5)}
    assert min(bics, key=bics.get) == 3


def test_one_demonstration_gives_w_zero_not_nonsense():
    sequences, thetas = _demonstrations(1)
    model = PHMM(K, n_params=1).fit(sequences, thetas)
    assert np.all(np.isfinite(model.W)) and np.abs(model.W).max() < 1e-6


def test_gmr_weights_and_regression_agree_with_the_gmr_library():
    gmr = pytest.importorskip("gmr")
    rng = np.random.default_rng(4)
    k, d = 4, 4
    means = rng.normal(size=(k, d))
    covs = []
    for _ in range(k):
        a = rng.normal(size=(d, d))
        covs.append(a @ a.T + 0.5 * np.eye(d))
    covs = np.array(covs)
    priors = rng.dirichlet(np.ones(k))
    reference = gmr.GMM(n_components=k, priors=priors, means=means, covariances=covs)
    # one step from the start distribution with no transitions is a static GMM's posterior
    streamed = StreamedGMR(means, covs, np.eye(k), priors, inputs=[0, 1, 2], outputs=[3])
    x = rng.normal(size=(50, 3))
    expected = reference.predict(np.array([0, 1, 2]), x)
    for row, want in zip(x, expected, strict=True):
        streamed.reset()
        np.testing.assert_allclose(streamed.step(row), want, rtol=1e-9, atol=1e-12)


def test_streamed_regression_tracks_the_phase_of_a_demonstration():
    """Regress dimension 1 from dimension 0 along a held-out demonstration: the forward
    variable moves through the states in order, and the regression follows the data."""
    sequences, thetas = _demonstrations(8)
    model = PHMM(K, n_params=1).fit(sequences, thetas)
    test, theta = _demonstrations(1, seed=9)
    regressor = model.regressor(theta[0], inputs=[0], outputs=[1])
    states, predicted = [], []
    for x in test[0]:
        predicted.append(regressor.step(x[:1])[0])
        states.append(int(np.argmax(regressor.h)))
    assert states[0] == 0 and states[-1] == K - 1 and np.all(np.diff(states) >= 0)
    assert np.mean(np.abs(np.array(predicted) - test[0][:, 1])) < 0.15
    with pytest.raises(ValueError, match="theta has 2 entries, the model 1"):
        model.regressor(np.zeros(2), [0], [1])


def test_em_started_at_a_given_last_phase_keeps_it_as_the_last_state():
    """Started where each sequence's last part (short and far off) begins, EM ends with
    that part as the last state; bad start points are refused."""
    rng = np.random.default_rng(3)
    sequences, starts = [], []
    for _ in range(3):
        hold = [0.0, 1.0] + 0.05 * rng.normal(size=(120, 2))
        late = [0.3, 1.0] + 0.05 * rng.normal(size=(60, 2))
        back = [0.3, -2.0] + 0.05 * rng.normal(size=(12, 2))  # the quick tilt back
        sequences.append(np.vstack([hold, late, back]))
        starts.append(180)
    model = PHMM(3, covariance="diag").fit(sequences, last_starts=starts)
    np.testing.assert_allclose(model.means()[-1], [0.3, -2.0], atol=0.05)
    np.testing.assert_allclose(model.means()[1], [0.3, 1.0], atol=0.05)
    with pytest.raises(ValueError, match="last_starts: one per sequence"):
        PHMM(3).fit(sequences, last_starts=starts[:2])
    with pytest.raises(ValueError, match="last_starts"):
        PHMM(3).fit(sequences, last_starts=[1, 180, 180])  # too early for two states before


def test_clipped_inputs_keep_the_phase_when_the_input_runs_past_every_state():
    """Two states along a falling input: a wide first one and a narrow last one. An input
    that falls past the last state's mean is, in the Gaussians' tails, better explained by
    the wide first state: the forward variable would go back there. Clipped to the states'
    range it stays in the last state."""
    means = np.array([[5.0, 0.0], [4.0, -1.0]])
    covs = np.array([np.diag([0.3**2, 0.1]), np.diag([0.05**2, 0.1])])
    trans = np.array([[0.9, 0.1], [0.0, 1.0]])
    start = np.array([1.0, 0.0])
    path = np.concatenate([np.linspace(5.0, 4.0, 30), np.linspace(4.0, 3.0, 30)])
    for clip, last_state in ((False, 0), (True, 1)):
        gmr = StreamedGMR(means, covs, trans, start, [0], [1], clip_inputs=clip)
        for x in path:
            gmr.step(np.array([x]))
        assert int(np.argmax(gmr.h)) == last_state
        if clip:  # past the range, the regression is the last state's command
            np.testing.assert_allclose(gmr.step(np.array([2.0])), [-1.0], atol=1e-6)
