"""The fused cycle (``FusedRows`` + ``cycle_kernels``) against the per-row NumPy path: the same
task values, QP and command on random states, and the phases it must leave to the per-row
path."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_rotation

from cbmc import (
    AxisComponent,
    ControllerStatus,
    Observation,
    PhaseController,
    PointFeature,
    Pose,
    PouringTasks,
    RelativePosition,
    TaskConstraint,
    VelocityLimits,
)
from cbmc.cycle_kernels import compiled
from cbmc.robots import FloatingObject, configuration_from_pose
from cbmc.robots.containers import container

CUP_H = container("paper002-cup").height_m  # paper 002's cup [m]


def random_constraints(rng: np.random.Generator, cup_height: float = CUP_H) -> list:
    """Rows of every fusable kind: world components of e1, e2, e3 (eqs. 12-16), a point on
    the maker off its origin (its rotation matters), a point fixed in the world, a whole
    3-vector task, random gains and one-sided bounds."""
    tasks = PouringTasks.build("cup", "maker", cup_height)
    lip = PointFeature("cup", tuple(rng.uniform(-0.05, 0.05, 3)))
    rim = PointFeature("maker", tuple(rng.uniform(-0.1, 0.1, 3)))
    anchor = PointFeature("world", tuple(rng.uniform(-0.5, 0.5, 3)))
    rows = [
        *tasks.components("e1"),
        *tasks.components("e2"),
        *tasks.components("e3"),
        AxisComponent(RelativePosition(lip, rim), tuple(rng.normal(size=3))),
        AxisComponent(RelativePosition(anchor, lip), "z"),
        RelativePosition(lip, rim),
    ]
    constraints = []
    for i, task in enumerate(rows):
        centre = rng.uniform(-0.3, 0.3, task.dim)
        half = rng.uniform(0.0, 0.05, task.dim)
        lower, upper = centre - half, centre + half
        if i % 4 == 1:
            lower = np.full(task.dim, -np.inf)
        constraints.append(
            TaskConstraint(
                task,
                lower,
                upper,
                weight=float(rng.uniform(0.5, 2.0)),
                gain=float(rng.uniform(0.5, 5.0)),
            )
        )
    return constraints


def twin_controllers(model, constraints, limits, solver):
    fused = PhaseController(model, constraints, limits, solver=solver)
    per_row = PhaseController(model, constraints, limits, solver=solver, fused=False)
    assert fused.fused_rows is not None and per_row.fused_rows is None
    return fused, per_row


def assert_same_cycle(fused, per_row, observation, command_atol):
    """The same task values, A and bounds (to rounding: ~1 ulp of each number) and the same
    command to ``command_atol`` [rad/s]: the solver sees data equal to rounding, and an
    exact solver's answer moves with it by at most its condition number (~1e3 here, mu =
    1e-3 against weights ~1) times that."""
    c_fused, status_fused = fused.compute(observation)
    c_row, status_row = per_row.compute(observation)
    assert status_fused is status_row is ControllerStatus.OK, (fused.message, per_row.message)
    np.testing.assert_allclose(fused.task_values, per_row.task_values, rtol=0, atol=1e-15)
    np.testing.assert_allclose(fused.qp.A, per_row.qp.A, rtol=0, atol=1e-15)
    np.testing.assert_allclose(fused.qp.bounds, per_row.qp.bounds, rtol=1e-15, atol=1e-14)
    if command_atol is not None:
        np.testing.assert_allclose(c_fused, c_row, rtol=0, atol=command_atol)
    return c_fused


def random_maker(rng: np.random.Generator) -> Pose:
    return Pose(random_rotation(rng), rng.uniform(-0.5, 0.5, 3))


def test_fused_and_per_row_paths_give_the_same_command_in_the_pouring_workspace(panda):
    """Phase 1 of the pour (e1, e3 with gain 3/s, the cup's velocity limits), 400 random
    states around the pouring pose and random maker positions: the same command to 1e-12."""
    rng = np.random.default_rng(20)
    tasks = PouringTasks.build("cup", "maker", CUP_H)
    rows = tasks.components("e1") + tasks.components("e3")
    lower = [-0.01, -0.01, 0.20, -0.005, -0.005, 0.105]
    upper = [0.01, 0.01, 0.22, 0.005, 0.005, 0.108]
    constraints = [
        TaskConstraint(task, lo, hi, gain=3.0)
        for task, lo, hi in zip(rows, lower, upper, strict=True)
    ]
    limits = VelocityLimits("cup", (-0.3, 0.3), (-1.0, 1.0))
    fused, per_row = twin_controllers(panda, constraints, limits, "daqp")
    start = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8])
    largest = 0.0
    for _ in range(400):
        q = start + rng.normal(0.0, 0.1, 7)
        maker = Pose(np.eye(3), np.array([0.5, 0.1, 0.25]) + rng.normal(0.0, 0.03, 3))
        c_dot = assert_same_cycle(fused, per_row, Observation(q, {"maker": maker}), 1e-12)
        largest = max(largest, float(np.max(np.abs(c_dot))))
    assert largest > 1.0  # commands large enough for the 1e-12 to mean something


@pytest.mark.parametrize("solver", ["daqp", "osqp"])
def test_fused_and_per_row_paths_build_the_same_qp_anywhere(panda, solver):
    """Rows of every fusable kind, random joint states anywhere (some at a joint limit,
    where the box is cut), random maker poses and velocity limits that bind: the same QP to
    rounding; DAQP's commands agree to 1e-10 even in these saturated states (OSQP stops at
    its tolerance, so its commands are compared only through its data)."""
    rng = np.random.default_rng(21)
    lo, hi = panda.position_limits
    limits = VelocityLimits("cup", (-0.2, 0.3), ([-0.5, -1.0, -np.inf], [1.0, 0.4, np.inf]))
    fused, per_row = twin_controllers(panda, random_constraints(rng), limits, solver)
    for cycle in range(300):
        q = rng.uniform(lo, hi)
        if cycle % 5 == 0:
            j = rng.integers(7)
            q[j] = lo[j] if rng.random() < 0.5 else hi[j]
        observation = Observation(q, {"maker": random_maker(rng)})
        assert_same_cycle(fused, per_row, observation, 1e-10 if solver == "daqp" else None)


def test_fused_and_per_row_paths_agree_on_a_floating_cup_with_limits_on_another_frame():
    """A floating object (no position limits) whose velocity limits hold on a handle frame,
    not on the frame the points move with."""
    rng = np.random.default_rng(22)
    cup = FloatingObject({"cup": (0.0, 0.0, 0.0), "handle": (0.06, 0.0, 0.05)})
    limits = VelocityLimits("handle", (-0.1, 0.1), (-0.5, 0.5))
    fused, per_row = twin_controllers(cup, random_constraints(rng), limits, "daqp")
    for _ in range(200):
        q = configuration_from_pose(random_rotation(rng), rng.uniform(-0.5, 0.5, 3))
        observation = Observation(q, {"maker": random_maker(rng)})
        c_dot = assert_same_cycle(fused, per_row, observation, 1e-10)
        twist = cup.frame_jacobian("handle") @ c_dot
        assert np.all(np.abs(twist[:3]) <= 0.1 + 1e-12)
        assert np.all(np.abs(twist[3:]) <= 0.5 + 1e-12)


def test_rows_in_a_turning_axis_or_on_two_moving_frames_keep_the_per_row_path():
    cup = FloatingObject({"cup": (0.0, 0.0, 0.0), "handle": (0.06, 0.0, 0.05)})
    top = PointFeature("cup", (0.0, 0.0, 0.1))
    maker = PointFeature("maker")
    turning = AxisComponent(RelativePosition(top, maker), "x", axis_frame="maker")
    two_frames = AxisComponent(RelativePosition(top, PointFeature("handle")), "z")
    for task in (turning, two_frames):
        controller = PhaseController(cup, [TaskConstraint(task, -0.1, 0.1)])
        assert controller.fused_rows is None
    fused = PhaseController(
        cup, [TaskConstraint(AxisComponent(RelativePosition(top, maker), "x"), -0.1, 0.1)]
    )
    assert fused.fused_rows is not None and fused.fused_rows.frame == "cup"


def test_fused_path_refuses_bad_observed_poses_and_recovers():
    rng = np.random.default_rng(23)
    cup = FloatingObject({"cup": (0.0, 0.0, 0.0)})
    controller = PhaseController(cup, random_constraints(rng))
    assert controller.fused_rows is not None
    q = configuration_from_pose(np.eye(3), [0.1, 0.2, 0.3])
    good = Pose(np.eye(3), np.array([0.5, 0.0, 0.1]))
    for bad, message in (
        (Pose(np.eye(3), np.array([0.5, np.nan, 0.1])), "pose of frame 'maker' contains NaN"),
        (Pose(np.eye(3)[:2], np.zeros(3)), "3x3"),
    ):
        c_dot, status = controller.compute(Observation(q, {"maker": bad}))
        assert status is ControllerStatus.INVALID_OBSERVATION and not np.any(c_dot)
        assert message in controller.message
        c_dot, status = controller.compute(Observation(q, {"maker": good}))
        assert status is ControllerStatus.OK and np.any(c_dot)


def test_the_kernels_are_compiled():
    """numba is a dependency: a default install runs the compiled kernels."""
    assert compiled()
