"""Every task-function Jacobian against central finite differences, on real models."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import CUP_TOP_M, evaluate, numeric_jacobian, random_configuration, random_rotation

from cbmc.kinematics import KinematicState, Pose
from cbmc.robots.containers import container
from cbmc.tasks import AxisComponent, PointFeature, PouringTasks, RelativePosition, TaskFunction

MAKER = Pose(random_rotation(np.random.default_rng(7)), np.array([0.45, 0.1, 0.2]))

CUP_H = container("paper002-cup").height_m  # paper 002's cup [m]


class SquaredDistance(TaskFunction):
    """A user-defined task, written outside the core: |p_a - p_b|^2 [m^2]."""

    def __init__(self, a: PointFeature, b: PointFeature) -> None:
        self.a, self.b = a, b

    @property
    def dim(self) -> int:
        return 1

    def frames(self) -> frozenset[str]:
        return self.a.frames() | self.b.frames()

    def evaluate(self, state: KinematicState) -> tuple[np.ndarray, np.ndarray]:
        pa, ja = state.evaluate(self.a)
        pb, jb = state.evaluate(self.b)
        d = pa - pb
        return np.array([d @ d]), (2.0 * d @ (ja - jb))[None, :]


def all_tasks() -> dict[str, TaskFunction]:
    pouring = PouringTasks.build("cup", "maker", CUP_H)
    top = PointFeature("cup", CUP_TOP_M)
    maker_side = PointFeature("maker", (0.1, -0.05, 0.02))
    tasks: dict[str, TaskFunction] = {
        "cup-bottom": PointFeature("cup"),
        "cup-top": top,
        "maker-point": maker_side,
        "e1": pouring.e1,
        "e2": pouring.e2,
        "e3": pouring.e3,
        "e2-along-maker-z": AxisComponent(pouring.e2, "z", axis_frame="maker"),
        "e3-along-cup-x": AxisComponent(pouring.e3, (1.0, 0.5, -0.2), axis_frame="cup"),
        "e1-along-oblique-world": AxisComponent(pouring.e1, (0.3, -1.0, 0.4)),
        "top-to-maker-side": RelativePosition(top, maker_side),
        "user-squared-distance": SquaredDistance(top, maker_side),
    }
    for name in ("e1", "e2", "e3"):
        for axis, component in zip("xyz", pouring.components(name), strict=True):
            tasks[f"{name}.{axis}"] = component
    return tasks


TASKS = all_tasks()


def check_jacobian(model, task: TaskFunction, q: np.ndarray) -> None:
    frames = {"maker": MAKER}
    _, analytic = evaluate(model, task, q, frames)
    numeric = numeric_jacobian(model, lambda x: evaluate(model, task, x, frames)[0], q)
    np.testing.assert_allclose(analytic, numeric, atol=1e-6, rtol=1e-5)


@pytest.mark.parametrize("name", sorted(TASKS))
def test_panda_jacobians_match_finite_differences(panda, name):
    rng = np.random.default_rng(abs(hash(name)) % 2**32)
    for _ in range(5):
        check_jacobian(panda, TASKS[name], random_configuration(panda, rng))


@pytest.mark.parametrize("name", sorted(TASKS))
def test_floating_object_jacobians_match_finite_differences(cup, name):
    rng = np.random.default_rng(abs(hash(name)) % 2**32)
    for _ in range(5):
        check_jacobian(cup, TASKS[name], random_configuration(cup, rng))


@pytest.mark.parametrize("name", ["e1", "e3", "e2-along-maker-z", "e3-along-cup-x"])
def test_ur5_by_name_jacobians_match_finite_differences(ur5, name):
    rng = np.random.default_rng(3)
    for _ in range(3):
        check_jacobian(ur5, TASKS[name], random_configuration(ur5, rng))


def test_frame_jacobians_of_models_match_finite_differences(panda, cup):
    """The protocol's frame Jacobian (world-aligned twist) of each model, by itself."""
    import pinocchio as pin

    rng = np.random.default_rng(11)
    for model, frame in ((panda, "cup"), (cup, "handle")):
        q = random_configuration(model, rng)
        model.update(q)
        analytic = np.array(model.frame_jacobian(frame))

        def pose(x, model=model, frame=frame):
            model.update(x)
            rotation, position = model.frame_pose(frame)
            return np.array(rotation), np.array(position)

        r0, _ = pose(q)
        h = 1e-6
        numeric = np.zeros((6, model.nv))
        for j in range(model.nv):
            step = np.zeros(model.nv)
            step[j] = 1.0
            r_plus, p_plus = pose(model.integrate(q, step, h))
            r_minus, p_minus = pose(model.integrate(q, -step, h))
            numeric[:3, j] = (p_plus - p_minus) / (2 * h)
            numeric[3:, j] = (pin.log3(r_plus @ r0.T) - pin.log3(r_minus @ r0.T)) / (2 * h)
        np.testing.assert_allclose(analytic, numeric, atol=1e-6)


def test_pouring_points_match_paper_definition(cup):
    """C_T p = C R [0, 0, 0.108]^T + C p (paper 002 Sec. IV-C) and e3 = C_T p - C_B p."""
    rng = np.random.default_rng(5)
    q = random_configuration(cup, rng)
    pouring = PouringTasks.build("cup", "maker", CUP_H)
    cup.update(q)
    rotation, position = cup.frame_pose("cup")
    top, _ = evaluate(cup, pouring.e2.a, q, {"maker": MAKER})
    np.testing.assert_allclose(top, rotation @ [0, 0, 0.108] + position, atol=1e-15)
    e1, _ = evaluate(cup, pouring.e1, q, {"maker": MAKER})
    e3, _ = evaluate(cup, pouring.e3, q, {"maker": MAKER})
    np.testing.assert_allclose(e1, position - MAKER.translation, atol=1e-15)
    np.testing.assert_allclose(e3, rotation @ [0, 0, 0.108], atol=1e-15)


def test_bad_task_definitions_are_rejected():
    with pytest.raises(ValueError, match="offset"):
        PointFeature("cup", (0.0, 0.1))
    with pytest.raises(ValueError, match="axis"):
        AxisComponent(PouringTasks.build("cup", "maker", CUP_H).e1, (0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="unknown axis"):
        AxisComponent(PouringTasks.build("cup", "maker", CUP_H).e1, "w")
    with pytest.raises(ValueError, match="3-D"):
        AxisComponent(AxisComponent(PouringTasks.build("cup", "maker", CUP_H).e1, "x"), "x")
