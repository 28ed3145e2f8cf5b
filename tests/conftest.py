"""Shared fixtures: real models (Pinocchio Panda/UR5, floating object) and finite differences."""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np
import pytest

from cbmc.kinematics import KinematicModel, KinematicState, Pose
from cbmc.robots import FloatingObject, load_arm
from cbmc.tasks import TaskFunction

CUP_TOP_M = (0.0, 0.0, 0.108)


@pytest.fixture(scope="session")
def panda():
    arm = load_arm("panda")
    arm.add_frame("cup", "tool", (0.02, -0.01, 0.05), rotation=_rotation_about([1, 1, 0], 0.7))
    return arm


@pytest.fixture(scope="session")
def ur5():
    arm = load_arm("ur5")
    arm.add_frame("cup", "tool", (0.0, 0.0, 0.06))
    return arm


@pytest.fixture()
def gip_without_pours(monkeypatch):
    """GiP's bookkeeping without its pours or its training (a test double of the practice
    loop, never shipped): ``cbmc.runner.practice``'s series returns each spec as a pour that
    weighed 30 ml for a 10 ml goal, and its fine-tuning writes a stub model. Returns the
    specs run and the provenances the models were given, in order."""
    from cbmc.runner import practice

    seen: list = []
    provenances: list = []

    def series(specs, ledger, *args):
        seen.extend(specs)
        return [
            {"scale_ml": 30.0, "v_desired_ml": 10.0, "ended_by": "converged", "record": s.name}
            for s in specs
        ]

    def fine_tune(base, pours, out, provenance, **kw):
        provenances.append(provenance)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(str(base))
        return out

    monkeypatch.setattr(practice, "run_series", series)
    monkeypatch.setattr(practice, "recordings", lambda lines: [x["record"] for x in lines])
    monkeypatch.setattr(practice, "fine_tune", fine_tune)
    return seen, provenances


@pytest.fixture()
def cup():
    """A floating cup whose origin is the bottom centre, with a handle frame off-axis."""
    return FloatingObject({"cup": (0.0, 0.0, 0.0), "handle": (0.06, 0.01, 0.05)})


def _rotation_about(axis: list[float], angle: float) -> np.ndarray:
    import pinocchio as pin

    axis_array = np.asarray(axis, dtype=float)
    return pin.exp3(axis_array / np.linalg.norm(axis_array) * angle)


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    import pinocchio as pin

    return pin.exp3(rng.normal(size=3))


def random_configuration(model: KinematicModel, rng: np.random.Generator) -> np.ndarray:
    if model.position_limits is not None:
        lo, hi = model.position_limits
        return rng.uniform(np.maximum(lo, -3.0) + 0.05, np.minimum(hi, 3.0) - 0.05)
    from cbmc.robots import configuration_from_pose

    return configuration_from_pose(random_rotation(rng), rng.uniform(-0.5, 0.5, 3))


def evaluate(
    model: KinematicModel, task: TaskFunction, q: np.ndarray, frames: Mapping[str, Pose]
) -> tuple[np.ndarray, np.ndarray]:
    state = KinematicState(model)
    state.set(q, frames)
    e, jac = state.evaluate(task)
    return np.array(e, dtype=float).reshape(-1), np.array(jac, dtype=float).reshape(task.dim, -1)


def numeric_jacobian(
    model: KinematicModel, f: Callable[[np.ndarray], np.ndarray], q: np.ndarray, h: float = 1e-6
) -> np.ndarray:
    """Central differences of f along each controllable direction (c_dot = unit vector)."""
    columns = []
    for j in range(model.nv):
        step = np.zeros(model.nv)
        step[j] = 1.0
        plus = f(model.integrate(q, step, h))
        minus = f(model.integrate(q, -step, h))
        columns.append((plus - minus) / (2 * h))
    return np.column_stack(columns)
