"""The naive demonstrators: protocol, one real trial in the plant, a resumable generation."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest

from cbmc.robots.containers import CONTAINERS
from cbmc.robots.demonstrator import PARTICIPANTS, NaiveDemonstrator, Perception, Step
from cbmc.runner.demonstrations import FILLS, glass_protocol, protocol, run_trial


def test_protocol_is_six_blocks_of_five_in_latin_square_order():
    specs = protocol(6)
    assert len(specs) == 6 * 6 * 5
    for p in range(6):
        blocks = [s.condition for s in specs if s.participant == p and s.repetition == 0]
        assert sorted(blocks) == list(range(len(FILLS)))  # each condition once per person
    for b in range(6):  # and once per block position across people (a Latin square)
        column = [s.condition for s in specs if s.block == b and s.repetition == 0]
        assert sorted(column) == list(range(len(FILLS)))
    assert len({s.seed for s in specs}) == len(specs)
    assert Counter(s.name for s in specs).most_common(1)[0][1] == 1


def test_demonstrator_reacts_to_leaving_only_after_its_delay():
    rng = np.random.default_rng(0)
    person = NaiveDemonstrator(PARTICIPANTS[0], np.zeros(3), np.array([0.3, 0.0, 0.02]), 2.38, rng)
    person.step, person.angle = Step.TILT, 1.5
    t = 0.0
    for _ in range(50):
        t += 0.001
        person.target(Perception(t, np.zeros(3), left_cup=5, cup_supported=False))
    assert person.step is Step.TILT  # 50 ms: not noticed yet
    while person.step is Step.TILT and t < 1.0:
        t += 0.001
        person.target(Perception(t, np.zeros(3), left_cup=5, cup_supported=False))
    assert person.step is not Step.TILT
    assert t >= 0.05 + person.style.reaction_s - 0.06  # about its reaction time after


def test_glass_protocol_pours_at_least_280_times_from_every_training_container():
    trials = glass_protocol(0)
    pours = [(t, goal) for t in trials for goal in t.goals_ml]
    assert len(pours) >= 280
    training = {c.name for c in CONTAINERS.values() if c.group == "training"}
    assert {t.container for t in trials} == training and len(training) >= 9
    assert all(t.kind == "glass" and not t.repeat for t in trials)
    for t in trials:  # never more asked for than the container holds
        assert sum(t.goals_ml) < t.fill * CONTAINERS[t.container].capacity_m3 * 1e6
    drinks = [t for t in trials if len(t.goals_ml) == 4]
    assert drinks and all(t.goals_ml == (100.0,) * 4 for t in drinks)
    assert len({t.name for t in trials}) == len({t.seed for t in trials}) == len(trials)


def _pour_by_perception(person: NaiveDemonstrator, ml_per_s: float, limit_s: float = 60.0):
    """Drive a demonstrator with a made-up plant: liquid leaves at ``ml_per_s`` while the cup
    is tilted past 40 degrees; returns the volume that left during each drink [ml]."""
    t, left_ml, per_drink = 0.0, 0.0, [0.0]
    while not person.done and t < limit_s:
        t += person.dt
        if person.angle > 0.7:
            left_ml += ml_per_s * person.dt
            per_drink[-1] += ml_per_s * person.dt
        if person.step is Step.PAUSE and per_drink[-1] > 0:
            per_drink.append(0.0)
        position = person.position
        supported = person.step is Step.SET_DOWN and person._t_step > 0.6
        person.target(Perception(t, position, int(left_ml / person.particle_ml), supported))
    return per_drink


def test_a_demonstrator_pours_drinks_in_a_row_tilting_back_between_them():
    rng = np.random.default_rng(3)
    goals = (100.0, 100.0, 100.0, 100.0)
    style = PARTICIPANTS[3]
    person = NaiveDemonstrator(
        style, np.zeros(3), np.array([0.3, 0.0, 0.14]), 0.736, rng, goals_ml=goals,
        onset_rad=lambda left_ml: 0.8 + left_ml / 1000.0, lip_m=(0.108, 0.054),
        target_radius_m=0.04,
    )  # fmt: skip
    per_drink = _pour_by_perception(person, ml_per_s=40.0)
    assert person.done and len(person.drink_starts_s) == 4
    assert np.all(np.diff(person.drink_starts_s) > 1.0)  # a pause upright between drinks
    assert len([v for v in per_drink if v > 0]) == 4
    for volume in per_drink[:4]:  # each near 100 ml: its volume impression is off by its bias
        assert 40.0 < volume < 200.0
    # it lifted clear of the target's top before carrying the cup
    assert person.lift_to[2] >= 0.14 + 0.05 - 1e-12
    with pytest.raises(ValueError, match="goals_ml must be positive"):
        NaiveDemonstrator(style, np.zeros(3), np.zeros(3), 0.7, rng, goals_ml=(50.0, 0.0))


def test_one_demonstration_in_the_plant_is_a_full_pour():
    spec = protocol(6)[60]  # participant 3, block 1
    trial = run_trial(spec)
    outcome, data = trial["outcome"], trial["data"]
    assert outcome["finished"]  # lifted, poured, tilted back, set down
    assert outcome["poured_ml"] > 0
    total = outcome["particles"]["total"]
    assert (
        sum(outcome["particles"][k] for k in ("poured", "spilled", "in_cup", "in_flight")) == total
    )
    lift = data["events"]["lift"]
    assert len(lift) >= 1 and np.isfinite(lift[0, 1])  # the cup was set down again
    assert trial["attrs"]["participant"] == PARTICIPANTS[spec.participant].name


def test_keyboard_teleoperation_keys_move_the_target():
    import math

    from cbmc.runner import teleop

    t = teleop.KeyboardTeleop(np.array([0.4, -0.2, 0.0]))
    for key in (teleop.KEY_UP, teleop.KEY_UP, teleop.KEY_LEFT, teleop.KEY_PAGE_UP):
        t.on_key(key)
    np.testing.assert_allclose(t.position, [0.42, -0.19, 0.01])
    for _ in range(40):
        t.on_key(teleop.KEY_T)
    assert t.tilt_rad == pytest.approx(teleop.MAX_TILT_RAD)
    t.on_key(teleop.KEY_G)
    assert t.tilt_rad == pytest.approx(teleop.MAX_TILT_RAD - math.radians(5))
    np.testing.assert_allclose(np.linalg.norm(t.axis), 1.0)
    t.on_key(ord("X"))  # unknown keys change nothing
    assert not t.finished
    t.on_key(teleop.KEY_ENTER)
    assert t.finished and t.save


def test_recording_by_hand_needs_a_display(monkeypatch, capsys):
    from cbmc.cli import main

    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["demos", "record", "--out", "unused.h5"]) == 2
    assert "no display" in capsys.readouterr().err
