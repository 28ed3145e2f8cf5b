"""Paper 003's SVM search and refinement rules on synthetic demonstrations whose success
region is known: a pour succeeds when its pouring time t (one parameter) lies within 0.25
of the time the amount p (the context) needs, t* = 1 + p; longer over-pours, shorter
under-pours, the penalty the distance beyond the tolerance."""

from __future__ import annotations

import numpy as np
import pytest

from cbmc.data import turntable_table
from cbmc.learners.svm_search import (
    QuadraticSVM,
    RefinementRules,
    SVMSearch,
    VolumeModel,
    search_parameters,
)
from cbmc.learners.tilt_profile import PARAMETERS
from cbmc.runner.turntable import CONTEXT
from cbmc.runner.turntable_demos import read_rows


def _demos(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    p = rng.uniform(0.0, 2.0, n)
    t = rng.uniform(0.0, 4.0, n)
    tilt = rng.uniform(0.5, 1.5, n)  # a parameter that does not matter
    excess = t - (1.0 + p)
    success = np.abs(excess) <= 0.25
    penalty = np.where(success, 0.0, excess - np.sign(excess) * 0.25)
    return np.column_stack([p, t, tilt]), success.astype(int), penalty


@pytest.fixture(scope="module")
def fitted():
    states, success, _ = _demos(300)
    return QuadraticSVM(folds=5).fit(states, success), states, success


def test_the_decision_function_is_a_quadratic_form(fitted):
    svm, states, _ = fitted
    probe = np.random.default_rng(1).normal(size=(50, 3)) * 2.0 + 1.0
    z = (probe - svm.mean_) / svm.scale_
    assert np.allclose(svm.decision(probe), svm.svc_.decision_function(z), atol=1e-8)
    assert svm.decision(probe[0]).shape == ()  # one state too


def test_cross_validation_learns_the_band(fitted):
    svm, states, success = fitted
    assert svm.cv_accuracy_ > 0.85  # a band is quadratic: the kernel can draw it
    test, truth, _ = _demos(400, seed=5)
    assert np.mean(svm.success(test) == truth.astype(bool)) > 0.85
    (report,) = svm.fit_report()
    assert report["cv_accuracy"] == svm.cv_accuracy_ and "coef0" in report


def test_the_search_finds_parameters_inside_the_success_band(fitted):
    svm, states, success = fitted
    for p in (0.4, 1.0, 1.6):
        t, tilt = search_parameters(svm, states, success, [p])
        assert abs(t - (1.0 + p)) <= 0.25, p
        assert 0.5 <= tilt <= 1.5
        assert svm.success(np.array([p, t, tilt]))


def test_refinement_learns_to_shorten_an_over_pour(fitted):
    svm, states, success = fitted
    failures, _, penalties = _demos(200, seed=2)
    failed = penalties != 0.0
    failures, penalties = failures[failed], penalties[failed]
    chosen = [1] * len(failures)  # every demonstrator would change the pouring time
    bounds = (states.min(axis=0), states.max(axis=0))
    rules = RefinementRules(svm).fit(failures, penalties, chosen, bounds)
    slope, _ = rules.lines_[1]
    assert slope < 0.0  # more over-pour: a larger cut of the pouring time
    over = np.array([1.0, 2.9, 1.0])  # t* = 2: 0.65 beyond the tolerance
    refined = rules.refine(over, 0.65)
    assert refined[1] < over[1] and refined[0] == over[0] and refined[2] == over[2]
    assert abs(refined[1] - 2.0) < abs(over[1] - 2.0)
    with pytest.raises(ValueError, match="successes and failures"):
        QuadraticSVM().fit(states[success == 1], success[success == 1])


def test_recovery_rules_learn_the_outcomes_sensitivity_from_consecutive_pours():
    """Demonstrators who changed t between two pours of a task, the outcome 100 ml per
    second of t: the rule's sensitivity is 100 t ml per unit relative change, and a try 30
    ml short gets t longer by 30 / (100 t)."""
    from cbmc.learners.svm_search import RecoveryRules

    rng = np.random.default_rng(3)
    t0 = rng.uniform(1.0, 2.0, 40)
    t1 = t0 * (1.0 + rng.uniform(-0.3, 0.3, 40))
    before = np.column_stack([np.full(40, 1.0), t0])
    after = np.column_stack([np.full(40, 1.0), t1])
    moved = 100.0 * (t1 - t0)
    failures = before[:5]
    named = [1] * 40 + [1] * 5
    rules = RecoveryRules().fit(before, after, moved, named, failures, np.ones(2))
    assert rules.pairs_ == {1: 40}
    assert rules.sensitivity_[1] == pytest.approx(100.0 * np.mean(t0), rel=0.1)
    state = np.array([1.0, 1.5])
    refined = rules.refine(state, -30.0)
    assert refined[0] == 1.0
    assert refined[1] == pytest.approx(1.5 * (1.0 + 30.0 / rules.sensitivity_[1]))
    assert rules.refine(state, 0.0)[1] == pytest.approx(1.5)


def test_a_recovery_step_keeps_within_the_upper_limit_and_turns_to_another_parameter():
    """Two parameters both raise the outcome; the one the failures name may not grow (the
    window leaves no longer pour): the rule mends the miss with the other one."""
    from cbmc.learners.svm_search import RecoveryRules

    rng = np.random.default_rng(4)
    x0 = rng.uniform(1.0, 2.0, (60, 2))
    x1 = x0.copy()
    x1[:30, 0] *= 1.2
    x1[30:, 1] *= 1.2
    moved = 100.0 * (x1 - x0).sum(axis=1)
    named = [0] * 30 + [1] * 30 + [0] * 3  # the failures name column 0
    rules = RecoveryRules().fit(x0, x1, moved, named, x0[:3], np.ones(2))
    state = np.array([1.5, 1.5])
    free = rules.refine(state, -30.0)
    assert free[0] > 1.5 and free[1] == 1.5
    held = rules.refine(state, -30.0, upper={0: 1.5})
    assert held[0] == 1.5 and held[1] > 1.5


def test_the_volume_model_learns_a_known_flow_and_knows_where_it_is_unsure():
    """volume = 40 ml/s x t x tilt: the model predicts it, surer inside the data than far
    outside it."""
    rng = np.random.default_rng(3)
    states = np.column_stack([rng.uniform(50, 250, 80), rng.uniform(0.5, 4.0, 80)])
    states = np.column_stack([states, rng.uniform(0.5, 1.5, 80)])  # p, t, tilt
    out = 40.0 * states[:, 1] * states[:, 2] + rng.normal(0.0, 0.5, 80)
    model = VolumeModel([1, 2]).fit(states, out)  # p (column 0) left out
    probe = np.array([[100.0, 2.0, 1.2], [0.0, 3.0, 0.8]])
    assert np.allclose(model.predict(probe), [96.0, 96.0], atol=3.0)
    _, std = model.predict_std(np.array([[0.0, 2.0, 1.0], [0.0, 12.0, 4.0]]))
    assert std[0] < 2.0 and std[1] > 5.0 * std[0]
    with pytest.raises(ValueError, match="volumes for"):
        VolumeModel([1, 2]).fit(states[:3], out[:3])


def test_the_volume_search_aims_the_shipped_demonstrations_at_p():
    """On data/turntable.csv: the pour aimed at p by the volume model, no faster than the
    demonstrators' typical rate where the window leaves time, inside the window where it
    leaves little, at a faster tilt where Algorithm 1's cannot reach p in it or only by
    pouring faster than typical; after a
    measured over-pour the next try pours less."""
    rows = read_rows(turntable_table())
    search = SVMSearch().fit(rows, CONTEXT, PARAMETERS)
    assert search.volume_.count_ == sum(not r["cut_short"] for r in rows)
    a, w, t, f = (PARAMETERS.index(n) for n in PARAMETERS)

    def aimed(
        context: list[float], params: np.ndarray, target_ml: float, held: bool = True
    ) -> None:
        state = np.array([*context, *params])
        assert abs(search.volume_.predict(state) - target_ml) <= SVMSearch.TOLERANCE_ML
        assert params[f] >= params[a]
        if held:
            assert params[w] == pytest.approx(search.plan(context)[w])  # Algorithm 1's omega

    context = [160.0, 0.2, 560.0]  # p, table speed, f: inside the demonstrations
    params = search.plan_volume(context)
    aimed(context, params, 160.0)
    assert 160.0 / params[t] <= search.typical_ml_s_ + 1e-6
    tight = search.plan_volume(context, 3.0)  # 3 s from the pour's start to the window's end
    assert tight[a] / tight[w] + tight[t] <= 3.0 - SVMSearch.MARGIN_S + 1e-9
    aimed(context, tight, 160.0, held=False)  # a faster tilt where it pours slower
    none = search.plan_volume(context, 0.1)  # no pour fits: the shortest there is
    assert none[t] == pytest.approx(search.states_[:, len(CONTEXT) + t].min())
    state = np.array([*context, *params])
    more = search.volume_.predict(state) + 30.0  # the robot measured 30 ml more
    less = search.recover_volume(state, more, False)
    assert search.volume_.predict(np.array([*context, *less])) < 160.0 - 20.0
    cut = search.recover_volume(state, 50.0, True)  # a cut pour: aimed at p again
    aimed(context, cut, 160.0)
    # 243 ml from 426 ml on a fast table: at Algorithm 1's omega no pour that fits 3.5 s
    # is sure (the tilt alone takes long), so the tilt speed is weighed too
    far = [242.9, 0.4, 426.0]
    held = search.plan(far)[w]
    start = np.array([*far, *search.plan(far)])

    def held_pours(left_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        _, mean, std, duration, _ = search._candidates(start, np.array([held]))
        return mean, std, duration <= left_s - SVMSearch.MARGIN_S

    mean, std, fits = held_pours(3.5)
    assert not (fits & (np.abs(mean - 242.9) + 2 * std <= SVMSearch.TOLERANCE_ML)).any()
    faster = search.plan_volume(far, 3.5)
    assert faster[w] > held
    assert faster[a] / faster[w] + faster[t] <= 3.5 - SVMSearch.MARGIN_S + 1e-9
    mean_f, std_f = search.volume_.predict_std(np.array([*far, *faster]))
    assert abs(mean_f - 242.9) + 2 * std_f <= SVMSearch.TOLERANCE_ML
    # 243 ml from 496 ml with 3.54 s left: pours at Algorithm 1's omega are sure, but only
    # faster than typical (the tilt takes long), so a faster tilt is weighed and pours slower
    near = [242.6, 0.4, 495.8]
    start = np.array([*near, *search.plan(near)])
    states, mean, std, duration, _ = search._candidates(start, start[[len(CONTEXT) + w]])
    sure = (duration <= 3.54 - SVMSearch.MARGIN_S) & (
        np.abs(mean - 242.6) + 2 * std <= SVMSearch.TOLERANCE_ML
    )
    slowest = 242.6 / states[sure, len(CONTEXT) + t].max()
    assert sure.any() and slowest > search.typical_ml_s_
    calmer = search.plan_volume(near, 3.54)
    assert calmer[w] > start[len(CONTEXT) + w] and 242.6 / calmer[t] < slowest
    assert calmer[a] / calmer[w] + calmer[t] <= 3.54 - SVMSearch.MARGIN_S + 1e-9
    mean_c, std_c = search.volume_.predict_std(np.array([*near, *calmer]))
    assert abs(mean_c - 242.6) + 2 * std_c <= SVMSearch.TOLERANCE_ML
    # in 2.8 s none is sure: the best chance to land in the band, above any at omega held
    best = search.plan_volume(far, 2.8)
    mean, std, fits = held_pours(2.8)
    chance = search._band_chance(*search.volume_.predict_std(np.array([*far, *best])), 242.9)
    assert chance >= search._band_chance(mean, std, 242.9)[fits].max()
    with pytest.raises(ValueError, match="rows for a search fitted on"):
        search.fit_volume(rows[:10])
