"""The container registry: geometry from the inner wall, the groups of paper 000's
evaluation, the listing."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from cbmc.cli import main
from cbmc.robots import load_arm
from cbmc.robots.containers import CONTAINERS, WALL_BOXES, Container, container
from cbmc.robots.level_surface import RevolutionProfile
from cbmc.robots.liquid import LIQUIDS
from cbmc.robots.reservoir import Reservoir
from cbmc.robots.scene import SceneConfig, attach_cup, build_scene, particles_for


def test_capacity_is_the_volume_of_the_wall_it_is_built_from():
    cup = container("paper002-cup")
    assert cup.capacity_m3 == pytest.approx(math.pi * 0.05**2 * 0.104, rel=1e-12)
    # paper 002's cup is the cylinder of radius 5 cm above the 4 mm floor, slice for slice
    assert cup.profile() == RevolutionProfile.cylinder(0.05, 0.104)
    # a frustum: pi h / 3 (r1^2 + r1 r2 + r2^2), to the slicing's error
    tapered = container("tapered-cup")
    (_, r1), (h, r2) = tapered.wall
    frustum = math.pi * h / 3.0 * (r1 * r1 + r1 * r2 + r2 * r2)
    assert tapered.capacity_m3 == pytest.approx(frustum, rel=1e-5)
    # a bottle: body + shoulder (a frustum) + neck
    bottle = container("wine-bottle")
    (_, rb), (zb, _), (zs, rn), (zt, _) = bottle.wall
    shoulder = math.pi * (zs - zb) / 3.0 * (rb * rb + rb * rn + rn * rn)
    expected = math.pi * rb * rb * zb + shoulder + math.pi * rn * rn * (zt - zs)
    assert bottle.capacity_m3 == pytest.approx(expected, rel=1e-4)


def test_the_groups_follow_paper_000s_evaluation():
    groups = {
        g: [c for c in CONTAINERS.values() if c.group == g]
        for g in ("training", "similar", "novel")
    }
    assert len(groups["training"]) >= 9 and len(groups["similar"]) >= 5
    assert len(groups["novel"]) >= 3
    heights = [c.height_m for c in groups["training"]]
    diameters = [c.diameter_m for c in groups["training"]]
    assert min(heights) >= 0.06 - 1e-9 and max(heights) <= 0.15 + 1e-9
    assert min(diameters) >= 0.05 - 1e-9 and max(diameters) <= 0.10 + 1e-9
    inside = (min(heights), max(heights)), (min(diameters), max(diameters))
    for c in groups["similar"]:
        assert inside[0][0] <= c.height_m <= inside[0][1], c.name
        assert inside[1][0] <= c.diameter_m <= inside[1][1], c.name
    for c in groups["novel"]:  # far outside: in height or in diameter
        assert c.height_m > 1.3 * inside[0][1] or c.diameter_m > 1.2 * inside[1][1], c.name
    assert any(c.opening_m < 0.3 * c.diameter_m for c in groups["novel"])  # a narrow neck


def test_bad_walls_are_refused_naming_the_container():
    with pytest.raises(ValueError, match="container 'x': wall heights must start at 0"):
        Container("x", "training", ((0.01, 0.03), (0.1, 0.03)))
    with pytest.raises(ValueError, match="container 'x': wall radii"):
        Container("x", "training", ((0.0, 0.03), (0.1, -0.01)))
    with pytest.raises(ValueError, match="group 'test'"):
        Container("x", "test", ((0.0, 0.03), (0.1, 0.03)))
    with pytest.raises(ValueError, match="unknown container 'jug'; containers: paper002-cup"):
        container("jug")


def test_cbmc_containers_lists_every_container_name_first(capsys):
    assert main(["containers"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[0].split()[:5] == ["name", "height_cm", "diameter_cm", "capacity_ml", "opening_cm"]
    assert [line.split()[0] for line in lines[1:]] == list(CONTAINERS)
    cup = lines[1].split()
    assert cup[0] == "paper002-cup" and float(cup[1]) == 10.8 and float(cup[3]) == 816.8


def _tipped_out(cup: Container, liquid_name: str = "water") -> int:
    """Particles a full ``cup`` releases tipped upside down (over 1 s, then held)."""
    liquid = LIQUIDS[liquid_name]
    n = particles_for(cup, liquid, 1.0)
    reservoir = Reservoir(
        cup.profile(), cup.floor_m, n, liquid.particle_volume_m3, liquid.density_kg_m3,
        liquid.viscosity_pa_s, liquid.discharge_coefficient, cup.lip_reach_m,
        liquid.particle_radius_m, 9.81, np.random.default_rng(0),
    )  # fmt: skip
    released, dt = 0, 0.001
    for step in range(200_000):
        angle = min(math.pi, math.pi * step * dt)
        c, s = math.cos(angle), math.sin(angle)
        rotation = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
        released += len(reservoir.step(rotation, np.zeros(3), np.zeros(6), dt, lambda p, v: True))
        if reservoir.in_cup == 0:
            break
    return released


@pytest.mark.parametrize("name", list(CONTAINERS))
def test_a_full_container_holds_its_capacity_and_pours_it_all_out(name):
    cup = container(name)
    # the capacity from the geometry, integrated independently of the profile's slices
    z = np.linspace(0.0, cup.inner_height_m, 20_001)
    exact = float(np.trapezoid(math.pi * cup.radius_at(z) ** 2, z))
    assert cup.capacity_m3 == pytest.approx(exact, rel=1e-3)
    # the liquid of a full container, as particles, and all of it leaving it tipped over
    particle_m3 = LIQUIDS["water"].particle_volume_m3
    full = SceneConfig(kind="glass", container=name, fill=1.0)
    assert full.particles * particle_m3 == pytest.approx(exact, rel=0.03)
    assert _tipped_out(cup) * particle_m3 == pytest.approx(exact, rel=0.03)


@pytest.mark.parametrize("name", ["paper002-cup", "tapered-cup", "bubble-cup", "wine-bottle"])
def test_the_scene_builds_the_walls_on_the_profile_and_the_hand_outside_them(name):
    cup = container(name)
    arm = attach_cup(load_arm("panda"), cup)
    scene = build_scene(SceneConfig(kind="glass", container=name, fill=0.2), arm=arm)
    model, data = scene.model, mujoco.MjData(scene.model)
    mujoco.mj_kinematics(model, data)
    body = model.body("cup").id
    walls = [
        g
        for g in range(model.ngeom)
        if model.geom_bodyid[g] == body and "wall" in model.geom(g).name
    ]
    assert len(walls) == WALL_BOXES * (len(cup.wall) - 1)
    for g in walls:  # the centre of each box's inner face lies on the inner wall
        rotation = np.zeros(9)
        mujoco.mju_quat2Mat(rotation, model.geom_quat[g])
        inward = -rotation.reshape(3, 3)[:, 0]  # box x points outwards
        face = model.geom_pos[g] + inward * model.geom_size[g][0]
        radius = math.hypot(face[0], face[1])
        expected = float(cup.radius_at(face[2] - cup.floor_m))
        assert radius == pytest.approx(expected, abs=3e-4), model.geom(g).name
    # the top of the lip band is the lip
    top = max(model.geom_pos[g][2] + model.geom_size[g][2] for g in walls)
    assert top == pytest.approx(cup.height_m, abs=2e-3)
    # the TCP touches the outer wall at the grasp height: no wall inside the hand
    arm.update(scene.q0)
    rotation, origin = arm.frame_pose("cup")
    tcp = arm.frame_pose("tool")[1]
    local = rotation.T @ (tcp - origin)
    height, distance = cup.grasp_offset_m
    assert local[2] == pytest.approx(height, abs=1e-9)
    assert math.hypot(local[0], local[1]) == pytest.approx(distance, abs=1e-9)
    assert distance >= float(cup.radius_at(height - cup.floor_m)) + cup.wall_m - 1e-12
    if name != "paper002-cup":  # an arm that holds another container's frame is refused
        with pytest.raises(ValueError, match=f"not where the scene holds '{name}'"):
            build_scene(
                SceneConfig(kind="glass", container=name), arm=attach_cup(load_arm("panda"))
            )
