"""The joint-margin task (``cbmc.tasks.JointMargin``) and its measure kind in motion frames:
its Jacobian against finite differences, the same QP on the fused and the per-row paths,
a joint near its limit steered off it through the null space, and the file's errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cbmc import (
    ConfigurationError,
    ControllerStatus,
    Observation,
    PhaseController,
    PointFeature,
    Pose,
    TaskConstraint,
    VelocityLimits,
    motionframes,
)
from cbmc.kinematics import KinematicState
from cbmc.motion_frame import (
    MotionFrameError,
    compile_motion_frame,
    dump_motion_frame,
    parse_motion_frame,
)
from cbmc.motion_frame.spec import JointMarginMeasure
from cbmc.robots import FloatingObject
from cbmc.runner.held import held_container
from cbmc.tasks import JointMargin

STREAM = Path(str(motionframes.directory() / "pour-stream.yaml"))
MARGIN_ROW = """      - name: joints-clear-of-limits
        measure: {kind: joint-margin}
        bounds: [0.3, 10.0]
        weight: 0.1
"""


def margin_frame(row: str = MARGIN_ROW) -> str:
    """pour-stream.yaml with ``row`` as the first constraint of drink-1."""
    text = STREAM.read_text()
    head, tail = text.split("  - name: drink-1\n", 1)
    before, rows = tail.split("    constraints:\n", 1)
    return f"{head}  - name: drink-1\n{before}    constraints:\n{row}{rows}"


def test_the_jacobian_is_the_derivative_of_the_margin(panda):
    lo, hi = panda.position_limits
    task = JointMargin(tuple(lo), tuple(hi))
    rng = np.random.default_rng(0)
    h = 1e-6
    for _ in range(50):
        q = rng.uniform(lo + 0.01, hi - 0.01)
        mid = 0.5 * (lo + hi)
        q = np.where(np.abs(q - mid) < 2 * h, mid + 4 * h, q)  # off the kink
        e, jac = task.values(q)
        assert np.allclose(e, np.minimum(q - lo, hi - q), atol=1e-15)
        numeric = np.column_stack(
            [(task.values(q + h * u)[0] - task.values(q - h * u)[0]) / (2 * h) for u in np.eye(7)]
        )
        np.testing.assert_allclose(jac, numeric, atol=1e-8)


def test_bad_limits_are_refused():
    with pytest.raises(ConfigurationError, match="joint 1 has lower limit 2 >= upper 1"):
        JointMargin((0.0, 2.0), (1.0, 1.0))
    with pytest.raises(ConfigurationError, match="finite"):
        JointMargin((0.0, -np.inf), (1.0, 1.0))


def _phase(panda, margin: bool, fused: bool = True) -> PhaseController:
    """Hold the cup's origin where it is (3 rows), plus the margin rows."""
    lo, hi = panda.position_limits
    rows = [TaskConstraint(PointFeature("cup"), -np.inf, np.inf, gain=3.0, name="cup")]
    if margin:
        task = JointMargin(tuple(lo), tuple(hi))
        rows.append(TaskConstraint(task, 0.3, 10.0, weight=0.1, name="margin"))
    return PhaseController(panda, rows, VelocityLimits("cup", (-0.3, 0.3), (-1, 1)), fused=fused)


def _hold_here(controller: PhaseController, panda, q: np.ndarray) -> None:
    panda.update(q)
    _, here = panda.frame_pose("cup")
    controller.write_bounds("cup", here - 1e-4, here + 1e-4)


def test_fused_and_per_row_paths_agree_with_margin_rows(panda):
    fused, per_row = _phase(panda, True), _phase(panda, True, fused=False)
    assert fused.fused_rows is not None and per_row.fused_rows is None
    rng = np.random.default_rng(1)
    lo, hi = panda.position_limits
    for _ in range(100):
        q = rng.uniform(lo, hi)
        for c in (fused, per_row):
            _hold_here(c, panda, q + 0.01)
        (a, sa), (b, sb) = fused.compute(Observation(q, {})), per_row.compute(Observation(q, {}))
        assert sa is sb is ControllerStatus.OK
        np.testing.assert_allclose(fused.task_values, per_row.task_values, atol=1e-15)
        np.testing.assert_allclose(fused.qp.A, per_row.qp.A, atol=1e-15)
        np.testing.assert_allclose(fused.qp.bounds, per_row.qp.bounds, rtol=1e-15, atol=1e-14)
        np.testing.assert_allclose(a, b, atol=1e-10)


def test_a_joint_near_its_limit_is_moved_off_it_while_the_cup_stays(panda):
    """q7 0.05 rad under its limit with the cup held still: with the margin rows the
    command moves it away (through the arm's null space) and the cup barely moves; without
    them the arm stays. Then, run in a loop, the joint ends the margin off."""
    lo, hi = panda.position_limits
    q0 = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, hi[6] - 0.05])
    without, with_margin = _phase(panda, False), _phase(panda, True)
    for c in (without, with_margin):
        _hold_here(c, panda, q0)
    c_off, _ = without.compute(Observation(q0, {}))
    c_on, status = with_margin.compute(Observation(q0, {}))
    assert status is ControllerStatus.OK
    assert abs(c_off[6]) < 1e-3 and c_on[6] < -0.05
    q = q0.copy()
    for _ in range(5000):  # 5 s at 1 kHz
        c_dot, status = with_margin.compute(Observation(q, {}))
        assert status is ControllerStatus.OK
        q = q + 0.001 * c_dot
    # gain 1/s closes the bound as exp(-t): 0.25 rad short at the start, ~2 mrad after 5 s
    assert 0.3 - 0.003 <= hi[6] - q[6] <= 0.3 + 0.01
    panda.update(q0)
    _, start = panda.frame_pose("cup")
    panda.update(q)
    assert np.linalg.norm(panda.frame_pose("cup")[1] - start) < 2e-4


def test_a_frame_with_a_joint_margin_row_loads_writes_back_and_compiles_it_last(panda):
    frame = parse_motion_frame(margin_frame(), "margin.yaml")
    drink = next(p for p in frame.phases if p.name == "drink-1")
    assert isinstance(drink.constraints[0].measure, JointMarginMeasure)
    assert parse_motion_frame(dump_motion_frame(frame)) == frame
    bound = frame.bind({}, use_defaults=True)
    phases = compile_motion_frame(bound, panda, held=held_container("wine-bottle"))
    controller = next(p.controller for p in phases if p.name == "drink-1")
    assert controller.constraints[-1].name == "joints-clear-of-limits"
    assert controller.rows("joints-clear-of-limits") == slice(6, 13)
    assert controller.fused_rows is not None  # the joint rows after the fused ones
    observation = Observation(np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8]), {})
    glass = Pose(np.eye(3), np.array([0.5, 0.0, 0.1]))
    c_dot, status = controller.compute(Observation(observation.q, {"glass": glass}))
    assert status is ControllerStatus.OK and np.all(np.isfinite(c_dot))
    state = KinematicState(panda)
    state.set(observation.q, {})
    e, _ = controller.constraints[-1].task.evaluate(state)
    np.testing.assert_allclose(controller.task_values[6:], e)


def test_a_model_without_joint_limits_is_refused_when_compiled():
    bound = parse_motion_frame(margin_frame(), "margin.yaml").bind({}, use_defaults=True)
    with pytest.raises(ConfigurationError, match="'joints-clear-of-limits' measures the joints"):
        compile_motion_frame(
            bound, FloatingObject({"cup": (0, 0, 0)}), held=held_container("wine-bottle")
        )


@pytest.mark.parametrize(
    "measure, message",
    [
        ("{kind: joint-margin, axis: x}", "unknown key 'axis'"),
        ("{kind: joint-margins}", "unknown measure kind 'joint-margins'"),
    ],
)
def test_a_bad_joint_margin_measure_is_located(measure, message):
    row = MARGIN_ROW.replace("{kind: joint-margin}", measure)
    with pytest.raises(MotionFrameError) as caught:
        parse_motion_frame(margin_frame(row), "margin.yaml")
    text = str(caught.value)
    assert "margin.yaml:" in text and message in text, text
    if "kinds" in text:
        assert "relative-position, joint-margin" in text


def test_the_json_schema_takes_the_joint_margin_measure_and_refuses_extra_keys():
    import json

    import yaml

    jsonschema = pytest.importorskip("jsonschema")
    schema = json.loads((STREAM.parent / "schema.json").read_text())
    jsonschema.validate(yaml.safe_load(margin_frame()), schema)
    bad = margin_frame(MARGIN_ROW.replace("{kind: joint-margin}", "{kind: joint-margin, axis: x}"))
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(yaml.safe_load(bad), schema)


def test_a_joint_margin_of_another_arm_is_refused(panda):
    task = JointMargin((-1.0,) * 6, (1.0,) * 6)
    with pytest.raises(ConfigurationError, match="a joint margin of 6 joints on a model of 7"):
        PhaseController(panda, [TaskConstraint(task, 0.3, 10.0)])
