"""The liquid: the level-surface geometry against closed forms and sampling, the weir and
film laws, the opening's orifice and flooding limits on a narrow neck, and the plant's pour
against the level surface (real MuJoCo plant)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cbmc.robots.containers import container
from cbmc.robots.level_surface import LevelSurface, RevolutionProfile
from cbmc.robots.liquid import LIQUIDS
from cbmc.robots.pouring_task import TARGET_ML
from cbmc.robots.reservoir import FLOODING_C, Reservoir
from cbmc.robots.scene import SceneConfig
from cbmc.robots.tilt_probe import tilt_pour

PAPER_CUP = RevolutionProfile.cylinder(0.05, 0.108)  # r 5 cm, h 10.8 cm


def test_onset_and_target_tilts_match_the_level_surface_of_paper_002s_cup():
    """Issue 12's table (quasi-static: the cylinder's volume below the plane through the
    lip), and the closed form tan(theta) = (h - level) / r where the plane misses the floor."""
    surface = LevelSurface(PAPER_CUP)
    capacity = PAPER_CUP.capacity_m3
    onset = {0.20: 66.1, 0.36: 55.2, 0.52: 46.0, 0.68: 34.7, 0.84: 19.1, 1.00: 0.0}
    out = {0.20: 71.5, 0.36: 59.3, 0.52: 49.7, 0.68: 39.7, 0.84: 25.9, 1.00: 7.9}
    for fill in onset:
        volume = fill * capacity
        assert surface.onset_deg(volume) == pytest.approx(onset[fill], abs=0.1)
        assert surface.tilt_for_outflow_deg(volume, TARGET_ML * 1e-6) == pytest.approx(
            out[fill], abs=0.1
        )
    for fill in (0.6, 0.84):  # 2 r tan(theta) < h: the plane through the lip misses the floor
        level = fill * 0.108
        exact = math.degrees(math.atan((0.108 - level) / 0.05))
        assert surface.onset_deg(fill * capacity) == pytest.approx(exact, abs=0.02)


def test_level_and_centre_of_mass_agree_with_sampling():
    rng = np.random.default_rng(0)
    n = 400_000
    radius, angle = 0.05 * np.sqrt(rng.uniform(size=n)), rng.uniform(0, 2 * np.pi, n)
    points = np.stack([radius * np.cos(angle), radius * np.sin(angle), rng.uniform(0, 0.108, n)])
    surface = LevelSurface(PAPER_CUP)
    for theta_deg, fill in ((0.0, 0.4), (35.0, 0.5), (62.0, 0.2), (80.0, 0.02)):
        theta = math.radians(theta_deg)
        state = surface.state(theta, fill * PAPER_CUP.capacity_m3)
        below = points[0] * math.sin(theta) + points[2] * math.cos(theta) <= state.level_m
        assert below.mean() == pytest.approx(fill, abs=0.005), theta_deg
        assert points[0, below].mean() == pytest.approx(state.com_x_m, abs=5e-4), theta_deg
        assert points[2, below].mean() == pytest.approx(state.com_z_m, abs=5e-4), theta_deg
        assert state.head_m < 0  # all of it below the lip: nothing flows
        assert fill * PAPER_CUP.capacity_m3 < surface.volume_below_lip_m3(theta)


def _tilted(
    profile: RevolutionProfile, volume_m3: float, liquid_name: str = "water", floor_m: float = 0.0
) -> Reservoir:
    """A reservoir of ``volume_m3`` [m^3] in ``profile`` (the pending outflow makes up the
    part of a particle)."""
    liquid = LIQUIDS[liquid_name]
    particles = int(volume_m3 / liquid.particle_volume_m3) + 1
    reservoir = Reservoir(
        profile, floor_m, particles, liquid.particle_volume_m3, liquid.density_kg_m3,
        liquid.viscosity_pa_s, liquid.discharge_coefficient, profile.lip_radius_m + 0.004,
        liquid.particle_radius_m, 9.81, np.random.default_rng(0),
    )  # fmt: skip
    reservoir.pending_m3 = particles * liquid.particle_volume_m3 - volume_m3
    return reservoir


def _rotation(theta: float) -> np.ndarray:
    """Container -> world, tilted by theta [rad] about y (the container's x tilts down)."""
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _flow_at_head(
    profile: RevolutionProfile, theta_deg: float, head_m: float, liquid_name: str = "water"
) -> Reservoir:
    """The reservoir after one 1 us step tilted ``theta_deg`` (a whole degree) with the surface
    ``head_m`` above the lip's lowest point (its ``flow_m3_s``, ``state``)."""
    surface = LevelSurface.of(profile)
    theta = math.radians(theta_deg)
    i = int(round(theta_deg))
    level = surface.lip_low_m(theta) + head_m
    reservoir = _tilted(
        profile, float(np.interp(level, surface.levels[i], surface.volumes[i])), liquid_name
    )
    reservoir.step(_rotation(theta), np.zeros(3), np.zeros(6), 1e-6, lambda p, v: True)
    assert reservoir.state.head_m == pytest.approx(head_m, abs=2e-4)
    return reservoir


def _flow(liquid_name: str, head_m: float) -> float:
    """Outflow [m^3/s] of the cup tilted 60 deg with the surface ``head_m`` above the lip."""
    return _flow_at_head(PAPER_CUP, 60.0, head_m, liquid_name).flow_m3_s


def test_water_follows_the_weir_and_batter_the_film_law():
    """Over a circular lip the wetted width grows as sqrt(h): flow ~ h^2 for the weir
    (q ~ h^1.5 per width), ~ h^3.5 for a viscous film (q ~ h^3); the batter flows slower."""
    for name, exponent in (("water", 2.0), ("batter", 3.5)):
        small, double = _flow(name, 0.001), _flow(name, 0.002)
        assert math.log2(double / small) == pytest.approx(exponent, abs=0.25), name
    assert _flow("batter", 0.005) < 0.5 * _flow("water", 0.005)


def test_a_narrow_neck_passes_no_more_than_its_opening_as_an_orifice():
    """The wine bottle's 19 mm neck near horizontal, the surface over part of its opening:
    the flow is the orifice law C_d sum sqrt(2 g depth) dA over the submerged part of the
    opening's disk, here integrated by sampling the disk."""
    neck = container("wine-bottle").profile()
    rng = np.random.default_rng(1)
    n, r = 400_000, neck.lip_radius_m
    radius, angle = r * np.sqrt(rng.uniform(size=n)), rng.uniform(0, 2 * np.pi, n)
    for theta_deg, head_m in ((85.0, 0.008), (85.0, 0.018), (80.0, 0.015)):
        reservoir = _flow_at_head(neck, theta_deg, head_m)
        theta = math.radians(theta_deg)
        heights = neck.height_m * math.cos(theta) + radius * np.cos(angle) * math.sin(theta)
        depth = np.maximum(reservoir.state.level_m - heights, 0.0)
        orifice = 0.6 * math.pi * r**2 * float(np.sqrt(2 * 9.81 * depth).mean())
        assert reservoir.flow_m3_s == pytest.approx(orifice, rel=0.02), (theta_deg, head_m)


def _emitted(profile: RevolutionProfile, theta_deg: float, head_m: float) -> np.ndarray:
    """The velocities [m/s] (n, 3) of the particles a still reservoir releases in 0.2 s
    tilted ``theta_deg`` about y, its surface ``head_m`` above the lip's lowest point."""
    reservoir = _flow_at_head(profile, theta_deg, head_m)
    rotation, out = _rotation(math.radians(theta_deg)), []
    for _step in range(200):
        out += reservoir.step(rotation, np.zeros(3), np.zeros(6), 0.001, lambda p, v: True)
    assert len(out) >= 5
    return np.array([e.velocity for e in out])


def test_an_orifice_jets_along_the_axis_and_a_weir_spills_over_its_crest():
    """Under the orifice law (the wine bottle's neck near horizontal, under 12 mm of head)
    the particles leave along the axis at Torricelli's speed, none sideways (a neck that
    sprayed across its opening spilled beside the glass); over a cup's weir
    (paper 002's cup at 60 deg, 6 mm of head) they leave outwards in the lip's plane, from
    the wetted arc about its lowest point: down the slope."""
    neck = container("wine-bottle").profile()
    jet = _emitted(neck, 85.0, 0.012)
    axis = _rotation(math.radians(85.0))[:, 2]
    speed = np.linalg.norm(jet, axis=1)
    np.testing.assert_allclose(jet @ axis, speed, rtol=1e-9)
    assert np.all(speed <= math.sqrt(2 * 9.81 * 0.012) + 1e-9)
    assert np.all(speed > 0.0)
    crest = _emitted(PAPER_CUP, 60.0, 0.006)
    assert np.all(np.abs(crest @ _rotation(math.radians(60.0))[:, 2]) < 1e-9)  # in its lip
    assert np.all(crest[:, 0] > 0.0) and np.all(crest[:, 2] < 0.0)  # out and down


@pytest.mark.parametrize("name", ["wine-bottle", "narrow-neck-bottle", "paper002-cup"])
def test_the_liquid_stays_in_its_container_at_every_tilt(name):
    """The liquid's centre of mass (what the wrist feels) lies within the container, or at
    most 6 lip radii past its lip below 90 degrees (the weir's head over the lip), at every
    tilt and fill: a narrow neck's liquid is never stored in a tube metres past its mouth."""
    cup = container(name)
    profile = cup.profile()
    surface = LevelSurface.of(profile)
    reach = profile.height_m + 6 * profile.lip_radius_m
    for theta_deg in range(0, 181, 5):
        for fill in (0.1, 0.4, 0.7, 0.95):
            state = surface.state(math.radians(theta_deg), fill * profile.capacity_m3)
            top = profile.height_m if theta_deg > 90 else reach
            assert 0.0 <= state.com_z_m <= top, (theta_deg, fill)
            assert abs(state.com_x_m) <= max(profile.radii), (theta_deg, fill)


def _wallis_flow_m3_s(diameter_m: float) -> float:
    """Wallis's flooding limit solved by bisection on sqrt(j_G*) + sqrt(j_L*) = C, j_G = j_L
    (water 998, air 1.2 kg/m^3) [m^3/s]."""
    scale = 9.81 * diameter_m * (998.0 - 1.2)
    lo, hi = 0.0, 10.0
    for _ in range(100):
        j = 0.5 * (lo + hi)
        air, water = j * math.sqrt(1.2 / scale), j * math.sqrt(998.0 / scale)
        lo, hi = (j, hi) if math.sqrt(air) + math.sqrt(water) < FLOODING_C else (lo, j)
    return j * math.pi * diameter_m**2 / 4.0


@pytest.mark.parametrize("theta_deg", [100.0, 150.0])
def test_a_bottle_past_horizontal_glugs_at_the_flooding_limit_not_in_a_dump(theta_deg):
    """Held past 90 deg with its neck under the liquid the wine bottle drains at Wallis's
    counter-current limit, the particles counted over 2 s (before: its whole body of liquid
    left as through an open orifice, 500 ml/s); it empties of all it cannot hold."""
    bottle = container("wine-bottle")
    profile, water = bottle.profile(), LIQUIDS["water"]
    reservoir = _tilted(profile, 0.6 * bottle.capacity_m3, floor_m=bottle.floor_m)
    rotation, released, dt = _rotation(math.radians(theta_deg)), [], 0.001
    for _step in range(60_000):
        out = reservoir.step(rotation, np.zeros(3), np.zeros(6), dt, lambda p, v: True)
        released.append(len(out))
        if reservoir.in_cup == 0:
            break
    rate = sum(released[1000:3000]) * water.particle_volume_m3 / 2.0
    limit = _wallis_flow_m3_s(2 * profile.lip_radius_m)
    assert limit == pytest.approx(45.7e-6, rel=0.01)  # 45.7 ml/s through 19 mm
    assert rate == pytest.approx(limit, rel=0.03)
    # about 12 s for its 547 ml, to within 5 ml of what the tilted bottle holds (at 100 deg
    # its shoulder's low side keeps 7.8 ml; the last ml drain as a weir under a falling head)
    kept = LevelSurface.of(profile).volume_below_lip_m3(math.radians(theta_deg))
    assert reservoir.volume_m3 <= kept + 5e-6


@pytest.mark.parametrize("fill", [0.2, 0.68])
def test_the_plant_pours_where_the_level_surface_reaches_the_lip(fill):
    """Tilted at 5 deg/s about its lip: the first particle leaves within 5 deg after the
    level-surface angle (the head over the lip has to build first), no avalanche, the flow
    goes on with the tilt, and every particle is accounted for."""
    run = tilt_pour(SceneConfig(fill=fill), rate_deg_s=5.0, past_onset_deg=10.0)
    assert run.level_onset_deg < run.onset_deg < run.level_onset_deg + 5.0
    assert run.burst_ml() <= 10.0
    counts = run.counts
    assert counts.total == SceneConfig(fill=fill).particles
    assert run.out_ml[-1] == pytest.approx(
        (counts.total - counts.in_cup) * LIQUIDS["batter"].particle_ml
    )
    assert run.out_ml[-1] > 10.0


def test_a_cup_tilted_slowly_through_its_onset_pours_only_over_its_crest():
    """Paper 002's cup, 77 % full, tilted at 2 deg/s through its onset (25.6 deg) and held
    there: the level hovers at the lip as the outflow takes what the tilt lifts over it, and
    every particle leaves over the crest, in the lip's plane. (Until the fix, a step whose
    head read a hair under zero while the volume read a hair over what the cup holds below
    its lip, two tables interpolated apart, took the branch of a container turned over
    faster than it can flow out and shot the particle up the cup's axis at 0.47 m/s: onto
    the table, the remaining spill of the stream guard's cups.)"""
    surface = LevelSurface.of(PAPER_CUP)
    volume = 0.77 * PAPER_CUP.capacity_m3
    onset = math.radians(surface.onset_deg(volume))
    reservoir = _tilted(PAPER_CUP, volume)
    out, axes = [], []
    for k in range(4000):  # 2 s tilting from 1 degree under the onset, then 2 s held
        theta = onset - math.radians(1.0) + math.radians(2.0) * min(k, 2000) * 0.001
        rotation = _rotation(theta)
        emitted = reservoir.step(rotation, np.zeros(3), np.zeros(6), 0.001, lambda p, v: True)
        out += [e.velocity for e in emitted]
        axes += [rotation[:, 2]] * len(emitted)
    assert len(out) >= 5
    along = np.einsum("ij,ij->i", np.array(out), np.array(axes))
    assert np.all(np.abs(along) < 1e-9)
