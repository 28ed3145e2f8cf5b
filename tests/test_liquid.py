"""The liquid: the level-surface geometry against closed forms and sampling, the weir and
film laws, and the plant's pour against the level surface (real MuJoCo plant)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cbmc.robots.level_surface import LevelSurface, RevolutionProfile
from cbmc.robots.liquid import LIQUIDS
from cbmc.robots.pouring_task import TARGET_ML
from cbmc.robots.reservoir import Reservoir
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


def _flow(liquid_name: str, head_m: float) -> float:
    """Outflow [m^3/s] of the cup tilted 60 deg with the surface ``head_m`` above the lip."""
    liquid = LIQUIDS[liquid_name]
    surface = LevelSurface.of(PAPER_CUP)
    theta = math.radians(60)
    lip = surface.lip_low_m(theta)
    levels, volumes = surface.levels, surface.volumes
    i = int(round(60 / 1.0))
    volume = float(np.interp(lip + head_m, levels[i], volumes[i]))
    particles = int(volume / liquid.particle_volume_m3) + 1
    reservoir = Reservoir(
        PAPER_CUP, 0.0, particles, liquid.particle_volume_m3, liquid.density_kg_m3,
        liquid.viscosity_pa_s, liquid.discharge_coefficient, 0.054, liquid.particle_radius_m,
        9.81, np.random.default_rng(0),
    )  # fmt: skip
    reservoir.pending_m3 = particles * liquid.particle_volume_m3 - volume
    c, s = math.cos(theta), math.sin(theta)
    rotation = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])  # cup x tilts down
    released: list[np.ndarray] = []
    reservoir.step(
        rotation, np.zeros(3), np.zeros(6), 1e-6, lambda p, v: released.append(p) or True
    )
    assert reservoir.state.head_m == pytest.approx(head_m, abs=2e-4)
    return reservoir.flow_m3_s


def test_water_follows_the_weir_and_batter_the_film_law():
    """Over a circular lip the wetted width grows as sqrt(h): flow ~ h^2 for the weir
    (q ~ h^1.5 per width), ~ h^3.5 for a viscous film (q ~ h^3); the batter flows slower."""
    for name, exponent in (("water", 2.0), ("batter", 3.5)):
        small, double = _flow(name, 0.001), _flow(name, 0.002)
        assert math.log2(double / small) == pytest.approx(exponent, abs=0.25), name
    assert _flow("batter", 0.005) < 0.5 * _flow("water", 0.005)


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
