"""Paper 004's drinks: the PHMM + GMR tilt skill fitted on the shipped sequence data set,
streamed into the QP in a real glass episode, and the campaign's accounting."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from cbmc.learners.base import StreamedLearner, load_learner, save_learner
from cbmc.learners.tilt_gmr import COMMAND, ONSET_RAD_S, TiltRateGMR, ft_features


@pytest.fixture(scope="module")
def drinks():
    from cbmc.data import drinks_set
    from cbmc.learners.sequence_set import read_sequence_set

    return read_sequence_set(drinks_set())


@pytest.fixture(scope="module")
def demos(drinks):
    from cbmc.runner.evaluation.drinks import chosen_demonstrations

    (best,) = chosen_demonstrations(drinks, 1)
    pours = sorted(
        (p for p in drinks.pours if p.attrs["episode"] == best), key=lambda p: p.attrs["drink"]
    )
    assert len(pours) == 4  # one demonstration: four drinks
    return pours


@pytest.fixture(scope="module")
def fitted(demos):
    return TiltRateGMR().fit(demos)


def test_the_drinks_protocol_serves_each_drink_in_a_fresh_glass(drinks):
    from cbmc.runner.demonstrations import DRINK_SEQUENCES, drinks_protocol

    trials = drinks_protocol()
    assert len(trials) == 2 * sum(len(fills) for _, fills in DRINK_SEQUENCES)
    assert all(t.fresh_glass and t.goals_ml == (100.0,) * 4 and t.kind == "glass" for t in trials)
    assert len({t.name for t in trials}) == len(trials) and len({t.seed for t in trials}) == len(
        trials
    )
    # the shipped file holds them: four drinks each, each weighed in its own glass
    episodes = {p.attrs["episode"] for p in drinks.pours}
    assert episodes == {t.name for t in trials}
    by_name = {p.name: p for p in drinks.pours}
    for pour in drinks.pours:
        before = pour.attrs["glass_before_ml"]  # what reached the fresh glass before its pour
        if before > 2.0:  # more than a late drop: what the last drink spilled onto the rim
            previous = by_name[pour.name[:-1] + str(int(pour.attrs["drink"]) - 1)]
            assert previous.attrs["spilled_ml"] >= 5.0, pour.name
        # nothing spilled onto the glass's rim and the cup not pressed onto it (one
        # demonstrator tilted an all but empty beaker to 147 degrees, onto the glass)
        clean = pour.attrs["spilled_ml"] < 2.0 and pour.channel("tilt_rad").max() < 2.0
        if clean:  # the glass weighs what reached it, and what still moves in it
            landed = pour.attrs["poured_ml"] + float(pour.channel("in_flight_ml")[-1])
            assert pour.attrs["scale_ml"] == pytest.approx(landed, abs=2.5)


def test_the_best_demonstrations_are_chosen_by_how_well_they_did(drinks):
    from cbmc.errors import CbmcError
    from cbmc.runner.evaluation.drinks import chosen_demonstrations, sequence_score_ml

    chosen = chosen_demonstrations(drinks, 3)
    scores = {}
    for pour in drinks.pours:
        if pour.attrs["container"] == "paper002-cup":
            scores.setdefault(pour.attrs["episode"], []).append(pour)
    ranked = sorted(scores, key=lambda name: sequence_score_ml(scores[name]))
    assert chosen == ranked[:3]
    with pytest.raises(CbmcError, match="four-drink demonstrations of paper002-cup"):
        chosen_demonstrations(drinks, len(scores) + 1)


def test_features_do_not_depend_on_the_grasps_turn_about_the_axis():
    rng = np.random.default_rng(3)
    ft = rng.normal(size=(20, 6))
    for angle in (0.3, 1.7, -2.9):
        c, s = np.cos(angle), np.sin(angle)
        turn = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        turned = np.hstack([ft[:, :3] @ turn.T, ft[:, 3:] @ turn.T])
        np.testing.assert_allclose(ft_features(turned), ft_features(ft), atol=1e-12)


def test_a_pour_is_encoded_from_its_tilt_with_its_weight_as_theta(fitted, demos):
    pour = demos[0]
    data, theta = fitted.encode(pour)
    omega = pour.channel(COMMAND)
    start = int(np.flatnonzero(omega > ONSET_RAD_S)[0])
    assert len(data) == len(omega) - start and data[0, -1] == pytest.approx(omega[start])
    # theta: what the hand holds at rest before the tilt, m g of cup and liquid [N]
    rest = np.linalg.norm(
        np.column_stack([pour.channel(c) for c in ("fx_n", "fy_n", "fz_n")]), axis=1
    )
    assert theta[0] == pytest.approx(float(np.mean(rest[:15])), rel=0.02)
    # later drinks weigh less: about 100 ml (0.98 N) less each
    thetas = [fitted.encode(p)[1][0] for p in demos]
    assert np.all(np.diff(thetas) < -0.6)


def test_bic_chooses_among_the_given_numbers_of_states(demos):
    learner = TiltRateGMR(n_states=(2, 3, 4)).fit(demos)
    report = learner.fit_report()[0]
    assert set(report["bic"]) == {"2", "3", "4"}
    assert report["n_states"] == min((2, 3, 4), key=lambda k: learner.bic_[k])
    assert report["model"] == "PHMM" and report["pours"] == [p.name for p in demos]


def test_a_fitted_learner_is_saved_and_loaded_as_a_streamed_learner(fitted, tmp_path):
    assert isinstance(fitted, StreamedLearner)
    path = tmp_path / "phmm.joblib"
    save_learner(fitted, path)
    loaded = load_learner(path)
    assert isinstance(loaded, TiltRateGMR)
    np.testing.assert_array_equal(
        loaded.model_.means(np.array([6.0])), fitted.model_.means(np.array([6.0]))
    )


def test_the_streamed_tilt_drives_a_real_drink_into_the_glass(fitted):
    """One drink in the MuJoCo glass scene with the fitted PHMM: the learner tilts the cup
    through the QP, decides the drink is done, and the account (particles) agrees with the
    scale; the experimenter serves a fresh glass 0.2 s into the pause."""
    from cbmc.motion_frame import EndReason, load_motion_frame
    from cbmc.robots.scene import SceneConfig
    from cbmc.runner.drinks import run_drinks
    from cbmc.runner.evaluation.drinks import default_frame

    frame = load_motion_frame(default_frame()).bind({}, use_defaults=True)
    config = SceneConfig(
        kind="glass", fill=0.8, container="paper002-cup", cup_xy=(0.45, 0.2), seed=7
    )
    result = run_drinks(frame, config, fitted, max_time_s=20.0)
    timeline = {record.name: record for record in result.episode.timeline}
    drink = timeline["drink-1"]
    assert drink.ended_by is EndReason.CONVERGED  # the learner ended it (the wait it streams)
    assert result.episode.failed_cycles == 0
    first = result.drinks[0]
    assert first.poured_ml > 10.0
    assert first.scale_ml == pytest.approx(first.poured_ml, abs=3.0)
    # its account closed when the fresh glass came, 0.2 s into the pause
    assert first.end_s == pytest.approx(timeline["pause-1"].start_s + 0.2, abs=0.01)
    # the drink phase converges only once the learner shortens its wait (3600 s until its
    # forward variable reached the tilt back and the cup was upright): drink-1 did, within
    # its 40 s limit, and drink-2 began
    assert drink.end_s - drink.start_s < 20.0 and "drink-2" in timeline


def test_summary_counts_drinks_of_clean_sequences_only():
    from cbmc.runner.evaluation.drinks import summarise

    def line(learner, index, poured, ok=True, unseen=False, ended=("converged",) * 4):
        drinks = [
            {
                "drink": k + 1,
                "start_s": 0.0,
                "end_s": 1.0,
                "poured_ml": v,
                "spilled_ml": 0.0,
                "scale_ml": v,
                "ended_by": end,
            }
            for k, (v, end) in enumerate(zip(poured, ended, strict=True))
        ]
        return {
            "learner": learner,
            "index": index,
            "container": "c",
            "ok": ok,
            "unseen_container": unseen,
            "drinks": drinks,
        }

    lines = [
        line("phmm", 0, [96.0, 104.0, 100.0, 90.0]),
        line("phmm", 1, [50.0, 50.0, 50.0, 50.0], ok=False),  # did not run cleanly
        line("phmm", 2, [80.0] * 4, unseen=True),
        line("hmm-gmr", 0, [70.0, 110.0, 100.0, 100.0]),
        # a drink the learner never ended (its phase timed out) does not count
        line("hmm-gmr", 1, [100.0] * 4, ended=("converged", "timeout", "converged", "converged")),
    ]
    summary = summarise(lines, ("phmm", "hmm-gmr"))
    assert summary["headline"] == {
        "mean_abs_error_ml": 4.5,
        "sd_error_ml": round(float(np.std([-4.0, 4.0, 0.0, -10.0], ddof=1)), 2),
        "hmm_gmr_mean_abs_error_ml": round(40.0 / 7, 2),  # 30 + 10 + 0 + 0, and 3 x 0
        "drinks": 4,
        "spilled_drinks": 0,
    }
    phmm = summary["by_learner"]["phmm"]
    assert phmm["all"]["failed_drinks"] == 4
    assert phmm["by_drink"]["4"]["mean_error_ml"] == -10.0
    assert phmm["unseen_container"]["mean_abs_error_ml"] == 20.0
    hmm = summary["by_learner"]["hmm-gmr"]["all"]
    assert hmm["failed_drinks"] == 1
    assert hmm["mean_abs_error_with_failed_ml"] == round(40.0 / 8, 2)  # the failed one: 0
    assert "headline_ours" not in summary
    ours = line("phmm-force-aligned", 0, [100.0] * 4, ended=("converged",) * 3 + ("timeout",))
    summary = summarise([*lines, ours], ("phmm", "hmm-gmr", "phmm-force-aligned"))
    assert summary["headline_ours"]["phmm-force-aligned"] == {
        "mean_abs_error_ml": 0.0,
        "sd_error_ml": 0.0,
        "drinks": 3,
        "failed_drinks": 1,
        "spilled_drinks": 0,
    }


def test_evaluate_drinks_refuses_bad_counts_in_one_line(tmp_path):
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "cbmc",
            "evaluate",
            "--learner",
            "phmm",
            "--episodes",
            "0",
            "--out",
            str(tmp_path / "e"),
        ],
        capture_output=True,
        text=True,
    )
    assert run.returncode == 2
    assert "below 1" in run.stderr and "Traceback" not in run.stderr
    assert not (tmp_path / "e").exists()


def test_each_condition_learns_from_its_own_number_of_demonstrations(drinks):
    from cbmc.learners.hmm_gmr import HMMTiltRateGMR
    from cbmc.runner.evaluation.drinks import DEMOS, chosen_demonstrations, fit_learner

    for condition, kind in (
        ("phmm-3demos", TiltRateGMR),
        ("hmm-gmr", HMMTiltRateGMR),
        ("phmm-force-aligned-3demos", TiltRateGMR),
    ):
        learner = fit_learner(condition)
        assert type(learner) is kind and learner.parametric == (kind is TiltRateGMR)
        chosen = chosen_demonstrations(drinks, DEMOS[condition])
        assert len(chosen) == 3
        assert sorted(learner.demonstrations_) == sorted(
            p.name for p in drinks.pours if p.attrs["episode"] in chosen
        )


def test_aligned_at_the_tilt_back_the_state_before_it_holds(demos):
    """On the shipped demonstration: cut into equal parts, EM ends with a state that mixes
    the end of the pour with the first of the tilt back, whose mean command tilts the cup
    back slowly (what made the committed PHMM stop its stream early, docs/results.md);
    started with the tilt back as the last state, the state before it holds the cup."""
    theta = np.array([5.56])  # the demonstration's first drink
    plain = TiltRateGMR(n_states=5, features=("force_n",)).fit(demos)
    aligned = TiltRateGMR(n_states=5, features=("force_n",), align_back=True).fit(demos)
    for learner in (plain, aligned):
        assert learner.back_state_ == 4
    before_back = [m.model_.means(theta)[3, -1] for m in (plain, aligned)]
    assert before_back[0] < -0.1 and abs(before_back[1]) < 0.02
    assert aligned.model_.means(theta)[4, -1] < -1.0  # the tilt back itself
    with pytest.raises(ValueError, match="without a tilt back"):
        TiltRateGMR._back_start(np.zeros((10, 2)))


def test_the_conditions_of_ours_fit_with_their_own_settings():
    from cbmc.runner.evaluation.drinks import COMPARED, OPTIONS, fit_learner

    for condition in (
        "phmm-force-aligned",
        "phmm-force-aligned-3demos",
        "phmm-force-aligned-3demos-7states",
    ):
        assert condition in COMPARED["phmm"]
    wider = TiltRateGMR(**OPTIONS["phmm-force-aligned-3demos-7states"])
    assert wider.n_states == (2, 3, 4, 5, 6, 7) and wider.clip_inputs
    learner = fit_learner("phmm-force-aligned")
    assert learner.features == ("force_n",) and learner.align_back and learner.clip_inputs
    for key, value in OPTIONS["phmm-force-aligned"].items():
        assert getattr(learner, key) == value
