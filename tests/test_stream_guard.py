"""The skills' stream guard (``cbmc.learners.stream_guard``): its head limit against the
geometry of the wetted arc solved on its own, its tilt limit against the plant's own lip
heads (``cbmc.robots.reservoir``'s), and the skill that carries it."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.optimize import brentq

from cbmc.learners.constant_velocity import ConstantVelocityPour
from cbmc.learners.stream_guard import TILT_LIMIT_RAD, StreamGuard, head_limits_m
from cbmc.learners.tilt_stream import stream_rows
from cbmc.robots.containers import container
from cbmc.robots.level_surface import LevelSurface

R, SHORT, REACH = 0.05, 0.01, 0.028  # paper 002's cup's lip, aimed 1 cm short, 2.8 cm reach


def _arc_end_distance(psi: float, theta: float) -> float:
    """[m] from the glass's axis to the lip point psi from the lowest one, seen from above."""
    return math.hypot(SHORT + R * (1.0 - math.cos(psi)) * math.cos(theta), R * math.sin(psi))


@pytest.mark.parametrize("theta_deg", [20.0, 45.0, 70.0, 90.0])
def test_the_head_limit_puts_the_wetted_arc_s_end_on_the_reach(theta_deg):
    theta = math.radians(theta_deg)
    psi_max = brentq(lambda p: _arc_end_distance(p, theta) - REACH, 0.0, math.pi / 2)
    exact = R * (1.0 - math.cos(psi_max)) * math.sin(theta)
    (limit,) = head_limits_m(R, SHORT, REACH, np.array([theta]))
    assert limit <= exact  # the arc's end never past the reach
    one_step = R * (math.cos(psi_max - math.pi / 180) - math.cos(psi_max)) * math.sin(theta)
    assert exact - limit <= one_step  # and short of it by under one angle of the grid
    psi_w = math.acos(1.0 - limit / (R * math.sin(theta)))  # the arc that head wets
    assert _arc_end_distance(psi_w, theta) <= REACH


def test_a_lip_within_the_reach_is_never_limited_and_one_aimed_beyond_it_always():
    thetas = np.radians([10.0, 60.0, 120.0])
    assert np.all(np.isinf(head_limits_m(0.008, SHORT, REACH, thetas)))  # a bottle's neck
    # a wider neck's far side lies past the reach while it is still nearly upright
    assert list(np.isinf(head_limits_m(0.0095, SHORT, REACH, thetas))) == [False, True, True]
    assert np.all(head_limits_m(R, REACH + 0.001, REACH, thetas) == 0.0)


def _guard(name: str, fill: float) -> tuple[StreamGuard, float]:
    c = container(name)
    volume_ml = fill * c.capacity_m3 * 1e6
    guard = StreamGuard(reach_share=REACH / 0.04)
    guard.begin(c.wall, volume_ml, 0.04, SHORT)
    return guard, volume_ml


@pytest.mark.parametrize(
    ("name", "fill", "poured_ml"),
    [("paper002-cup", 0.77, 0.0), ("paper002-cup", 0.4, 100.0), ("similar-bubble-cup", 0.6, 50.0)],
)
def test_at_the_tilt_limit_the_plant_s_wetted_lip_points_lie_within_the_reach(
    name, fill, poured_ml
):
    """The lip points the plant's reservoir pours over (head > 0: its weir's elements) at
    the guard's theta_max all lie within the reach of the glass's axis; 2 degrees further
    one lies beyond."""
    guard, volume_ml = _guard(name, fill)
    c = container(name)
    surface = LevelSurface.of(c.profile())
    r, lip_z = c.lip_radius_m, c.profile().height_m
    phi = np.linspace(-math.pi, math.pi, 720, endpoint=False)

    def farthest_wetted_m(theta: float) -> float:
        level = surface.state(theta, (volume_ml - poured_ml) * 1e-6).level_m
        heights = lip_z * math.cos(theta) + r * np.cos(phi) * math.sin(theta)  # reservoir's
        psi = math.pi - np.abs(phi[level > heights])  # from the lowest point, -x
        x = SHORT + r * (1.0 - np.cos(psi)) * math.cos(theta)
        return float(np.hypot(x, r * np.sin(psi)).max())

    theta_max = guard.tilt_limit_rad(poured_ml)
    assert 0.0 < theta_max < math.radians(90.0)
    assert farthest_wetted_m(theta_max) <= REACH + 1e-4
    assert farthest_wetted_m(theta_max + math.radians(2.0)) > REACH


def test_the_tilt_limit_rises_as_the_cup_empties_and_a_bottle_has_none():
    guard, volume_ml = _guard("paper002-cup", 0.7)
    limits = [guard.tilt_limit_rad(ml) for ml in (0.0, 100.0, 200.0, 300.0)]
    assert limits == sorted(limits) and limits[-1] - limits[0] > math.radians(20.0)
    bottle, _ = _guard("wine-bottle", 0.7)
    assert bottle.tilt_limit_rad(0.0) == TILT_LIMIT_RAD


def test_the_command_passes_under_the_limit_and_is_bounded_over_it():
    guard, _ = _guard("paper002-cup", 0.5)
    theta_max = guard.tilt_limit_rad(0.0)
    assert guard.command(0.0, theta_max - 0.2, 0.0, 0.3) == 0.3  # 10/s * 0.2 rad = 2 rad/s
    bounded = guard.command(0.5, theta_max - 0.01, 0.0, 0.3)
    assert bounded == pytest.approx(guard.gain_1_s * 0.01, rel=1e-3)
    assert guard.command(1.0, theta_max + 0.05, 0.0, 0.3) < 0.0  # past it: back
    assert guard.limited_s == pytest.approx(1.0)
    assert guard.command(1.5, theta_max + 0.05, math.nan, 0.3) == 0.3  # no weighing: no bound


def _told(name: str, **more: object) -> dict[str, object]:
    c = container(name)
    return {
        "cup_height_m": c.height_m,
        "lip_radius_m": c.lip_radius_m,
        "kappa_1_m": 2.0 / c.diameter_m,
        "volume_ml": 0.77 * c.capacity_m3 * 1e6,
        "v_desired_ml": 250.0,
        "density_kg_m3": 1000.0,
        **more,
    }


def test_a_skill_with_the_guard_must_be_told_the_wall_and_the_glass():
    skill = ConstantVelocityPour(stream_guard=True)
    with pytest.raises(ValueError, match="inner_wall and glass_radius_m"):
        skill.reset(_told("paper002-cup"))
    ConstantVelocityPour().reset(_told("paper002-cup"))  # without the guard, not needed


def test_a_skill_with_the_guard_holds_a_full_cup_where_one_without_tilts_on():
    c = container("paper002-cup")
    told = _told("paper002-cup", inner_wall=c.wall, glass_radius_m=0.04)
    streamed = {f"p/{row}": "tilt" for row in stream_rows()}
    tilts = {}
    for guarded in (True, False):
        skill = ConstantVelocityPour(stream_guard=guarded, lip_short_m=SHORT)
        skill.reset(told)
        skill.begin_phase("p", streamed)
        alpha = 0.0
        for k in range(3 * 60):  # 3 s at 20 deg/s, nothing yet in the glass
            tilt = skill._stream.alpha_rad
            c_, s_ = math.cos(tilt), math.sin(tilt)
            rotation = np.array([[c_, 0.0, s_], [0.0, 1.0, 0.0], [-s_, 0.0, c_]])
            sample = SimpleNamespace(time_s=k / 60.0, cup_rotation=rotation, scale_kg=0.0)
            skill.update(sample)
            alpha = skill._stream.alpha_rad
        tilts[guarded] = alpha
    guard = StreamGuard()  # the skill's: the default reach
    guard.begin(c.wall, told["volume_ml"], 0.04, SHORT)
    assert tilts[False] > math.radians(55.0)
    assert tilts[True] == pytest.approx(guard.tilt_limit_rad(0.0), abs=math.radians(1.0))
