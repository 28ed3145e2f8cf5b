"""Phase sequencing on synthetic observation, twist and event streams (no plant)."""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from cbmc import ControllerStatus, Observation, Pose, motionframes
from cbmc.errors import ConfigurationError
from cbmc.learners.base import StreamedLearner
from cbmc.motion_frame import (
    BindError,
    EndReason,
    PhaseBounds,
    PhaseSequencer,
    compile_motion_frame,
    load_motion_frame,
)
from cbmc.motion_frame.load import parse_motion_frame as load_motion_frame_text
from cbmc.robots import FloatingObject, configuration_from_pose
from cbmc.runner.held import held_container

DATA = Path(__file__).parent / "data" / "motionframes"
TARGET = Pose(np.eye(3), np.array([0.4, 0.0, 0.0]))
DT = 0.001

PAPER_CUP = held_container("paper002-cup")


def minimal_sequencer() -> PhaseSequencer:
    """approach: converged (wait 0.01 s = 10 cycles, delta-v 0.005, delta-omega 0.02) or
    timeout 5 s; hold: event 'leaving-ended' or timeout 0.5 s."""
    frame = load_motion_frame(DATA / "minimal.yaml").bind(
        {
            "approach/cup-upright": (0.105, 0.108),
            "hold/min-rot-velocity": -0.5,
            "hold/cup-above-target": (0.10, 0.12),
        },
        use_defaults=True,
    )
    return PhaseSequencer(
        compile_motion_frame(frame, FloatingObject({"cup": (0, 0, 0)}), held=PAPER_CUP), DT
    )


def observation() -> Observation:
    return Observation(configuration_from_pose(np.eye(3), [0.4, 0.0, 0.11]), {"target": TARGET})


def test_converges_after_wait_samples_and_a_spike_restarts_the_count():
    seq = minimal_sequencer()
    still, moving = np.full(6, 0.001), np.array([0.0, 0.006, 0.0, 0.0, 0.0, 0.0])
    stream = [still] * 7 + [moving] + [still] * 10  # 7 still, a spike, then 10 still
    names = []
    for twist in stream:
        seq.step(observation(), twist)
        names.append(seq.current.name)
    # the 10th still sample after the spike (cycle index 17) ends the phase
    assert names[:17] == ["approach"] * 17 and names[17] == "hold"
    record = seq.timeline[0]
    assert record.ended_by is EndReason.CONVERGED and record.end_s == pytest.approx(17 * DT)
    assert seq.timeline[1].start_s == pytest.approx(17 * DT)


def test_angular_threshold_counts_too():
    seq = minimal_sequencer()
    turning = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.03])  # above delta-omega 0.02
    for _ in range(100):
        seq.step(observation(), turning)
    assert seq.current.name == "approach"


def test_event_ends_a_phase_in_the_cycle_it_fires():
    seq = minimal_sequencer()
    for _ in range(10):
        seq.step(observation(), np.zeros(6))
    assert seq.current.name == "hold"
    for _ in range(5):
        seq.step(observation(), np.zeros(6), events={"leaving-started"})
    assert seq.current.name == "hold"
    c_dot, status = seq.step(observation(), np.zeros(6), events={"leaving-ended"})
    assert seq.done and seq.current is None
    assert status is ControllerStatus.OK and not np.any(c_dot)  # done: zero command
    assert seq.timeline[1].ended_by is EndReason.EVENT
    assert seq.timeline[1].end_s == pytest.approx(15 * DT)


def test_timeout_ends_a_phase_that_never_converges():
    seq = minimal_sequencer()
    for _ in range(10):
        seq.step(observation(), np.zeros(6))
    for _ in range(600):
        seq.step(observation(), np.ones(6))
        if seq.done:
            break
    record = seq.timeline[1]
    assert record.ended_by is EndReason.TIMEOUT
    assert record.end_s - record.start_s == pytest.approx(0.5)


def test_nan_twist_never_converges_and_never_raises():
    seq = minimal_sequencer()
    for _ in range(4999):
        seq.step(observation(), np.full(6, np.nan))
    assert seq.current.name == "approach"
    seq.step(observation(), np.full(6, np.nan))
    assert seq.current.name == "hold" and seq.timeline[0].ended_by is EndReason.TIMEOUT


def test_pour_runs_through_all_phases_on_a_kinematic_cup():
    """pour.yaml with its defaults drives a floating cup (its twist is the command and the
    measured twist): every phase converges, in order, and ends inside its bounds."""
    frame = load_motion_frame(motionframes.directory() / "pour.yaml").bind({}, use_defaults=True)
    cup = FloatingObject({"cup": (0, 0, 0)})
    seq = PhaseSequencer(compile_motion_frame(frame, cup, held=PAPER_CUP), DT)
    maker = Pose(np.eye(3), np.array([0.6, 0.1, 0.05]))
    q = configuration_from_pose(np.eye(3), [0.3, 0.3, 0.05])
    twist = np.zeros(6)
    final_e = {}
    for _ in range(45_000):
        current = seq.current
        c_dot, status = seq.step(Observation(q, {"pancakemaker": maker}), twist)
        if seq.done:
            break
        assert status is ControllerStatus.OK
        if seq.current is not current and current is not None:
            final_e[current.name] = current.controller.task_values.copy()
        q, twist = cup.integrate(q, c_dot, DT), c_dot
    assert seq.done
    assert [r.ended_by for r in seq.timeline] == [EndReason.CONVERGED] * 3
    for phase in seq.phases[:-1]:
        e = final_e[phase.name]
        lower = np.array([c.lower_array[0] for c in phase.controller.constraints])
        upper = np.array([c.upper_array[0] for c in phase.controller.constraints])
        assert np.all(e >= lower - 0.006) and np.all(e <= upper + 0.006), phase.name


def frozen_cup_sequencer() -> PhaseSequencer:
    """minimal.yaml's phases on a cup that cannot move (every velocity limit zero), 5 cm
    below the 'approach' phase's height band [0.10, 0.12] m: it stands still outside it."""
    zero = {f"{side}-{kind}-velocity": 0.0 for side in ("min", "max") for kind in ("trans", "rot")}
    text = (DATA / "minimal.yaml").read_text(encoding="utf-8")
    for key in zero:  # every phase: hard zero velocity
        text = re.sub(rf"{key}: [^\n]*", f"{key}: 0.0", text)
    frame = load_motion_frame_text(text).bind(
        {"approach/cup-upright": (0.105, 0.108), "hold/cup-above-target": (0.10, 0.12)},
        use_defaults=True,
    )
    return PhaseSequencer(
        compile_motion_frame(frame, FloatingObject({"cup": (0, 0, 0)}), held=PAPER_CUP), DT
    )


def test_a_phase_that_stands_still_outside_its_bounds_says_by_how_much():
    seq = frozen_cup_sequencer()
    low = Observation(configuration_from_pose(np.eye(3), [0.4, 0.0, 0.06]), {"target": TARGET})
    for _ in range(20):
        seq.step(low, np.zeros(6))
    record = seq.timeline[0]
    assert record.ended_by is EndReason.CONVERGED and not record.ok
    assert record.outside_bounds == {"cup-above-target": pytest.approx(0.04)}
    assert "outside bounds: cup-above-target by 0.04" in record.describe()
    assert record.to_dict()["outside_bounds"] == {"cup-above-target": pytest.approx(0.04)}


def test_a_phase_within_its_bounds_reports_none():
    seq = minimal_sequencer()
    for _ in range(20):
        seq.step(observation(), np.zeros(6))
    assert seq.timeline[0].ended_by is EndReason.CONVERGED
    assert seq.timeline[0].outside_bounds == {} and seq.timeline[0].ok


def test_cycles_without_a_solution_never_count_as_converged():
    """An observation without the target frame gives a zero command every cycle: the cup
    stands still, but the phase has not converged; it times out with every cycle failed."""
    seq = minimal_sequencer()
    blind = Observation(configuration_from_pose(np.eye(3), [0.4, 0.0, 0.11]), {})
    for _ in range(5000):
        c_dot, status = seq.step(blind, np.zeros(6))
        assert status is ControllerStatus.INVALID_OBSERVATION and not np.any(c_dot)
    record = seq.timeline[0]
    assert record.ended_by is EndReason.TIMEOUT
    # the 5000th sample ends the phase; that cycle's command is already the next phase's
    assert record.failed_cycles == 4999 and seq.failed_cycles == 5000 and not record.ok
    assert "4999 cycles without a solution" in record.describe()


def test_one_failed_cycle_restarts_the_count_of_still_samples():
    seq = minimal_sequencer()
    blind = Observation(observation().q, {})
    for _ in range(5):
        seq.step(observation(), np.zeros(6))
    seq.step(blind, np.zeros(6))  # its command was no solution
    for _ in range(9):
        seq.step(observation(), np.zeros(6))
    assert seq.current.name == "approach"  # 9 still samples after a solution: not yet 10
    seq.step(observation(), np.zeros(6))
    seq.step(observation(), np.zeros(6))
    assert seq.current.name == "hold" and seq.timeline[0].failed_cycles == 1


def test_a_frame_whose_object_the_scene_lacks_is_refused_before_the_first_cycle():
    frame = load_motion_frame(DATA / "minimal.yaml").bind(
        {
            "approach/cup-upright": (0.105, 0.108),
            "hold/cup-above-target": (0.10, 0.12),
            "hold/min-rot-velocity": -0.5,
        },
        use_defaults=True,
    )
    with pytest.raises(
        ConfigurationError,
        match=r"object 'target' is not in this scene; "
        r"the scene has: glass, pancakemaker",
    ):
        compile_motion_frame(
            frame, FloatingObject({"cup": (0, 0, 0)}), observed_frames=("pancakemaker", "glass")
        )


# -- PhaseBounds: the running phase's bounds, for monitors and streamed learners ------------------
def streamed_sequencer() -> PhaseSequencer:
    """streamed.yaml: approach streams its cup-tilt band (initial [-0.05, -0.03] m), its
    max-trans-velocity (0.5 m/s) and wait (0.01 s); hold streams cup-above-target."""
    frame = load_motion_frame(DATA / "streamed.yaml").bind(
        {"hold/min-rot-velocity": -0.5, "hold/cup-above-target": (0.10, 0.12)},
        use_defaults=True,
    )
    return PhaseSequencer(
        compile_motion_frame(frame, FloatingObject({"cup": (0, 0, 0)}), held=PAPER_CUP), DT
    )


def test_phase_bounds_reach_the_active_phase_only():
    seq = streamed_sequencer()
    approach, hold = (p.controller for p in seq.phases)
    bounds = seq.bounds
    assert isinstance(bounds, PhaseBounds) and bounds.phase == "approach"
    assert bounds.names == (
        "approach/min-trans-velocity",
        "approach/max-trans-velocity",
        "approach/min-rot-velocity",
        "approach/max-rot-velocity",
        "approach/cup-above-target",
        "approach/cup-tilt",
        "approach/cup-upright",
        "approach/wait",
    )
    assert dict(bounds.streamed) == {
        "approach/max-trans-velocity": "monitor",
        "approach/cup-tilt": "tilt",
        "approach/wait": "monitor",
    }
    assert bounds.get("approach/cup-tilt") == (-0.05, -0.03)
    assert bounds.get("approach/max-trans-velocity") == 0.5 and bounds.get("approach/wait") == 0.01
    assert not hasattr(bounds, "controller") and not hasattr(bounds, "sequencer")
    # a write reaches the approach controller (from its next compute), not hold's
    assert bounds.set("approach/cup-tilt", -0.04, -0.02)
    assert bounds.set("approach/cup-above-target", (0.105, 0.115))  # static ones too
    assert bounds.set("approach/max-trans-velocity", 0.25)
    tilt = approach.rows("cup-tilt")
    assert (approach.lower_bounds[tilt][0], approach.upper_bounds[tilt][0]) == (-0.04, -0.02)
    assert approach.velocity_bounds[1].tolist() == [0.25] * 3 + [1.0] * 3
    seq.step(observation(), np.zeros(6))
    e = approach.task_values
    np.testing.assert_allclose(approach.qp.task_lower[tilt], -0.04 - e[tilt])  # l_A = g_l - e
    assert hold.lower_bounds[hold.rows("cup-above-target")][0] == 0.10  # untouched
    # another phase's parameter: an error for set, skipped by update; none of any phase: error
    with pytest.raises(
        BindError,
        match=r"^'hold/cup-above-target' is not a parameter of the active phase 'approach'; "
        r"it is a parameter of phase 'hold'; its parameters: approach/min-trans-velocity, ",
    ):
        bounds.set("hold/cup-above-target", 0.2, 0.3)
    assert bounds.update({"approach/cup-tilt": (-0.05, -0.01), "hold/cup-above-target": (0.2, 0.3)})
    assert bounds.get("approach/cup-tilt") == (-0.05, -0.01)
    assert hold.lower_bounds[hold.rows("cup-above-target")][0] == 0.10
    with pytest.raises(BindError, match="'pour/wait' is not a parameter of the active phase"):
        bounds.update({"approach/cup-tilt": (-0.05, -0.02), "pour/wait": 1.0})
    assert bounds.get("approach/cup-tilt") == (-0.05, -0.01)  # nothing of a bad update written
    with pytest.raises(BindError, match="takes one number"):
        bounds.set("approach/wait", 0.1, 0.2)
    # the next phase: a new handle; the old one is closed
    for _ in range(20):
        seq.step(observation(), np.zeros(6))
    assert seq.current.name == "hold" and seq.bounds is not bounds
    with pytest.raises(BindError, match="phase 'approach' has ended"):
        bounds.set("approach/cup-tilt", -0.05, -0.02)
    assert seq.bounds.phase == "hold" and dict(seq.bounds.streamed) == {
        "hold/cup-above-target": "tilt.height"
    }
    assert seq.bounds.update({"approach/cup-tilt": (0, 0), "hold/cup-above-target": (0.2, 0.3)})
    assert hold.lower_bounds[hold.rows("cup-above-target")][0] == 0.2
    seq.step(observation(), np.zeros(6), events={"leaving-ended"})
    assert seq.done and seq.bounds is None


BAD_VALUES = [
    ("approach/cup-tilt", (float("nan"), -0.02), "has min that is nan, not a finite number"),
    ("approach/cup-tilt", (-0.02, -0.04), "has min -0.02 > max -0.04"),
    ("approach/cup-tilt", (-0.02, 1e308), "has max that is 1e+308 > 10"),
    ("approach/cup-tilt", ("-0.05", -0.02), "has min that is the text '-0.05', not a number"),
    ("approach/cup-tilt", (np.float32(np.nan), -0.02), "has min that is nan, not a finite"),
    ("approach/cup-tilt", -0.02, "is -0.02, not a [min, max] pair"),
    ("approach/max-trans-velocity", -0.1, "is -0.1 < 0; a maximum translational velocity"),
    ("approach/min-rot-velocity", float("nan"), "is nan, not a finite number"),
    ("approach/min-rot-velocity", np.float64(0.2), "is 0.2 > 0; a minimum rotational velocity"),
    ("approach/wait", -1.0, "is -1 < 0; a wait: a number in [0, 3600] s"),
    ("approach/wait", True, "is True, not a number"),
]


@pytest.mark.parametrize("name, value, message", BAD_VALUES, ids=[repr(b[1]) for b in BAD_VALUES])
def test_refused_values_never_reach_the_phase(name, value, message):
    seq = streamed_sequencer()
    approach = seq.phases[0].controller
    bounds = seq.bounds
    before = {n: bounds.get(n) for n in bounds.names}
    lower, upper = approach.lower_bounds.copy(), approach.upper_bounds.copy()
    velocity = approach.velocity_bounds
    assert bounds.set(name, value) is False
    assert bounds.refused == 1
    assert bounds.refusal.startswith(f"bound {name!r} {message}"), bounds.refusal
    assert {n: bounds.get(n) for n in bounds.names} == before
    np.testing.assert_array_equal(approach.lower_bounds, lower)
    np.testing.assert_array_equal(approach.upper_bounds, upper)
    np.testing.assert_array_equal(approach.velocity_bounds, velocity)
    c_dot, status = seq.step(observation(), np.zeros(6))
    assert status is ControllerStatus.OK and np.all(np.isfinite(c_dot))


def test_a_streamed_wait_sets_when_the_phase_converges():
    seq = streamed_sequencer()
    assert seq.bounds.set("approach/wait", 0.02)  # 20 still samples instead of 10
    names = []
    for _ in range(30):
        seq.step(observation(), np.zeros(6))
        names.append(seq.current.name)
    # the 20th still sample ends it (cycle index 19; the file's 10 ms: index 9)
    assert names.index("hold") == 19 and seq.timeline[0].ended_by is EndReason.CONVERGED


@dataclass
class TiltLearner:
    """A streamed learner (``cbmc.learners.base.StreamedLearner``): the approach phase's tilt
    band [m] moves from -0.04 to -0.01 in 1 s, the speed limit is 0.2 m/s; after 1.5 s the
    wait drops to 10 ms (ending the phase); it also streams the hold phase's height."""

    rate_hz: float = 100.0
    height_m: float = 0.0

    def fit(self, sequences: list[dict[str, np.ndarray]]) -> TiltLearner:
        assert all("time_s" in s for s in sequences)
        return self

    def reset(self, context: dict[str, float]) -> None:
        self.height_m = context["height_m"]

    def update(self, sensors: dict[str, object]) -> dict[str, tuple[float, float] | float]:
        t = float(sensors["time_s"])
        centre = -0.04 + 0.03 * min(t, 1.0)
        return {
            "approach/cup-tilt": (centre - 0.002, centre + 0.002),
            "approach/max-trans-velocity": 0.2,
            "approach/wait": 3.0 if t < 1.5 else 0.01,
            "hold/cup-above-target": (self.height_m, self.height_m + 0.02),
        }


def test_a_streamed_learner_drives_the_bounds_and_the_hard_limits_hold():
    """The runner's loop: update at rate_hz, hold the values, apply them through
    sequencer.bounds (again when a phase begins). Every command keeps the velocity limits
    in force, the tilt follows the streamed band, and the later phase gets its value when
    it begins."""
    learner = TiltLearner().fit([{"time_s": np.arange(3) * DT, "cup_twist": np.zeros((3, 6))}])
    assert isinstance(learner, StreamedLearner)
    learner.reset({"height_m": 0.11})
    seq = streamed_sequencer()
    cup = seq.phases[0].controller.model
    period = round(1.0 / (learner.rate_hz * DT))
    q = observation().q
    twist = np.zeros(6)
    held: dict[str, tuple[float, float] | float] = {}
    handle = None
    tilt_rows = seq.phases[0].controller.rows("cup-tilt")
    for cycle in range(3000):
        if cycle % period == 0:
            held = learner.update({"time_s": cycle * DT, "cup_twist": twist})
            seq.bounds.update(held)
        if seq.bounds is not handle:  # a phase began: it starts from the values held
            handle = seq.bounds
            handle.update(held)
            if handle.phase == "hold":
                break
        limit = handle.get(f"{handle.phase}/max-trans-velocity")
        spin = handle.get(f"{handle.phase}/max-rot-velocity")
        c_dot, status = seq.step(Observation(q, {"target": TARGET}), twist)
        assert status is ControllerStatus.OK
        if seq.current is seq.phases[0]:
            assert np.max(np.abs(c_dot[:3])) <= limit + 1e-12, cycle
            assert np.max(np.abs(c_dot[3:])) <= spin + 1e-12, cycle
        if cycle == 1400:  # the band stopped at [-0.012, -0.008] at 1 s
            e_tilt = seq.phases[0].controller.task_values[tilt_rows][0]
            assert -0.012 - 1e-3 <= e_tilt <= -0.008 + 1e-3, e_tilt
        q, twist = cup.integrate(q, c_dot, DT), c_dot
    assert seq.timeline[0].ended_by is EndReason.CONVERGED
    assert 1.5 <= seq.timeline[0].end_s <= 1.6  # the streamed wait of 10 ms, after 1.5 s
    assert seq.bounds.get("hold/cup-above-target") == (0.11, 0.13)  # the held value
