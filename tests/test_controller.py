"""Closed-loop behaviour of PhaseController on kinematic integration (no MuJoCo)."""

from __future__ import annotations

import logging

import numpy as np
import pytest
from conftest import random_configuration, random_rotation

from cbmc import (
    ConfigurationError,
    ControllerStatus,
    Observation,
    PhaseController,
    Pose,
    PouringTasks,
    SolverUnavailableError,
    TaskConstraint,
    VelocityLimits,
)
from cbmc.controller import ANGULAR_ROWS as ANGULAR
from cbmc.controller import LINEAR_ROWS as LINEAR
from cbmc.robots import FloatingObject, configuration_from_pose
from cbmc.robots.containers import container

NATIVE = ["osqp", "daqp", "proxqp"]
H = container("paper002-cup").height_m  # paper 002's cup [m]
MAKER = Pose(np.eye(3), np.array([0.5, 0.0, 0.1]))


def pouring_constraints(e1_target, e3_target, e1_half=0.02, e3_half=0.01, tasks=None):
    tasks = tasks or PouringTasks.build("cup", "maker", H)
    rows = tasks.components("e1") + tasks.components("e3")
    centres = np.concatenate([e1_target, e3_target])
    halves = [e1_half] * 3 + [e3_half] * 3
    return [
        TaskConstraint(task, c - h, c + h, name=f"row{i}")
        for i, (task, c, h) in enumerate(zip(rows, centres, halves, strict=True))
    ]


def run(controller, model, q, steps, dt, frames=None):
    frames = {"maker": MAKER} if frames is None else frames
    for _ in range(steps):
        c_dot, status = controller.compute(Observation(q, frames))
        assert status is ControllerStatus.OK, controller.message
        q = model.integrate(q, c_dot, dt)
    controller.compute(Observation(q, frames))
    return q


def assert_inside(controller, tol):
    e = controller.task_values
    lower = np.concatenate([c.lower_array for c in controller.constraints])
    upper = np.concatenate([c.upper_array for c in controller.constraints])
    assert np.all(e >= lower - tol) and np.all(e <= upper + tol), (e, lower, upper)


@pytest.mark.parametrize("solver", NATIVE)
def test_floating_cup_reaches_bounds_from_random_starts(solver):
    rng = np.random.default_rng(1)
    dt = 0.005
    for _ in range(6):
        cup = FloatingObject({"cup": (0, 0, 0)})
        q = random_configuration(cup, rng)
        e1_target = rng.uniform([-0.1, -0.1, 0.1], [0.1, 0.1, 0.3])
        e3_target = random_rotation(rng) @ [0, 0, H]
        controller = PhaseController(
            cup,
            pouring_constraints(e1_target, e3_target),
            VelocityLimits("cup", (-0.5, 0.5), (-2.0, 2.0)),
            solver=solver,
            dt=dt,
        )
        run(controller, cup, q, steps=2000, dt=dt)  # 10 s at the paper's gain of 1/s
        assert_inside(controller, tol=1e-4)


@pytest.mark.parametrize("solver", NATIVE)
def test_panda_reaches_bounds_from_perturbed_starts(panda, solver):
    """Targets are poses the Panda can reach (forward kinematics of a random q*); starts are
    q* perturbed by up to 0.3 rad per joint."""
    rng = np.random.default_rng(2)
    dt = 0.002
    for _ in range(3):
        lo, hi = panda.position_limits
        q_target = rng.uniform(lo + 0.4, hi - 0.4)
        panda.update(q_target)
        rotation, position = panda.frame_pose("cup")
        controller = PhaseController(
            panda,
            pouring_constraints(position - MAKER.translation, rotation @ [0, 0, H], 0.01, 0.005),
            VelocityLimits("cup", (-0.5, 0.5), (-1.5, 1.5)),
            solver=solver,
            dt=dt,
        )
        q = np.clip(q_target + rng.uniform(-0.3, 0.3, 7), lo, hi)
        run(controller, panda, q, steps=5000, dt=dt)
        assert_inside(controller, tol=2e-4)


@pytest.mark.parametrize("solver", NATIVE)
def test_heavier_constraint_wins_a_contradiction(solver):
    """Two constraints ask for e1.z = 0.3 (w_t = 10) and e1.z = 0.1 (w_t = 1). At rest the
    QP's optimality gives z = ((w1 + mu) g1 + (w2 + mu) g2) / (w1 + w2 + 2 mu)."""
    cup = FloatingObject({"cup": (0, 0, 0)})
    z_rows = PouringTasks.build("cup", "maker", H).components("e1")[2]
    mu, w1, w2 = 0.001, 10.0, 1.0
    controller = PhaseController(
        cup,
        [TaskConstraint(z_rows, 0.3, 0.3, weight=w1), TaskConstraint(z_rows, 0.1, 0.1, weight=w2)],
        solver=solver,
        mu=mu,
    )
    q = configuration_from_pose(np.eye(3), MAKER.translation + [0.0, 0.0, 0.0])
    run(controller, cup, q, steps=400, dt=0.02)
    z = controller.task_values[0]
    expected = ((w1 + mu) * 0.3 + (w2 + mu) * 0.1) / (w1 + w2 + 2 * mu)
    assert z == pytest.approx(expected, abs=1e-4)
    assert abs(z - 0.3) < abs(z - 0.1)


TIGHT_OSQP = {"eps_abs": 1e-10, "eps_rel": 1e-10, "max_iter": 200_000}


@pytest.mark.parametrize(
    "solver, options, rtol",
    [
        ("daqp", {}, 1e-8),
        ("qpsolvers:daqp", {}, 1e-8),
        ("osqp", {}, 1e-2),  # ADMM at its default tolerances: about 0.5 % here
        ("osqp", TIGHT_OSQP, 1e-5),
        ("proxqp", {}, 1e-2),
        ("proxqp", {"eps_abs": 1e-11}, 1e-5),
    ],
)
def test_redundant_arm_gets_the_minimum_cost_command(panda, solver, options, rtol):
    """7 joints, 3 equality-like rows: argmin mu|c|^2 + (w + mu)|eps|^2, J c + eps = b has the
    closed form c = J^T (J J^T + mu / (w + mu) I)^-1 b (box inactive)."""
    rng = np.random.default_rng(4)
    e1 = PouringTasks.build("cup", "maker", H).e1
    for _ in range(5):
        q = random_configuration(panda, rng)
        panda.update(q)
        _, position = panda.frame_pose("cup")
        goal = position - MAKER.translation + rng.uniform(-0.002, 0.002, 3)
        weight = float(rng.uniform(0.5, 5.0))
        controller = PhaseController(
            panda,
            [TaskConstraint(e1, goal, goal, weight=weight)],
            solver=solver,
            fallback=None,
            solver_options=options,
        )
        c_dot, status = controller.compute(Observation(q, {"maker": MAKER}))
        assert status is ControllerStatus.OK
        jac = controller.qp.J
        b = goal - controller.task_values
        w = weight + controller.mu
        expected = jac.T @ np.linalg.solve(jac @ jac.T + controller.mu / w * np.eye(3), b)
        v_lo, v_hi = panda.velocity_limits
        assert np.all(np.abs(expected) < 0.5 * v_hi)  # the box is inactive: closed form holds
        scale = np.abs(expected).max()
        np.testing.assert_allclose(c_dot, expected, atol=rtol * scale)


@pytest.mark.parametrize("solver", NATIVE)
def test_satisfied_constraints_cost_nothing(cup, solver):
    """Inside every bound the minimum-cost command is standing still."""
    q = configuration_from_pose(np.eye(3), MAKER.translation + [0.0, 0.0, 0.2])
    controller = PhaseController(cup, pouring_constraints([0, 0, 0.2], [0, 0, H]), solver=solver)
    c_dot, status = controller.compute(Observation(q, {"maker": MAKER}))
    assert status is ControllerStatus.OK
    np.testing.assert_allclose(c_dot, 0.0, atol=1e-6)


@pytest.mark.parametrize("solver", NATIVE)
def test_hard_limits_hold_over_10000_random_cycles(panda, solver):
    """Random targets far outside the workspace push the arm into its limits: the joint
    velocity limits, the cup's Cartesian limits and the joint position limits must hold in
    every cycle (joint limits checked on the integrated q)."""
    rng = np.random.default_rng(5)
    dt = 0.001
    lo, hi = panda.position_limits
    v_lo, v_hi = panda.velocity_limits
    tasks = PouringTasks.build("cup", "maker", H)
    q = rng.uniform(lo, hi)
    controller = None
    worst_box = worst_cartesian = worst_joint = 0.0
    for cycle in range(10_000):
        if cycle % 500 == 0:
            limits = VelocityLimits(
                "cup",
                (-rng.uniform(0.05, 1.0), rng.uniform(0.05, 1.0)),
                (-rng.uniform(0.1, 3.0), rng.uniform(0.1, 3.0)),
            )
            target = rng.uniform(-2.0, 2.0, 3)
            controller = PhaseController(
                panda,
                pouring_constraints(target, rng.normal(size=3), 0.01, 0.01, tasks),
                limits,
                solver=solver,
                dt=dt,
            )
        if cycle % 97 == 0:  # now and then, start a cycle right at (or on) a joint limit
            j = rng.integers(7)
            q[j] = lo[j] if rng.random() < 0.5 else hi[j]
        c_dot, status = controller.compute(Observation(q, {"maker": MAKER}))
        assert status is ControllerStatus.OK, controller.message
        worst_box = max(worst_box, float(np.max(np.abs(c_dot) - v_hi)))
        twist = panda.frame_jacobian("cup") @ c_dot
        worst_cartesian = max(
            worst_cartesian,
            float(np.max(twist - limits.upper_array)),
            float(np.max(limits.lower_array - twist)),
        )
        q = panda.integrate(q, c_dot, dt)
        worst_joint = max(worst_joint, float(np.max(lo - q)), float(np.max(q - hi)))
    assert worst_box <= 0.0
    assert worst_cartesian <= 1e-12
    assert worst_joint <= 1e-12


def test_velocity_limits_of_floating_object_hold(cup):
    rng = np.random.default_rng(6)
    limits = VelocityLimits("handle", (-0.2, 0.3), ([-1.0, -0.5, -0.1], [0.1, 0.5, 1.0]))
    for solver in NATIVE:
        controller = PhaseController(
            cup, pouring_constraints([1.0, -1.0, 2.0], [0.0, H, 0.0]), limits, solver=solver
        )
        q = random_configuration(cup, rng)
        for _ in range(500):
            c_dot, status = controller.compute(Observation(q, {"maker": MAKER}))
            assert status is ControllerStatus.OK
            twist = cup.frame_jacobian("handle") @ c_dot
            assert np.all(twist <= limits.upper_array + 1e-12)
            assert np.all(twist >= limits.lower_array - 1e-12)
            q = cup.integrate(q, c_dot, 0.01)


# -- never raise inside the loop ---------------------------------------------------------------
def make_cup_controller(solver="osqp", fallback=None, fallback_options=None, **options):
    cup = FloatingObject({"cup": (0, 0, 0)})
    controller = PhaseController(
        cup,
        pouring_constraints([0, 0, 0.2], [0, 0, H]),
        VelocityLimits("cup", (-0.5, 0.5), (-1, 1)),
        solver=solver,
        fallback=fallback,
        solver_options=options,
        fallback_options=fallback_options,
    )
    q = configuration_from_pose(random_rotation(np.random.default_rng(0)), [0.1, 0.2, 0.3])
    return controller, q


FORCED_OSQP_FAILURE = {"max_iter": 1, "eps_abs": 1e-12, "eps_rel": 1e-12, "check_termination": 1}


def test_forced_solver_failure_gives_zero_command_and_status(caplog):
    controller, q = make_cup_controller("osqp", **FORCED_OSQP_FAILURE)
    with caplog.at_level(logging.WARNING, logger="cbmc.controller"):
        for _ in range(3):
            c_dot, status = controller.compute(Observation(q, {"maker": MAKER}))
            assert status is ControllerStatus.SOLVER_FAILED
            assert np.all(c_dot == 0.0) and c_dot.shape == (6,)
    assert "MAX_ITER" in controller.message
    assert controller.status_counts[ControllerStatus.SOLVER_FAILED] == 3
    assert len([r for r in caplog.records if "solver failed" in r.getMessage()]) == 1


def test_fallback_solver_takes_over_a_failed_cycle(caplog):
    controller, q = make_cup_controller("osqp", fallback="daqp", **FORCED_OSQP_FAILURE)
    exact, _ = make_cup_controller("daqp")
    with caplog.at_level(logging.INFO, logger="cbmc.controller"):
        for _ in range(3):
            c_dot, status = controller.compute(Observation(q, {"maker": MAKER}))
            assert status is ControllerStatus.OK
    expected, _ = exact.compute(Observation(q, {"maker": MAKER}))
    np.testing.assert_allclose(c_dot, expected, atol=1e-9)
    assert np.any(c_dot != 0.0)
    assert controller.fallback_cycles == 3
    assert len([r for r in caplog.records if "fallback daqp" in r.getMessage()]) == 1


def test_failure_of_main_and_fallback_solver_is_reported(caplog):
    controller, q = make_cup_controller(
        "osqp",
        fallback="qpsolvers:osqp",
        fallback_options={"max_iter": 1, "eps_abs": 1e-12, "eps_rel": 1e-12},
        **FORCED_OSQP_FAILURE,
    )
    c_dot, status = controller.compute(Observation(q, {"maker": MAKER}))
    assert status is ControllerStatus.SOLVER_FAILED and not np.any(c_dot)
    assert "qpsolvers:osqp" in controller.message


def test_daqp_iteration_limit_is_a_solver_failure():
    controller, q = make_cup_controller("daqp", iter_limit=1)
    c_dot, status = controller.compute(Observation(q, {"maker": MAKER}))
    assert status is ControllerStatus.SOLVER_FAILED and not np.any(c_dot)


@pytest.mark.parametrize("solver", NATIVE)
@pytest.mark.parametrize(
    "corrupt, message",
    [
        (lambda q, f: (np.where(np.arange(7) == 2, np.nan, q), f), "NaN or inf"),
        (lambda q, f: (np.where(np.arange(7) == 0, np.inf, q), f), "NaN or inf"),
        (lambda q, f: (q[:6], f), "shape"),
        (lambda q, f: (q, {}), "lacks frame 'maker'"),
        (lambda q, f: (q, {"maker": Pose(np.full((3, 3), np.nan), np.zeros(3))}), "maker"),
        (lambda q, f: (q, {"maker": Pose(np.eye(3), np.array([0.0, np.inf, 0.0]))}), "maker"),
    ],
)
def test_bad_observation_gives_zero_command_and_status(solver, corrupt, message):
    controller, q = make_cup_controller(solver)
    good, status = controller.compute(Observation(q, {"maker": MAKER}))
    assert status is ControllerStatus.OK and np.any(good)
    bad_q, bad_frames = corrupt(q, {"maker": MAKER})
    c_dot, status = controller.compute(Observation(bad_q, bad_frames))
    assert status is ControllerStatus.INVALID_OBSERVATION
    assert c_dot.shape == (6,) and not np.any(c_dot)
    assert message in controller.message
    again, status = controller.compute(Observation(q, {"maker": MAKER}))
    assert status is ControllerStatus.OK  # the loop recovers with the next good observation
    np.testing.assert_allclose(again, good, atol=1e-4)


def test_zero_command_cannot_be_modified_by_caller():
    controller, q = make_cup_controller()
    c_dot, _ = controller.compute(Observation(np.full(7, np.nan), {"maker": MAKER}))
    with pytest.raises(ValueError):
        c_dot[0] = 1.0


# -- set-up errors are raised, clearly, at construction ------------------------------------------
def test_unknown_solver_lists_available_ones(cup):
    with pytest.raises(SolverUnavailableError, match=r"'gurobi'.*available here: osqp, daqp"):
        PhaseController(cup, pouring_constraints([0, 0, 0.2], [0, 0, H]), solver="gurobi")


def test_generic_qpsolvers_backend_is_reachable_by_name(cup):
    controller = PhaseController(
        cup, pouring_constraints([0, 0, 0.2], [0, 0, H]), solver="qpsolvers:proxqp"
    )
    assert controller.backend.name == "qpsolvers:proxqp"


@pytest.mark.parametrize(
    "build, message",
    [
        (lambda t: TaskConstraint(t.e1, [0, 0, 0.3], [0, 0, 0.2]), "lower bound 0.3 > upper"),
        (lambda t: TaskConstraint(t.e1, [0, np.nan, 0], 1.0), "NaN"),
        (lambda t: TaskConstraint(t.e1, [0, 0], 1.0), "3 numbers"),
        (lambda t: TaskConstraint(t.e1, 0, 1, weight=-1), "weight"),
        (lambda t: TaskConstraint(t.e1, 0, 1, gain=0), "gain"),
        (lambda t: VelocityLimits("cup", (0.1, 0.5)), "exclude zero"),
        (lambda t: VelocityLimits("cup", (-0.1, 0.5), (1.0, -1.0)), "lower bound 1 > upper"),
    ],
)
def test_bad_constraints_raise_configuration_error(build, message):
    with pytest.raises(ConfigurationError, match=message):
        build(PouringTasks.build("cup", "maker", H))


def test_bad_controller_setups_raise_configuration_error(cup):
    constraints = pouring_constraints([0, 0, 0.2], [0, 0, H])
    with pytest.raises(ConfigurationError, match="at least one"):
        PhaseController(cup, [])
    with pytest.raises(
        ConfigurationError, match="frame 'gripper'.*model frames: cup, handle, object"
    ):
        PhaseController(cup, constraints, VelocityLimits("gripper", (-1, 1)))
    with pytest.raises(ConfigurationError, match="dt"):
        PhaseController(cup, constraints, dt=0.0)
    with pytest.raises(ConfigurationError, match="object is not a KinematicModel: it lacks nq"):
        PhaseController(object(), constraints)
    controller = PhaseController(cup, constraints)
    assert controller.world_frames == {"maker"}
    with pytest.raises(ConfigurationError, match="no constraint named 'x'.*'row0'"):
        controller.set_task_bounds("x", 0, 1)


def test_set_task_bounds_moves_the_goal(cup):
    controller = PhaseController(cup, pouring_constraints([0, 0, 0.2], [0, 0, H]), dt=0.01)
    q = configuration_from_pose(np.eye(3), MAKER.translation + [0, 0, 0.2])
    controller.set_task_bounds("row2", 0.29, 0.31)
    q = run(controller, cup, q, steps=1500, dt=0.01)
    assert controller.task_values[2] == pytest.approx(0.29, abs=1e-4)
    assert controller.constraints[2].lower_array[0] == 0.29


@pytest.mark.parametrize("solver", ["daqp", "osqp"])
@pytest.mark.parametrize("gain", [1.0, 5.0])
def test_gain_and_weights_set_the_convergence_rate(solver, gain):
    """One row e1.z -> g from e0: J c + eps = gain (g - e) with cost mu c^2 + (w + mu) eps^2
    gives c = gain (g - e) (w + mu) / (w + 2 mu), so after N steps of dt,
    e_N - g = (e0 - g) (1 - dt gain (w + mu) / (w + 2 mu))^N."""
    cup = FloatingObject({"cup": (0, 0, 0)})
    z_row = PouringTasks.build("cup", "maker", H).components("e1")[2]
    w, mu, g, dt, steps = 2.0, 0.001, 0.25, 0.001, 600
    controller = PhaseController(
        cup,
        [TaskConstraint(z_row, g, g, weight=w, gain=gain)],
        solver=solver,
        mu=mu,
        solver_options={"eps_abs": 1e-10, "eps_rel": 1e-10} if solver == "osqp" else None,
    )
    e0 = 0.05
    q = configuration_from_pose(np.eye(3), MAKER.translation + [0.0, 0.0, e0])
    run(controller, cup, q, steps=steps, dt=dt)
    rate = dt * gain * (w + mu) / (w + 2 * mu)
    expected = g + (e0 - g) * (1.0 - rate) ** steps
    assert controller.task_values[0] == pytest.approx(expected, abs=1e-7)


def test_row_bounds_can_change_every_cycle(cup):
    controller = PhaseController(cup, pouring_constraints([0, 0, 0.2], [0, 0, H]), dt=0.01)
    q = configuration_from_pose(np.eye(3), MAKER.translation + [0, 0, 0.2])
    lower = np.array([-0.01, -0.01, 0.29, -0.01, -0.01, H - 0.002])
    upper = lower + [0.02, 0.02, 0.02, 0.02, 0.02, 0.002]
    controller.set_row_bounds(lower, upper)
    run(controller, cup, q, steps=1500, dt=0.01)
    assert controller.task_values[2] == pytest.approx(0.29, abs=1e-4)
    with pytest.raises(ConfigurationError, match="lower bound"):
        controller.set_row_bounds(upper, lower)
    with pytest.raises(ConfigurationError, match="6 numbers"):
        controller.set_row_bounds(lower[:3], upper[:3])


# -- bounds written in place every cycle (streamed learners, monitors) ---------------------------
def panda_at_rest(panda, solver="daqp", limits=None, gain=1.0):
    """The Panda at a mid-range q, its six pouring rows centred on their values there."""
    q = np.array([0.1, -0.3, 0.1, -2.0, 0.1, 1.9, 0.6])
    panda.update(q)
    rotation, position = panda.frame_pose("cup")
    constraints = [
        TaskConstraint(c.task, c.lower, c.upper, gain=gain, name=c.name)
        for c in pouring_constraints(
            position - MAKER.translation, rotation @ [0, 0, H], 0.01, 0.003
        )
    ]
    limits = limits or VelocityLimits("cup", (-0.3, 0.3), (-0.5, 0.5))
    return PhaseController(panda, constraints, limits, solver=solver), q


def test_rows_name_each_constraints_task_rows(cup):
    controller = PhaseController(cup, pouring_constraints([0, 0, 0.2], [0, 0, H]))
    assert dict(controller.row_map) == {f"row{i}": slice(i, i + 1) for i in range(6)}
    assert controller.rows("row4") == controller.rows(4) == slice(4, 5)
    with pytest.raises(TypeError):
        controller.row_map["row9"] = slice(0, 1)  # read-only
    with pytest.raises(ConfigurationError, match="no constraint named 'tilt'"):
        controller.write_bounds("tilt", 0.0, 1.0)
    with pytest.raises(ConfigurationError, match=r"lower bounds of rows 2:3 must be a number or 1"):
        controller.write_bounds(controller.rows(2), [0.0, 0.1], 1.0)
    with pytest.raises(ConfigurationError, match="must be a number or 1 numbers, got 'low'"):
        controller.write_bounds(2, "low", 1.0)


@pytest.mark.parametrize("solver", NATIVE)
def test_write_bounds_changes_the_qp_in_place_and_the_next_command(panda, solver):
    controller, q = panda_at_rest(panda, solver)
    observation = Observation(q, {"maker": MAKER})
    c_dot, status = controller.compute(observation)
    assert status is ControllerStatus.OK and np.max(np.abs(c_dot)) < 1e-4  # inside: at rest
    e = controller.task_values.copy()
    g_lower, task_lower = controller.lower_bounds, controller.qp.task_lower
    rows = controller.row_map["row2"]  # e1_z, the cup's height above the maker [m]
    assert controller.write_bounds(rows, e[2] + 0.05, e[2] + 0.06) is True
    assert controller.lower_bounds[2] == e[2] + 0.05 and controller.upper_bounds[2] == e[2] + 0.06
    assert np.shares_memory(g_lower, controller.lower_bounds)  # written in place
    c_dot, status = controller.compute(observation)
    assert status is ControllerStatus.OK
    assert controller.qp.task_lower is task_lower
    assert task_lower[2] == pytest.approx(0.05, abs=1e-12)  # l_A = g_l - e (eqs. 17-18)
    # the command now lifts the cup at ~0.05 m/s (eq. 17: gain 1/s times the 5 cm gap)
    assert controller.qp.J[2] @ c_dot == pytest.approx(0.05, rel=0.02)
    assert controller.constraints[2].lower_array[0] == pytest.approx(e[2] - 0.01)  # as built
    # arrays take the same path: one number per row, NumPy numbers too
    assert controller.write_bounds(rows, np.array([e[2]]), np.float32(e[2] + 0.01))
    c_dot, _ = controller.compute(observation)
    rate = controller.qp.J[2] @ c_dot  # inside again: any rate within l_A..u_A = 0..0.01 m/s
    assert -1e-4 <= rate <= 0.01 + 1e-4  # (exact DAQP stands still; ADMM / ProxQP may drift)


def test_write_bounds_take_infinite_bounds_as_one_sided(cup):
    controller = PhaseController(cup, pouring_constraints([0, 0, 0.2], [0, 0, H]))
    assert controller.write_bounds(2, 0.1, np.inf)
    assert controller.write_bounds(1, -np.inf, np.inf)
    assert controller.upper_bounds[2] == 1e30 and controller.lower_bounds[1] == -1e30
    q = configuration_from_pose(np.eye(3), MAKER.translation + [0.0, 0.0, 0.0])
    c_dot, status = controller.compute(Observation(q, {"maker": MAKER}))
    assert status is ControllerStatus.OK and c_dot[2] > 0.09  # up towards z >= 0.1


BAD_WRITES = [
    (np.nan, 0.1),
    (0.1, np.nan),
    (0.2, 0.1),  # lower > upper
    (np.inf, np.inf),  # a lower bound of +inf
    (-np.inf, -np.inf),  # an upper bound of -inf
    (np.array([np.nan]), np.array([0.1])),
    (np.array([0.2]), 0.1),
]


@pytest.mark.parametrize("solver", NATIVE)
def test_nan_and_inverted_bounds_never_reach_the_solver(panda, solver, caplog):
    controller, q = panda_at_rest(panda, solver)
    seen = []
    solve = controller.backend.solve

    def spy():  # what the solver is given, every cycle
        qp = controller.qp
        seen.append(
            bool(np.all(np.isfinite(qp.lower)) and np.all(np.isfinite(qp.upper)))
            and bool(np.all(qp.lower <= qp.upper))
        )
        return solve()

    controller.backend.solve = spy
    observation = Observation(q, {"maker": MAKER})
    before, _ = controller.compute(observation)
    lower, upper = controller.lower_bounds.copy(), controller.upper_bounds.copy()
    with caplog.at_level(logging.WARNING, logger="cbmc.controller"):
        for bad_lower, bad_upper in BAD_WRITES:
            assert controller.write_bounds(3, bad_lower, bad_upper) is False
            np.testing.assert_array_equal(controller.lower_bounds, lower)
            np.testing.assert_array_equal(controller.upper_bounds, upper)
            c_dot, status = controller.compute(observation)
            assert status is ControllerStatus.OK
            np.testing.assert_allclose(c_dot, before, atol=1e-6)
    assert controller.refused_writes == len(BAD_WRITES) and all(seen)
    assert "refused task bounds" in controller.refusal and "rows 3:4" in controller.refusal
    assert sum("refused" in r.message for r in caplog.records) == 1  # logged once


def test_a_streamed_tilt_tracked_every_cycle_keeps_the_hard_limits(panda):
    """A learner streams the tilt: each 1 ms cycle the e3 bands (C_T - C_B, [m]) are
    rewritten, turning the cup about the world y axis by 0.8 rad in 2 s and then jumping
    back (a step no velocity limit allows). The cup's commanded twist stays within its hard
    limits, the joints within theirs, and the tilt follows the stream."""
    dt, h = 0.001, 0.003
    limits = VelocityLimits("cup", (-0.3, 0.3), (-0.5, 0.5))
    for solver in NATIVE:
        controller, q = panda_at_rest(panda, solver, limits, gain=20.0)
        panda.update(q)
        e3_start = panda.frame_pose("cup")[0] @ [0, 0, H]
        tilt_rows = [controller.row_map[f"row{i}"] for i in (3, 4, 5)]
        v_lo, v_hi = panda.velocity_limits
        worst_twist = worst_box = 0.0
        for cycle in range(3500):
            angle = 0.8 * min(cycle * dt / 2.0, 1.0) if cycle < 3000 else 0.0
            c, s = np.cos(angle), np.sin(angle)
            centre = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]) @ e3_start
            for rows, value in zip(tilt_rows, centre, strict=True):
                assert controller.write_bounds(rows, value - h, value + h)
            c_dot, status = controller.compute(Observation(q, {"maker": MAKER}))
            assert status is ControllerStatus.OK, controller.message
            twist = panda.frame_jacobian("cup") @ c_dot
            worst_twist = max(
                worst_twist,
                float(np.max(twist - limits.upper_array)),
                float(np.max(limits.lower_array - twist)),
            )
            worst_box = max(worst_box, float(np.max(c_dot - v_hi)), float(np.max(v_lo - c_dot)))
            q = panda.integrate(q, c_dot, dt)
            if cycle == 1999:  # the end of the ramp: turning with the stream, close behind
                assert np.max(np.abs(twist[3:])) > 0.2, (solver, twist)
                # lag at gain 20/s: 0.4 rad/s * 0.108 m / 20/s = 2 mm past the band's edge
                assert np.all(np.abs(controller.task_values[3:] - centre) <= h + 3e-3), solver
            if cycle == 2999:  # held for 1 s: inside the streamed bands
                assert np.all(np.abs(controller.task_values[3:] - centre) <= h + 1e-4), solver
        assert worst_twist <= 1e-12 and worst_box <= 0.0, solver
        assert controller.refused_writes == 0


@pytest.mark.parametrize("solver", NATIVE)
def test_velocity_limits_written_at_run_time_hold(panda, solver):
    """Far targets push the cup against its limits; every 100 cycles new limits are written
    (all six, or one side of the linear or angular part): each cycle's twist stays within the
    limits written last."""
    rng = np.random.default_rng(11)
    controller = PhaseController(
        panda,
        pouring_constraints([0.4, -0.4, 0.6], [0.0, H, 0.0], 0.01, 0.01),
        VelocityLimits("cup", (-0.5, 0.5), (-1.0, 1.0)),
        solver=solver,
    )
    q = np.array([0.1, -0.3, 0.1, -2.0, 0.1, 1.9, 0.6])
    for cycle in range(2000):
        if cycle % 100 == 0:
            kind = cycle // 100 % 3
            if kind == 0:
                lower, upper = -rng.uniform(0.0, 0.4, 6), rng.uniform(0.0, 0.4, 6)
                assert controller.write_velocity_limits(lower, upper)
            elif kind == 1:
                assert controller.write_velocity_limits(None, float(rng.uniform(0, 0.2)), LINEAR)
            else:
                assert controller.write_velocity_limits(-float(rng.uniform(0, 0.3)), None, ANGULAR)
            lower, upper = controller.velocity_bounds
        c_dot, status = controller.compute(Observation(q, {"maker": MAKER}))
        assert status is ControllerStatus.OK, controller.message
        twist = panda.frame_jacobian("cup") @ c_dot
        assert np.all(twist <= upper + 1e-12) and np.all(twist >= lower - 1e-12), cycle
        q = panda.integrate(q, c_dot, 0.001)
    assert controller.refused_writes == 0


def test_velocity_limits_that_exclude_standing_still_are_refused(cup):
    controller, q = make_cup_controller("daqp")
    lower, upper = controller.velocity_bounds
    np.testing.assert_array_equal(upper, [0.5, 0.5, 0.5, 1, 1, 1])
    for bad in [(0.1, 0.5), (-0.5, -0.1), (np.nan, 0.5), (-0.5, np.nan), (np.full(6, 0.1), None)]:
        assert controller.write_velocity_limits(*bad) is False
        assert "exclude zero or are NaN" in controller.refusal
    assert controller.write_velocity_limits(None, [0.1, np.nan, 0.3], LINEAR) is False
    np.testing.assert_array_equal(controller.velocity_bounds[1], [0.5, 0.5, 0.5, 1, 1, 1])
    assert controller.write_velocity_limits(0.0, 0.0)  # standing still is allowed
    c_dot, status = controller.compute(Observation(q, {"maker": MAKER}))
    assert status is ControllerStatus.OK and np.max(np.abs(c_dot)) <= 1e-12
    with pytest.raises(ConfigurationError, match="must be a number or 3 numbers"):
        controller.write_velocity_limits([0.0, 0.0], None, LINEAR)
    # a component built without a limit has no hard row; a phase without limits, none at all
    partial = PhaseController(
        cup, pouring_constraints([0, 0, 0.2], [0, 0, H]), VelocityLimits("cup", (-0.5, 0.5))
    )
    assert partial.write_velocity_limits(-0.2, 0.2, LINEAR)
    assert partial.write_velocity_limits(-np.inf, np.inf)  # nothing to limit: allowed
    np.testing.assert_array_equal(partial.velocity_bounds[1], [np.inf] * 6)
    with pytest.raises(ConfigurationError, match="without a hard row"):
        partial.write_velocity_limits(-1.0, 1.0, ANGULAR)
    unlimited = PhaseController(cup, pouring_constraints([0, 0, 0.2], [0, 0, H]))
    with pytest.raises(ConfigurationError, match="no velocity limits to write"):
        unlimited.write_velocity_limits(-1.0, 1.0)
