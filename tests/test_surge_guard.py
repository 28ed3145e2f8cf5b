"""The held mass from the wrist F/T (``cbmc.robots.held_mass``) and the skills' surge guard
(``cbmc.learners.surge_guard``) on sensor records built from a known mass and motion."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from cbmc.learners.constant_velocity import ConstantVelocityPour
from cbmc.learners.surge_guard import SURGE_ML_S, SurgeGuard
from cbmc.learners.tilt_stream import stream_rows
from cbmc.robots.containers import container
from cbmc.robots.held_mass import HeldMass

G = 9.81
RATE_HZ = 60.0


def _tilted(tilt_rad: float) -> np.ndarray:
    """World <- cup for a cup tilted ``tilt_rad`` about the world y axis."""
    c, s = math.cos(tilt_rad), math.sin(tilt_rad)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _sample(t: float, kg: float, tilt_rad: float, accel: np.ndarray | None = None):
    """What the sensors read at ``t`` of a cup holding ``kg`` at ``tilt_rad``, accelerated
    by ``accel`` (world) from rest at t = 0: F = m (a + g z) in cup axes."""
    a = np.zeros(3) if accel is None else accel
    rotation = _tilted(tilt_rad)
    force = rotation.T @ (kg * (a + np.array([0.0, 0.0, G])))
    return SimpleNamespace(
        time_s=t,
        cup_rotation=rotation,
        wrist_ft=np.r_[force, 0.0, 0.0, 0.0],
        cup_twist=np.r_[a * t, 0.0, 0.0, 0.0],
        scale_kg=0.0,
    )


def test_the_held_mass_is_the_mass_whatever_the_tilt_and_the_acceleration():
    weigh = HeldMass(filter_s=0.1, gravity_m_s2=G)
    accel = np.array([2.0, -1.0, 1.5])
    for k in range(30):
        s = _sample(k / RATE_HZ, 0.42, math.radians(70.0), accel)
        kg = weigh.kg(s.time_s, s.cup_rotation, s.wrist_ft[:3], s.cup_twist[:3])
    assert kg == pytest.approx(0.42, rel=1e-9)
    naive = np.linalg.norm(0.42 * (accel + [0.0, 0.0, G])) / G  # without the acceleration
    assert abs(naive - 0.42) > 0.02


def test_a_broken_f_t_sample_is_left_out_of_the_weighing():
    weigh = HeldMass(filter_s=0.1, gravity_m_s2=G)
    s = _sample(0.0, 0.3, 0.5)
    assert math.isnan(weigh.kg(0.0, s.cup_rotation, [math.nan, 0.0, 0.0], s.cup_twist[:3]))
    for k in range(1, 20):
        s = _sample(k / RATE_HZ, 0.3, 0.5)
        force = [math.nan] * 3 if k == 10 else s.wrist_ft[:3]
        kg = weigh.kg(s.time_s, s.cup_rotation, force, s.cup_twist[:3])
        assert kg == pytest.approx(0.3, rel=1e-9)


def _pour(guard: SurgeGuard, flows: list[tuple[float, float, float]], kg: float = 0.5):
    """Run ``guard`` through (seconds, outflow [ml/s], tilt [deg]) stretches at 60 Hz with
    the rule commanding +0.3 rad/s; the commands and the mass left."""
    guard.begin(1000.0)
    t, commands = 0.0, []
    for seconds, flow_ml_s, tilt_deg in flows:
        for _ in range(int(round(seconds * RATE_HZ))):
            t += 1.0 / RATE_HZ
            kg -= flow_ml_s * 1e-6 * 1000.0 / RATE_HZ
            tilt = math.radians(tilt_deg)
            commands.append(guard.command(_sample(t, kg, tilt), tilt, 0.3))
    return commands


def test_a_pour_within_the_demonstrations_flow_passes_the_rule_s_command():
    commands = _pour(SurgeGuard(), [(1.0, 0.0, 40.0), (3.0, 0.8 * SURGE_ML_S, 80.0)])
    assert commands == [0.3] * len(commands)


def test_a_surge_caps_the_tilt_below_where_it_began_and_the_cap_creeps_up_once_it_ends():
    guard = SurgeGuard(margin_rad=math.radians(5.0), creep_rad_s=math.radians(1.0))
    commands = _pour(guard, [(1.0, 30.0, 85.0), (0.5, 300.0, 92.0)])
    assert len(guard.surges) == 1
    surge = guard.surges[0]
    assert surge["outflow_ml_s"] > SURGE_ML_S and surge["tilt_rad"] == pytest.approx(
        math.radians(92.0)
    )
    cap = guard.cap_rad
    assert cap is not None and cap < math.radians(87.5)
    assert commands[-1] == pytest.approx(10.0 * (cap - math.radians(92.0)))  # back, at once
    assert commands[-1] < -0.8
    # the surge over, at the cap: the guard re-arms and the cap rises at its creep
    commands = _pour_on(guard, seconds=2.0, tilt_deg=86.0)
    assert guard.cap_rad == pytest.approx(cap + math.radians(1.0) * 2.0, abs=math.radians(0.5))
    assert len(guard.surges) == 1


def _pour_on(guard: SurgeGuard, seconds: float, tilt_deg: float) -> list[float]:
    """Go on from where ``_pour`` left ``guard`` with no outflow."""
    t0, kg = guard._held[-1]
    commands = []
    for k in range(1, int(round(seconds * RATE_HZ)) + 1):
        t = t0 + k / RATE_HZ
        commands.append(
            guard.command(_sample(t, kg, math.radians(tilt_deg)), math.radians(tilt_deg), 0.3)
        )
    return commands


def test_nothing_fires_while_the_cup_is_still_nearly_upright():
    guard = SurgeGuard()
    commands = _pour(guard, [(1.0, 400.0, 5.0)])
    assert guard.surges == [] and commands == [0.3] * len(commands)


def test_a_skill_with_the_guard_tilts_back_after_a_surge_and_one_without_tilts_on():
    b = container("narrow-neck-bottle")
    told = {
        "cup_height_m": b.height_m,
        "lip_radius_m": b.lip_radius_m,
        "kappa_1_m": 2.0 / b.diameter_m,
        "volume_ml": 300.0,
        "v_desired_ml": 250.0,
        "density_kg_m3": 1000.0,
    }
    streamed = {f"p/{row}": "tilt" for row in stream_rows()}
    tilt, kg = math.radians(92.0), 0.6
    alphas = {}
    for guarded in (True, False):
        skill = ConstantVelocityPour(surge_guard=guarded)
        skill.reset(told)
        skill.begin_phase("p", streamed)
        skill._stream.alpha_rad = tilt
        t, m = 0.0, kg
        for _ in range(int(RATE_HZ)):  # 1 s: 300 ml/s leaves, the scale sees 100 ml/s
            t += 1.0 / RATE_HZ
            m -= 300e-6 * 1000.0 / RATE_HZ
            sample = _sample(t, m, tilt)
            sample.scale_kg = 0.1 * t
            skill.update(sample)
        alphas[guarded] = skill._stream.alpha_rad
    assert alphas[False] > tilt  # the rule tilts on at 20 deg/s
    assert alphas[True] < tilt - math.radians(3.0)


def test_a_series_builds_its_skill_with_the_options_its_specs_carry(tmp_path):
    from cbmc.learners.lstm import random_weights, save_weights
    from cbmc.runner.practice import make_skill, practice_specs

    weights = tmp_path / "m.npz"
    save_weights(random_weights(seed=3), weights)
    guard = (("surge_guard", True),)
    specs = practice_specs("narrow-neck-bottle", 2, str(weights), tmp_path, 1, options=guard)
    assert [s.options for s in specs] == [guard, guard]
    assert make_skill("lstm", str(weights), guard).guard is not None
    assert make_skill("lstm", str(weights)).guard is None  # cached apart, by the options


def test_gip_practises_with_the_skill_s_options_and_its_models_record_them(
    tmp_path, gip_without_pours
):
    from cbmc.runner import practice

    seen, provenances = gip_without_pours
    guard = (("surge_guard", True),)
    practice.gip_batch("m0.npz", "narrow-neck-bottle", 2, tmp_path / "b", options=guard)
    practice.gip_gradual("m0.npz", "narrow-neck-bottle", 2, tmp_path / "g", rounds=1, options=guard)
    assert len(seen) == 6 and all(s.options == guard for s in seen)
    assert [p["skill_options"] for p in provenances] == [{"surge_guard": True}] * 2


def test_the_flow_while_the_cup_still_tilts_back_does_not_lower_the_cap_again():
    """After a surge at 92 degrees (cap 87) the weighing dips and the outflow reads high
    again at 89: that is the first surge's flow, the cap stays. Back under the cap and the
    outflow low, the guard re-arms, and a new surge there lowers the cap."""
    guard = SurgeGuard(margin_rad=math.radians(5.0), creep_rad_s=math.radians(1.0))
    stretches = [(1.0, 30.0, 85.0), (0.5, 300.0, 92.0), (0.3, 0.0, 89.0), (0.3, 300.0, 88.0)]
    _pour(guard, stretches)
    assert len(guard.surges) == 1 and guard.cap_rad == pytest.approx(math.radians(87.0), abs=1e-3)
    _pour(guard, [*stretches, (0.5, 0.0, 86.0), (0.3, 300.0, 86.5)])
    assert [round(math.degrees(s["tilt_rad"]), 1) for s in guard.surges] == [92.0, 86.5]
    assert guard.cap_rad == pytest.approx(math.radians(81.5), abs=math.radians(0.2))
