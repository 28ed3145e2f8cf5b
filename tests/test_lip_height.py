"""The pour's height over the glass (``cbmc.learners.lip_height``): the lip just over the
rim, the wall clear of it, checked against a dense walk along the container's outer wall;
streamed by the skills that pour low; and, in the plant, a bottle that spills less so."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cbmc.learners.constant_velocity import ConstantVelocityPour
from cbmc.learners.lip_height import GLASS_RIM_RADIUS_M, LipHeight
from cbmc.learners.tilt_stream import TiltStream, stream_rows
from cbmc.robots.containers import GLASS, Container, container


def _wall(height: LipHeight, axis: list[float], bottom_u: float, bottom_z: float) -> np.ndarray:
    """(u, z) of the outer wall's lower side at 2000 points per segment."""
    s, c = math.hypot(axis[0], axis[1]), axis[2]
    pts = []
    for (t0, r0), (t1, r1) in zip(height.silhouette, height.silhouette[1:], strict=False):
        for f in np.linspace(0.0, 1.0, 2000):
            t, r = t0 + f * (t1 - t0), r0 + f * (r1 - r0)
            pts.append((bottom_u + t * s + r * c, bottom_z + t * c - r * s))
    return np.array(pts)


def _bottle() -> LipHeight:
    b = container("narrow-neck-bottle")
    return LipHeight.of(
        b.height_m, b.lip_radius_m, 2.0 / b.diameter_m, b.outer_radius_m, b.shoulder_m
    )


def test_the_rim_is_the_glass_s_and_a_cup_on_its_side_pours_its_lip_just_over_it():
    assert GLASS_RIM_RADIUS_M == pytest.approx(GLASS.outer_radius_m)
    cup = container("paper002-cup")
    height = LipHeight.of(
        cup.height_m, cup.lip_radius_m, 2.0 / cup.diameter_m, cup.outer_radius_m, cup.shoulder_m
    )
    # lying on its side: the lip (the rim's lowest point) r under the axis
    z = height.needed_m([1.0, 0.0, 0.0], -0.025 - cup.height_m)
    assert z - cup.lip_radius_m == pytest.approx(height.lip_above_m)


@pytest.mark.parametrize("tilt_deg", [15.0, 35.0, 60.0, 90.0, 120.0])
def test_the_height_is_the_lowest_that_keeps_lip_wall_and_floor_clear(tilt_deg):
    height, b = _bottle(), container("narrow-neck-bottle")
    a = math.radians(tilt_deg)
    axis = [math.sin(a), 0.0, math.cos(a)]
    bottom_u = -(0.025 + b.lip_radius_m * axis[2]) - b.height_m * axis[0]
    z = height.needed_m(axis, bottom_u)

    def margins(bottom_z: float) -> tuple[float, float, float]:
        wall = _wall(height, axis, bottom_u, bottom_z)
        over = wall[np.abs(wall[:, 0]) <= height.rim_m]
        lip = bottom_z + b.height_m * axis[2] - b.lip_radius_m * axis[0]
        low = over[:, 1].min() if len(over) else math.inf
        return (
            lip - height.lip_above_m,
            low - height.clearance_m,
            wall[:, 1].min() - height.floor_m,
        )

    assert min(margins(z)) >= -1e-6  # all three kept
    assert min(margins(z - 0.001)) < 0.0  # and none lower: one of them binds


def test_it_lowers_no_faster_than_its_descent_and_rises_at_once():
    height = _bottle()
    axis = [math.sin(1.0), 0.0, math.cos(1.0)]
    bottom_u = -0.025 - 0.2 * axis[0]
    low = height.needed_m(axis, bottom_u)
    assert low < height.start_m - 0.05
    steps = [height.step(axis, bottom_u, 1.0 / 60.0) for _ in range(120)]
    assert steps[0] == pytest.approx(height.start_m - height.descent_m_s / 60.0)
    assert np.all(np.diff(steps) >= -height.descent_m_s / 60.0 - 1e-12)
    assert steps[-1] == pytest.approx(max(low, height.start_m - 2.0 * height.descent_m_s))
    upright, over_glass = [0.0, 0.0, 1.0], -0.025 - 0.012  # upright, its bottom over the glass
    assert height.needed_m(upright, over_glass) > steps[-1] + 0.01
    assert height.step(upright, over_glass, 1.0 / 60.0) == pytest.approx(
        height.needed_m(upright, over_glass)
    )
    height.reset()
    assert height.last_m == height.start_m


def test_the_compiled_geometry_computes_what_its_python_does():
    """numba compiles ``stream_kernels`` (a default install), and the compiled kernels give
    the numbers of the Python they are compiled from, on a bottle at any tilt and lean."""
    from cbmc.learners import stream_kernels as kernels

    assert all(hasattr(f, "py_func") for f in (kernels.lip_needed, kernels.stream_bounds))
    height, rng = _bottle(), np.random.default_rng(3)
    stream = np.array([height.height_m, height.lip_radius_m, 0.002, 0.01, 0.2, 0.17, 0.0])
    for _ in range(200):
        tilt, lean = rng.uniform(0.0, 2.5), rng.normal(0.0, 0.4)
        axis = (math.sin(tilt) * math.cos(lean), math.sin(tilt) * math.sin(lean), math.cos(tilt))
        bottom_u, s = rng.uniform(-0.3, 0.05), math.hypot(axis[0], axis[1])
        args = (height.numbers, s, axis[2], bottom_u)
        assert kernels.lip_needed(*args) == pytest.approx(
            kernels.lip_needed.py_func(*args), abs=1e-15
        )
        outs = [np.zeros(kernels.STREAM_OUT) for _ in range(2)]
        lips = [height.numbers.copy(), height.numbers.copy()]
        for f, out, lip in zip(
            (kernels.stream_bounds, kernels.stream_bounds.py_func), outs, lips, strict=True
        ):
            f(out, stream, lip, *axis, tilt, -0.3, 2.0, 0.001)
        np.testing.assert_allclose(outs[0], outs[1], rtol=0.0, atol=1e-15)
        np.testing.assert_allclose(lips[0], lips[1], rtol=0.0, atol=1e-15)
        assert outs[0][8] > -0.2  # the height row was written


def test_bad_shapes_are_refused():
    with pytest.raises(ValueError, match="two or more"):
        LipHeight([(0.0, 0.04)], 0.1, 0.04)
    with pytest.raises(ValueError, match="t rising"):
        LipHeight([(0.1, 0.04), (0.0, 0.04)], 0.1, 0.04)
    with pytest.raises(ValueError, match="must be > 0"):
        LipHeight([(0.0, 0.04), (0.1, 0.0)], 0.1, 0.04)
    with pytest.raises(ValueError, match="descent_m_s"):
        LipHeight([(0.0, 0.04), (0.1, 0.04)], 0.1, 0.04, descent_m_s=0.0)


def _told(b: Container) -> dict[str, float]:
    """The context a skill is told for 300 ml of water in ``b``, 100 ml wanted."""
    return {
        "cup_height_m": b.height_m,
        "lip_radius_m": b.lip_radius_m,
        "kappa_1_m": 2.0 / b.diameter_m,
        "volume_ml": 300.0,
        "v_desired_ml": 100.0,
        "density_kg_m3": 1000.0,
    }


def test_the_height_row_is_streamed_only_by_a_skill_that_pours_low_and_knows_the_shape():
    rows = stream_rows()
    assert rows[4] == "cup-bottom-above-glass"
    streamed = {f"p/{row}": "tilt" for row in rows}
    bare = TiltStream(0.1, 0.04)
    bare.begin("p", streamed, "tilt")
    assert "p/cup-bottom-above-glass" not in bare.values()  # the frame's height holds
    b = container("narrow-neck-bottle")
    told = _told(b)
    for skill, shape, expected in (
        (ConstantVelocityPour(), True, True),
        (ConstantVelocityPour(pour_low=False), True, False),
        (ConstantVelocityPour(), False, False),
    ):
        extra = {"outer_radius_m": b.outer_radius_m, "shoulder_m": b.shoulder_m}
        skill.reset({**told, **(extra if shape else {})})
        skill.begin_phase("p", streamed)
        values = skill._stream.values()
        assert ("p/cup-bottom-above-glass" in values) is expected
    with pytest.raises(ValueError, match="must both be > 0"):
        ConstantVelocityPour().reset({**told, "outer_radius_m": 0.04})


def test_paper_000s_skills_aim_the_lip_1_cm_short_of_the_glass_unless_told():
    from cbmc.learners.lstm_skill import PouringLSTM

    b = container("similar-cup")
    told = _told(b)
    streamed = {f"p/{row}": "tilt" for row in stream_rows()}
    tilt = math.radians(60.0)
    for skill, short_m in (
        (ConstantVelocityPour(), 0.01),
        (ConstantVelocityPour(lip_short_m=0.025), 0.025),
    ):
        skill.reset(told)
        skill.begin_phase("p", streamed)
        skill._stream.observe_axis([math.sin(tilt), 0.0, math.cos(tilt)])
        bx = skill._stream.values()["p/cup-bottom-behind-glass"][0]
        lip_x = bx + b.height_m * math.sin(tilt) + b.lip_radius_m * math.cos(tilt)
        assert lip_x == pytest.approx(-short_m, abs=0.0021)  # within the row's tolerance
    assert (PouringLSTM().lip_short_m, PouringLSTM().pour_low) == (0.01, True)
    assert PouringLSTM(lip_short_m=0.02, pour_low=False).lip_short_m == 0.02
