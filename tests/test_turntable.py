"""Paper 003's task on the turntable: the tilt profile, the task's scoring and window, the
modelled demonstrators, the SVM and forest planners on a demonstration table, and real
MuJoCo pours onto the turning maker through the QP."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cbmc.cli import main
from cbmc.learners.svm_search import SVMSearch
from cbmc.learners.tilt_profile import PARAMETERS, TiltProfile, TiltProfileSkill
from cbmc.learners.tilt_stream import DONE_WAIT_S, HOLD_WAIT_S
from cbmc.motion_frame import load_motion_frame
from cbmc.robots.containers import container
from cbmc.robots.level_surface import LevelSurface
from cbmc.robots.plant import PouringPlant
from cbmc.robots.profile_demonstrator import PROFILE_PARTICIPANTS, ProfileDemonstrator
from cbmc.robots.scene import SceneConfig, build_scene
from cbmc.runner.evaluation.svm import (
    LEARNERS,
    SuccessForest,
    condition_headline,
    summarise,
    task_stats,
    volume_tries,
)
from cbmc.runner.turntable import (
    CONTEXT,
    OUT_OF_REACH,
    SPILL_TOLERANCE_ML,
    TOLERANCE_ML,
    ReachWindow,
    TurntableTask,
    default_frame,
    run_turntable_pour,
    score,
)
from cbmc.runner.turntable_demos import COLUMNS, read_rows, write_rows

UPRIGHT = np.eye(3)


def _profile_run(skill: TiltProfileSkill, seconds: float) -> list[tuple[float, dict]]:
    """The skill's commands over ``seconds`` of a pour phase, upright measured axis."""
    rows = ("cup-top-behind-bottom", "cup-top-above-bottom", "max-rot-velocity", "wait")
    skill.begin_phase("pour", {f"pour/{r}": "tilt" for r in rows})
    out = []
    for k in range(int(seconds * skill.rate_hz)):
        values = skill.update({"cup_rotation": UPRIGHT, "scale_kg": None})
        out.append((k / skill.rate_hz, values))
    return out


def _context() -> dict[str, float]:
    return {
        "cup_height_m": 0.1,
        "lip_radius_m": 0.04,
        "kappa_1_m": 20.0,
        "volume_ml": 400.0,
        "v_desired_ml": 100.0,
        "density_kg_m3": 1000.0,
    }


def test_a_tilt_profile_refuses_what_no_pour_can_be():
    with pytest.raises(ValueError, match="finite"):
        TiltProfile(math.nan, 1.0, 1.0, 1.0)
    with pytest.raises(ValueError, match="tilts must lie"):
        TiltProfile(0.0, 1.0, 1.0, 1.0)
    with pytest.raises(ValueError, match="omega must be > 0"):
        TiltProfile(1.0, 0.0, 1.0, 1.0)
    clipped = TiltProfile.of([-1.0, -2.0, -3.0, 9.0])  # what a search may propose
    assert clipped.alpha_rad > 0 and clipped.omega_rad_s > 0 and clipped.pour_time_s == 0.0
    assert clipped.final_tilt_rad == pytest.approx(math.radians(150.0))
    assert list(clipped.to_dict()) == list(PARAMETERS)


def test_the_skill_commands_the_profile_tilt_then_pour_then_back():
    """alpha at omega, then alpha -> alpha_f over t_p, then back upright at full rate; the
    tilt row h (sin a, cos a) follows the command; done (short wait) once back."""
    profile = TiltProfile(math.radians(60.0), 1.0, 1.5, math.radians(72.0))
    skill = TiltProfileSkill(profile, rate_hz=100.0, tolerance_m=0.0)
    skill.reset(_context())
    run = _profile_run(skill, 5.0)
    tilt = np.array(
        [
            math.atan2(v["pour/cup-top-behind-bottom"][0], v["pour/cup-top-above-bottom"][0])
            for _, v in run
        ]
    )
    t = np.array([s for s, _ in run])
    reach = profile.alpha_rad / profile.omega_rad_s  # 1.047 s
    assert tilt[np.searchsorted(t, 0.5)] == pytest.approx(0.5 + 0.01, abs=0.011)
    assert tilt[np.searchsorted(t, reach + 0.75)] == pytest.approx(math.radians(66.0), abs=0.02)
    top = tilt.max()
    assert top == pytest.approx(profile.final_tilt_rad, abs=0.015)
    assert skill.poured_through
    assert tilt[-1] == 0.0 and run[-1][1]["pour/wait"] == DONE_WAIT_S
    assert run[10][1]["pour/wait"] == HOLD_WAIT_S
    assert run[-1][1]["pour/max-rot-velocity"] > 2.5  # the way back at full rate


def test_a_planned_skill_chooses_its_profile_once_when_the_pour_begins():
    """``plan`` gets the sensed time of the pour phase's first update, once, and the
    profile it returns is the one poured (the skill knows none before)."""
    asked: list[float] = []
    profile = TiltProfile(math.radians(30.0), 1.0, 0.5, math.radians(40.0))

    def plan(now_s: float) -> TiltProfile:
        asked.append(now_s)
        return profile

    skill = TiltProfileSkill(None, rate_hz=100.0, tolerance_m=0.0, plan=plan)
    skill.reset(_context())
    skill.begin_phase("pour", {"pour/wait": "tilt"})
    for k in range(200):
        skill.update({"cup_rotation": UPRIGHT, "scale_kg": None, "time_s": 3.0 + k / 100})
    assert asked == [3.0] and skill.profile is profile and skill.poured_through
    with pytest.raises(ValueError, match="a profile or a plan"):
        run_turntable_pour(None, TurntableTask(100.0, 0.3, 0.7), profile, plan=plan)


def test_score_is_paper_003s_band_with_a_signed_penalty():
    assert score(100.0, 100.0 + TOLERANCE_ML, 0.0) == (True, 0.0)
    assert score(100.0, 130.0, 0.0) == (False, pytest.approx(130.0 - 100.0 - TOLERANCE_ML))
    assert score(100.0, 60.0, 0.0) == (False, pytest.approx(60.0 - 100.0 + TOLERANCE_ML))
    ok, penalty = score(100.0, 100.0, SPILL_TOLERANCE_ML + 2.0)  # a spill: too much flow
    assert not ok and penalty == pytest.approx(SPILL_TOLERANCE_ML + 2.0)
    assert score(100.0, 100.0, SPILL_TOLERANCE_ML)[0]  # a few stray particles are no spill


def test_the_reach_window_fires_once_the_maker_has_turned_the_sector():
    task = TurntableTask(100.0, 0.3, 0.7)
    window = ReachWindow(task.window_s)
    assert task.window_s == pytest.approx(math.radians(120.0) / 0.3)

    class Now:
        def __init__(self, t: float) -> None:
            self.time_s = t

    assert window(Now(task.window_s - 0.01), None) == frozenset()
    assert window(Now(task.window_s), None) == {OUT_OF_REACH}
    assert window.closed_at_s == pytest.approx(task.window_s)
    with pytest.raises(ValueError, match="turntable task"):
        TurntableTask(100.0, 0.0, 0.7)


def test_the_target_velocity_is_the_rate_of_the_makers_position():
    """What the loop subtracts before the end test: against a finite difference of the
    maker's pose on the turning table (and zero for a maker fixed to the world)."""
    plant = PouringPlant(build_scene(SceneConfig(kind="turntable", fill=0.2, turntable_speed=0.4)))
    for _ in range(50):
        plant.step(np.zeros(7))
    before = plant.target_pose()[1]
    v = plant.target_velocity().copy()  # a view of the plant's buffer
    plant.step(np.zeros(7))
    rate = (plant.target_pose()[1] - before) / plant.dt
    assert np.linalg.norm(v) == pytest.approx(0.4 * 0.1, rel=0.01)  # omega r, r = 0.1 m
    assert v == pytest.approx(rate, abs=2e-4)
    fixed = PouringPlant(build_scene(SceneConfig(kind="pancake", fill=0.2)))
    assert np.all(fixed.target_velocity() == 0.0)


def test_a_demonstrator_chooses_past_the_onset_and_corrects_toward_success():
    cup = container("paper002-cup")
    surface = LevelSurface.of(cup.profile())
    who = ProfileDemonstrator(PROFILE_PARTICIPANTS[0], surface, np.random.default_rng(0))
    volume = 0.7 * cup.capacity_m3 * 1e6
    choice = who.choose(150.0, 0.3, volume, 7.0)
    onset = math.radians(surface.onset_deg(volume * 1e-6))
    assert onset < choice.alpha_rad < choice.final_tilt_rad
    assert 0.2 <= choice.pour_time_s <= 7.0
    for penalty in (-40.0, 40.0):
        name, after = who.retry(choice, 150.0, penalty, cut_short=False)
        i = PARAMETERS.index(name)
        moved = after.values()[i] - choice.values()[i]
        assert moved != 0.0 and np.sign(moved) == -np.sign(penalty)  # short: more; over: less
    name, after = who.retry(choice, 150.0, -40.0, cut_short=True)
    assert name in ("alpha_rad", "omega_rad_s")
    assert after.values()[PARAMETERS.index(name)] > choice.values()[PARAMETERS.index(name)]


def _synthetic_rows(n: int, seed: int = 0) -> list[dict]:
    """Turntable-like demonstrations: the amount poured grows with t_p and alpha_f; success
    within the band; failures name the pour time."""
    rng = np.random.default_rng(seed)
    rows = []
    for i in range(n):
        p, v, f = rng.uniform(80, 250), rng.uniform(0.15, 0.45), rng.uniform(400, 780)
        a, w = rng.uniform(0.6, 1.0), rng.uniform(0.6, 1.4)
        t, af = rng.uniform(0.5, 3.0), rng.uniform(0.9, 1.3)
        poured = 80.0 * t + 200.0 * (af - 0.9) + 0.05 * (f - 600)
        ok, penalty = score(p, poured, 0.0)
        rows.append(
            {
                **dict(zip(CONTEXT, (p, v, f), strict=True)),
                **dict(zip(PARAMETERS, (a, w, t, af), strict=True)),
                "success": ok,
                "penalty_ml": penalty,
                "changed": "" if ok else "pour_time_s",
                "name": f"d{i}",
            }
        )
    return rows


def test_the_svm_search_plans_and_refines_on_a_demonstration_table():
    rows = _synthetic_rows(240)
    search = SVMSearch(levels=6).fit(rows, CONTEXT, PARAMETERS)
    (report,) = search.fit_report()
    assert report["demonstrations"] == 240 and 0 < report["successes"] < 240
    assert "pour_time_s" in report["refinement_lines"]
    context = [150.0, 0.3, 600.0]
    plan = search.plan(context)
    assert plan.shape == (4,) and search.svm_.success(np.array([*context, *plan]))
    over = np.array([*context, 0.8, 1.0, 3.0, 1.1])  # ~280 ml for 150: over-pour
    refined = search.refine(over, +110.0)
    assert refined[2] < 3.0 and np.all(refined[[0, 1, 3]] == over[[3, 4, 6]])
    bad = [dict(r, changed="speed") if not r["success"] else r for r in rows]
    with pytest.raises(ValueError, match="not a parameter"):
        SVMSearch().fit(bad, CONTEXT, PARAMETERS)
    forest = SuccessForest().fit(rows)  # paper 002's forest on the successes only
    assert forest.plan(context).shape == (4,)


def test_the_demonstration_table_round_trips_and_a_bad_one_is_one_line(tmp_path):
    rows = [
        {
            **r,
            "participant": "p1",
            "task": "t0",
            "attempt": 1,
            "fill": 0.7,
            "poured_ml": 1.0,
            "spilled_ml": 0.0,
            "sensed_out_ml": 1.0,
            "cut_short": False,
            "seed": 3,
        }
        for r in _synthetic_rows(3)
    ]
    path = tmp_path / "t.csv"
    write_rows(rows, path)
    back = read_rows(path)
    assert [r["success"] for r in back] == [r["success"] for r in rows]
    assert back[0]["p_ml"] == pytest.approx(rows[0]["p_ml"])
    bad = tmp_path / "bad.csv"
    bad.write_text("name,p_ml\nx,1\n")
    with pytest.raises(ValueError, match="not a turntable table"):
        read_rows(bad)
    broken = tmp_path / "broken.csv"
    broken.write_text(",".join(COLUMNS) + "\n" + ",".join(["nan"] * len(COLUMNS)) + "\n")
    with pytest.raises(ValueError, match=r"broken.csv:2"):
        read_rows(broken)


def test_svm_evaluation_and_turntable_demos_refuse_bad_input_in_one_line(capsys, tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("name,p_ml\nx,1\n")
    code = main(["evaluate", "--learner", "svm", "--table", str(bad), "--out", str(tmp_path / "e")])
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not a turntable table" in err[0]
    code = main(["demos", "generate", "--protocol", "turntable", "--out", str(tmp_path / "x.h5")])
    assert code == 2
    assert "writes a CSV table" in capsys.readouterr().err


def test_task_stats_count_the_tries_as_the_robot_made_them():
    def pour(success: bool, sensed: float) -> dict:
        return {
            "success": success,
            "sensed_penalty_ml": sensed,
            "penalty_ml": 0.0 if success else -20.0,
            "cut_short": False,
            "poured_ml": 80.0,
            "sensed_out_ml": 81.0,
            "spilled_ml": 0.0,
        }

    lines = [
        {"tries": [pour(True, 0.0)]},
        {"tries": [pour(False, -20.0), pour(True, 0.0)]},
        {"tries": [pour(False, -20.0), pour(False, -5.0), pour(False, 0.0)]},
    ]
    stats = task_stats(lines, 3)
    assert stats["first_try_success_rate"] == pytest.approx(1 / 3, abs=1e-4)
    assert stats["success_rate_within_tries"] == pytest.approx(2 / 3, abs=1e-4)
    assert stats["mean_tries"] == pytest.approx(2.0)
    assert stats["pours_misjudged_by_sensors"] == 1  # the last one read as a success
    assert stats["max_abs_sensed_minus_out_ml"] == pytest.approx(1.0)
    # each condition's headline reads its own tasks
    named = [
        {**line, "learner": learner, "speed_rad_s": 0.2}
        for learner in LEARNERS
        for line in (lines if learner == "svm-volume" else lines[:1])
    ]
    summary = summarise(named, 3)
    assert condition_headline(summary, named, "svm-volume") == {
        "first_try_success_rate": pytest.approx(1 / 3, abs=1e-4),
        "success_rate_within_3_tries": pytest.approx(2 / 3, abs=1e-4),
        "mean_tries": pytest.approx(2.0),
    }
    assert condition_headline(summary, named, "svm-recovery", first_try=False) == {
        "success_rate_within_3_tries": 1.0,
        "mean_tries": 1.0,
    }


def test_a_pour_onto_the_turning_maker_runs_through_the_qp_and_the_sensors_see_it():
    """A real MuJoCo pour: the phases converge still relative to the maker (no timeout), the
    profile runs to its tilt-back inside the window, batter lands on the maker, and the
    wrist F/T's volume out of the cup agrees with the particles."""
    frame = load_motion_frame(default_frame()).bind({}, use_defaults=True)
    task = TurntableTask(120.0, 0.2, 0.7, seed=5)
    outcome = run_turntable_pour(
        frame, task, TiltProfile(math.radians(45.0), 0.8, 1.0, math.radians(55.0))
    )
    assert outcome.finished and outcome.failed_cycles == 0
    assert outcome.pour_ended_by == "converged" and not outcome.cut_short
    assert outcome.poured_ml > 20.0
    assert outcome.sensed_out_ml == pytest.approx(outcome.poured_ml + outcome.spilled_ml, abs=5.0)


def test_the_window_cuts_a_pour_too_long_for_a_fast_table():
    frame = load_motion_frame(default_frame()).bind({}, use_defaults=True)
    task = TurntableTask(150.0, 0.45, 0.6, seed=6)  # in reach for 4.65 s
    outcome = run_turntable_pour(
        frame, task, TiltProfile(math.radians(50.0), 0.6, 4.0, math.radians(60.0))
    )
    assert outcome.pour_ended_by == "event" and outcome.cut_short
    assert outcome.finished and not outcome.success
    assert outcome.sensed_penalty_ml(task.p_ml) < 0.0  # the robot knows it was cut short


def test_a_pour_planned_when_it_begins_ends_its_tilt_inside_the_window():
    """A fast table (in reach 5.24 s): planned from the time the window leaves when the pour
    begins (the real carry), a profile as long as that reaches its tilt-back in time."""
    frame = load_motion_frame(default_frame()).bind({}, use_defaults=True)
    task = TurntableTask(150.0, 0.4, 0.6, seed=6)
    left: list[float] = []

    def plan(left_s: float) -> TiltProfile:
        left.append(left_s)
        alpha, omega = math.radians(50.0), 0.6
        return TiltProfile(alpha, omega, left_s - alpha / omega - 0.3, math.radians(60.0))

    outcome = run_turntable_pour(frame, task, None, plan=plan)
    assert len(left) == 1
    assert left[0] == pytest.approx(task.window_s - outcome.pour_start_s, abs=0.02)
    assert outcome.pour_start_s < 2.0  # the frame's quick carry leaves most of the window
    assert not outcome.cut_short and outcome.finished and outcome.poured_ml > 20.0


def test_svm_volume_pours_what_it_planned_inside_the_window_on_the_shipped_table():
    """The condition ``svm-volume`` on a fast table: the try records the time the window
    left when the pour began (the measured carry), a prediction within the planner's
    tolerance of p, and the pour is not cut short; what it poured is near p."""
    from cbmc.data import turntable_table

    search = SVMSearch().fit(read_rows(turntable_table()), CONTEXT, PARAMETERS)
    frame = load_motion_frame(default_frame()).bind({}, use_defaults=True)
    task = TurntableTask(120.0, 0.4, 0.7, seed=7)
    (first, *_) = volume_tries(search, frame, task, 1)
    assert first["time_left_s"] == pytest.approx(task.window_s - first["pour_start_s"], abs=0.02)
    assert abs(first["predicted_ml"] - 120.0) + 2 * first["predicted_sd_ml"] <= 7.5
    assert not first["cut_short"] and first["failed_cycles"] == 0
    assert first["sensed_out_ml"] == pytest.approx(120.0, abs=TOLERANCE_ML)


def test_the_secant_step_aims_the_changed_parameter_at_zero_error():
    """Two tries that differ in t_p only, 30 ml short then 10 ml over: the next t_p lies
    where the line through them crosses zero; several changed parameters give no step."""
    from cbmc.runner.evaluation.svm import secant_step

    class Planner:
        states_ = np.array([[0, 0, 0, 0.5, 0.5, 0.1, 0.5], [0, 0, 0, 1.5, 1.5, 5.0, 1.5]])

    before = {"alpha_rad": 1.0, "omega_rad_s": 1.0, "pour_time_s": 1.0, "final_tilt_rad": 1.1}
    last = {**before, "pour_time_s": 2.0}
    step = secant_step(
        {**before, "sensed_out_ml": 70.0}, {**last, "sensed_out_ml": 110.0}, 100.0, Planner()
    )
    assert step[2] == pytest.approx(1.75) and np.all(step[[0, 1, 3]] == [1.0, 1.0, 1.1])
    both = {**last, "alpha_rad": 1.2, "sensed_out_ml": 110.0}
    assert secant_step({**before, "sensed_out_ml": 70.0}, both, 100.0, Planner()) is None
