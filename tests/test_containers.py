"""The container registry: geometry from the inner wall, the groups of paper 000's
evaluation, the listing."""

from __future__ import annotations

import math

import pytest

from cbmc.cli import main
from cbmc.robots.containers import CONTAINERS, Container, container
from cbmc.robots.scene import CupGeometry


def test_capacity_is_the_volume_of_the_wall_it_is_built_from():
    cup = container("paper002-cup")
    assert cup.capacity_m3 == pytest.approx(math.pi * 0.05**2 * 0.104, rel=1e-12)
    # paper 002's cup is the scene's cup, slice for slice
    assert cup.profile() == CupGeometry().profile()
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
