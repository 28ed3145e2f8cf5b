"""Paper 001's reward and Q-matrices (cbmc.learners.qmatrix): Approach II against the
paper's own numbers, the policy's choice, the online update, and trials in sequence on a
synthetic bottle whose true pours differ from what the demonstrations said."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cbmc.learners.qmatrix import (
    ACTIONS_DEG,
    NOT_ALLOWED,
    QMatrixPolicy,
    estimated_reward_matrix,
    onset_tilt_rad,
    reward_matrix,
    state_of,
)

TWO_DEG = (8.0, 41.5, 52.0, 83.0, 80.5, 47.0, 38.0)  # paper 001 Table 1, per 2-degree step
THREE_DEG = (1.0, 55.0, 77.5, 106.0, 107.5)  # its Table 3's 3-degree column


def test_approach_ii_reproduces_the_first_row_of_paper_001s_table_3():
    """Table 4's formulas on the 2-degree demonstration: the paper's state 1 reads 8, 1,
    49.5, 75.5, 101.5, 143, 184.5 (its other rows do not follow its own formulas)."""
    r = estimated_reward_matrix(TWO_DEG, THREE_DEG)
    assert r.shape == (7, len(ACTIONS_DEG))
    assert r[0] == pytest.approx([8.0, 1.0, 49.5, 75.5, 101.5, 143.0, 184.5])
    assert r[6, 0] == 38.0 and np.all(r[6, 1:] == NOT_ALLOWED)  # past the demonstration
    assert r[4, 6] == NOT_ALLOWED and r[3, 6] == pytest.approx(83 + 80.5 + 47 + 38)


def test_the_reward_matrix_averages_what_each_step_poured():
    edges = np.array([50.0, 100.0, 150.0])
    demos = [[(0.0, 0, 10.0), (10.0, 2, 60.0)], [(0.0, 0, 14.0), (120.0, 6, 20.0)]]
    r = reward_matrix(demos, edges)
    assert r[0, 0] == pytest.approx(12.0) and r[0, 2] == 60.0 and r[2, 6] == 20.0
    assert np.sum(r > NOT_ALLOWED) == 3
    assert state_of(49.9, edges) == 0 and state_of(50.0, edges) == 1 and state_of(999, edges) == 2
    with pytest.raises(ValueError, match="action index 9"):
        reward_matrix([[(0.0, 9, 1.0)]], edges)


def test_the_policy_takes_the_largest_step_that_fits_and_learns_from_the_scale():
    edges = np.array([100.0, 200.0, 350.0])
    rewards = np.full((3, 7), NOT_ALLOWED)
    rewards[0, :3] = (10.0, 30.0, 60.0)
    policy = QMatrixPolicy(rewards, edges, threshold_ml=2.0)
    assert policy.choose(0.0, 50.0) == 1  # 30 fits, 60 passes the goal
    assert policy.choose(0.0, 5.0) == 0  # none fits: the smallest
    assert not policy.update(0.0, 1, 31.0)  # within the threshold
    assert policy.update(0.0, 1, 40.0) and policy.q[0, 1] == 40.0  # replaced (rate 1)
    half = QMatrixPolicy(rewards, edges, learning_rate=0.5)
    half.update(0.0, 2, 40.0)
    assert half.q[0, 2] == pytest.approx(50.0)
    assert half.update(150.0, 4, 25.0) and half.q[1, 4] == 25.0  # a step never demonstrated
    with pytest.raises(ValueError, match="3 states x 7 actions"):
        QMatrixPolicy(np.zeros((2, 7)), edges)


def test_trials_in_sequence_pour_closer_to_the_goal_as_the_q_matrix_learns():
    """The true bottle pours 1.4x what the two demonstrations said in the first states and
    0.7x later: the first trial over-pours by ~50 ml; updated step by step from the scale,
    the next trials of the same goal come within 10 ml. (The policy never tries a step it
    predicts to pass the goal, so the matrix learns only the steps it takes: at other goals,
    e.g. 250-330 ml, it stops short on an unlearnt prediction; issue 18 is to handle that.)"""
    estimated = estimated_reward_matrix(TWO_DEG, THREE_DEG)
    edges = np.cumsum(TWO_DEG)  # a state per 2-degree step of the demonstration
    truth = np.where(estimated > NOT_ALLOWED, estimated, 0.0) * np.array(
        [[1.4], [1.4], [1.4], [0.7], [0.7], [0.7], [0.7]]
    )
    for goal in (150.0, 210.0):
        policy = QMatrixPolicy(estimated, edges)
        errors = []
        for _trial in range(4):
            amount = 0.0
            for _step in range(30):
                action = policy.choose(amount, goal)
                predicted = policy.q[state_of(amount, edges), action]
                if amount + predicted > goal + 5.0:  # every step would pass the goal: stop
                    break
                poured = truth[state_of(amount, edges), action]
                policy.update(amount, action, poured)
                amount += poured
            errors.append(abs(amount - goal))
        assert errors[0] > 40.0, goal
        assert max(errors[1:]) <= 10.0, goal
        assert policy.updates


def test_the_onset_line_follows_the_demonstrations():
    line = onset_tilt_rad([200.0, 400.0], [math.radians(70.0), math.radians(40.0)])
    assert line(300.0) == pytest.approx(math.radians(55.0))
    with pytest.raises(ValueError, match="two volumes"):
        onset_tilt_rad([200.0], [1.0])


def _rotation(tilt: float) -> np.ndarray:
    """The cup tilted by ``tilt`` about y: its axis (sin, 0, cos) is the third column."""
    c, s = math.cos(tilt), math.sin(tilt)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


CONTEXT = {
    "cup_height_m": 0.1,
    "lip_radius_m": 0.04,
    "kappa_1_m": 20.0,
    "volume_ml": 500.0,
    "v_desired_ml": 120.0,
    "density_kg_m3": 1000.0,
}


def _pour_synthetic(
    skill, onset_deg: float = 40.0, ml_per_deg: float = 10.0, goal=120.0, delay_s: float = 0.0
):
    """Run a streamed tilt skill on a synthetic bottle that pours ``ml_per_deg`` per degree
    past ``onset_deg``, at once (what has poured stays poured); the scale reads it
    ``delay_s`` late; the arm follows the command exactly. Returns the final tilt [rad], the
    samples (tilt [rad], volume poured [ml]) and the last streamed values."""
    from cbmc.learners.tilt_stream import DONE_WAIT_S

    skill.reset({**CONTEXT, "v_desired_ml": goal})
    rows = ("cup-top-behind-bottom", "cup-top-above-bottom", "wait")
    skill.begin_phase("drink-1", {f"drink-1/{r}": "tilt" for r in rows})
    tilt, tare, samples = 0.0, 0.25, []  # [rad], the scale's reading before the pour [kg]
    late = round(delay_s * 60.0)
    poured = 0.0
    for _ in range(60 * 60):
        poured = max(poured, ml_per_deg * max(0.0, math.degrees(tilt) - onset_deg))
        samples.append((tilt, poured))
        read = samples[max(0, len(samples) - 1 - late)][1]
        values = skill.update({"cup_rotation": _rotation(tilt), "scale_kg": tare + read * 1e-3})
        h_sin, h_cos = (
            values["drink-1/cup-top-behind-bottom"][0],
            values["drink-1/cup-top-above-bottom"][0],
        )
        tilt = math.atan2(h_sin, h_cos)
        if values["drink-1/wait"] == DONE_WAIT_S:
            break
    assert values["drink-1/wait"] == DONE_WAIT_S and tilt <= math.radians(3.0)  # back upright
    return tilt, samples, values


def test_the_step_skill_steps_settles_learns_and_stops_before_the_goal():
    """The skill tilts to the onset, then takes the policy's steps, each measured on the
    (tared) scale once it is still, updates the Q-matrix with it, goes back once the next
    step would pass the goal, and ends the phase."""
    from cbmc.learners.tilt_steps import TiltStepSkill

    edges = np.array([100.0, 200.0, 600.0])
    rewards = np.full((3, 7), 30.0)  # the demonstrations said 30 ml for every step
    policy = QMatrixPolicy(rewards, edges)
    skill = TiltStepSkill(policy, onset_rad=math.radians(40.0), rate_hz=60.0, tolerance_m=0.0)
    _pour_synthetic(skill)
    amounts = [poured for _, _, poured in skill.steps]
    degrees = [ACTIONS_DEG[a] for _, a, _ in skill.steps]
    assert amounts == pytest.approx([10.0 * d for d in degrees], abs=0.6)
    assert 0.0 < sum(amounts) <= 120.0 + 2.0
    assert policy.updates  # the steps taught the Q-matrix what they really pour
    with pytest.raises(ValueError, match="a policy or a fixed action"):
        TiltStepSkill()


def test_a_demonstration_probes_for_the_onset_then_steps_to_the_goal():
    """``onset_rad=None``: tilt slowly until the scale has seen liquid (the demonstrator's
    onset, within one cycle's probe of the bottle's 40 degrees), settle without counting a
    step, then fixed 3-degree steps until the goal is in the glass."""
    from cbmc.learners.tilt_steps import TiltStepSkill

    skill = TiltStepSkill(onset_rad=None, fixed_action=1, rate_hz=60.0, tolerance_m=0.0)
    _pour_synthetic(skill, onset_deg=40.0, goal=100.0)
    assert skill.onset_found_rad is not None
    assert math.degrees(skill.onset_found_rad) == pytest.approx(40.1, abs=0.2)
    assert [a for _, a, _ in skill.steps] == [1] * len(skill.steps)
    assert all(p == pytest.approx(30.0, abs=0.6) for _, _, p in skill.steps)
    first, last = skill.steps[0], skill.steps[-1]
    assert first[0] == pytest.approx(1.0, abs=1.0)  # the probe's drop, not a step
    assert last[0] < 100.0 <= last[0] + last[2]  # stepped until the goal was reached


def test_the_gp_regresses_the_tilt_on_the_share_poured_and_the_skill_follows_it():
    """Two synthetic demonstrations whose tilt rises linearly with the share poured, from
    40 and 44 degrees: the GP's mean lies between them; the skill on a bottle that starts
    pouring at 40 degrees follows it and tilts back once the scale reads the goal."""
    from cbmc.learners.gp_tilt import GPTiltSkill, GPTiltTrajectory

    share = np.linspace(0.0, 1.0, 200)
    traces = [(0.5 + 300.0 * share, np.radians(o + 20.0 * share)) for o in (40.0, 44.0)]
    gp = GPTiltTrajectory().fit(traces)
    for x in (0.1, 0.5, 0.9):
        assert math.degrees(gp.tilt_rad(x)) == pytest.approx(42.0 + 20.0 * x, abs=0.5)
    assert gp.fit_report()["demonstrations"] == 2
    skill = GPTiltSkill(gp, rate_hz=60.0, tolerance_m=0.0)
    _, samples, _ = _pour_synthetic(skill, onset_deg=40.0, ml_per_deg=10.0, goal=120.0)
    volumes = np.array([v for _, v in samples])
    peak = int(np.argmax(volumes))
    assert volumes[peak] == pytest.approx(120.0, abs=7.0)  # one cycle at 0.4 rad/s: 3.8 ml
    with pytest.raises(ValueError, match="nothing to regress"):
        GPTiltTrajectory().fit([(np.zeros(5), np.zeros(5))])


def test_fine_steps_pour_the_rest_that_a_2_degree_step_would_pass():
    """Ours, beyond paper 001: once the next step would pass the goal, up to three steps of
    a share of 2 degrees (sized by the Q-matrix's 2-degree reward) pour the rest; they do
    not update the Q-matrix. The bottle pours 10 ml a degree; the matrix says 30 ml a step,
    so each fine step pours two thirds of what is left."""
    from cbmc.learners.tilt_steps import TiltStepSkill

    edges = np.array([100.0, 200.0, 600.0])
    policy = QMatrixPolicy(np.full((3, 7), 30.0), edges)
    coarse = TiltStepSkill(policy, onset_rad=math.radians(40.0), rate_hz=60.0, tolerance_m=0.0)
    _pour_synthetic(coarse, goal=125.0)
    coarse_total = sum(p for _, _, p in coarse.steps)
    policy = QMatrixPolicy(np.full((3, 7), 30.0), edges)
    skill = TiltStepSkill(
        policy, onset_rad=math.radians(40.0), fine_steps=3, rate_hz=60.0, tolerance_m=0.0
    )
    _pour_synthetic(skill, goal=125.0)
    total = sum(p for _, _, p in skill.steps) + sum(p for _, _, p in skill.fine_steps)
    assert abs(total - 125.0) < abs(coarse_total - 125.0)
    assert abs(total - 125.0) <= 2.0 and total <= 125.0 + 0.6
    assert 1 <= len(skill.fine_steps) <= 3
    assert all(0.0 < share <= 1.0 for _, share, _ in skill.fine_steps)
    updated = {(s, a) for s, a, _, _ in policy.updates}
    assert len(policy.updates) == len(updated)  # one update per entry: the fine steps made none
    with pytest.raises(ValueError, match="sized by a policy"):
        TiltStepSkill(fixed_action=0, fine_steps=2)


def test_the_gp_past_the_onset_pours_from_a_bottle_less_full_than_the_demonstrations():
    """Ours: demonstrations that began pouring at 40 and 44 degrees. Paper 001's GP starts
    near 42 degrees; a bottle that only pours past 50 degrees never starts (the scale stays
    at 0, so the target does not move). Regressed past each onset and given the onset of
    its own fill (50 degrees: a probe finds it once liquid has flowed, here from 49), the
    skill pours to the goal."""
    from cbmc.learners.gp_tilt import GPTiltSkill, GPTiltTrajectory

    share = np.linspace(0.0, 1.0, 200)
    onsets = (40.0, 44.0)
    traces = [(0.5 + 300.0 * share, np.radians(o + 20.0 * share)) for o in onsets]
    plain = GPTiltSkill(GPTiltTrajectory().fit(traces), rate_hz=60.0, tolerance_m=0.0)
    plain.reset({**CONTEXT, "v_desired_ml": 120.0})
    rows = ("cup-top-behind-bottom", "cup-top-above-bottom", "wait")
    plain.begin_phase("drink-1", {f"drink-1/{r}": "tilt" for r in rows})
    for _ in range(600):
        values = plain.update({"cup_rotation": _rotation(plain._stream.alpha_rad), "scale_kg": 0.0})
    assert math.degrees(plain._stream.alpha_rad) == pytest.approx(42.0, abs=0.5)  # stuck
    past = GPTiltTrajectory().fit(traces, np.radians(onsets))
    skill = GPTiltSkill(past, onset_rad=lambda volume: math.radians(50.0), tolerance_m=0.0)
    _, samples, _ = _pour_synthetic(skill, onset_deg=49.0, goal=120.0)
    assert max(v for _, v in samples) == pytest.approx(120.0, abs=7.0)
    assert past.fit_report()["past_the_onset"] and values["drink-1/wait"] > 0.0
    with pytest.raises(ValueError, match="needs the onset"):
        GPTiltSkill(past)


def test_the_gp_leaves_out_the_tilt_back():
    """A demonstration's recording goes on past its largest tilt (the tilt back, with the
    whole amount on the scale): the regression ends at the largest tilt, not pulled down."""
    from cbmc.learners.gp_tilt import GPTiltTrajectory

    share = np.linspace(0.0, 1.0, 200)
    scale = np.concatenate([0.5 + 300.0 * share, np.full(100, 300.5)])
    tilt = np.radians(np.concatenate([40.0 + 20.0 * share, np.linspace(60.0, 0.0, 100)]))
    gp = GPTiltTrajectory().fit([(scale, tilt)])
    assert math.degrees(gp.tilt_rad(1.0)) == pytest.approx(60.0, abs=1.0)


def test_a_top_up_ends_the_pour_on_the_scale_and_learns_its_lag():
    """Ours: once the next step would pass the goal, the bottle tilts on slowly and goes
    back when the scale reads the goal less the lag learned from the last top-up. On a
    bottle whose scale reads 0.3 s late the first pour overshoots by what was still
    arriving; the second, knowing it, ends nearer the goal."""
    from cbmc.learners.tilt_steps import TiltStepSkill

    edges = np.array([100.0, 200.0, 600.0])
    policy = QMatrixPolicy(np.full((3, 7), 30.0), edges)
    skill = TiltStepSkill(policy, onset_rad=math.radians(40.0), top_up=True, rate_hz=60.0)
    skill.tolerance_m = 0.0
    totals = []
    for _ in range(2):
        _, samples, _ = _pour_synthetic(skill, goal=125.0, delay_s=0.3)
        totals.append(samples[-1][1])
    first, second = (abs(t - 125.0) for t in totals)
    assert 0.0 < skill.lag_ml and second < first and second <= 1.0
    assert len(skill.top_ups) == 1 and skill.top_ups[0][2] == skill.lag_ml  # pour 1's lag
    with pytest.raises(ValueError, match="top-up"):
        TiltStepSkill(fixed_action=0, top_up=True)
