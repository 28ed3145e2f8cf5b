"""Segmentation of recorded episodes and the 14 parameters per phase (synthetic, known)."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

from cbmc.cli import main
from cbmc.learners.features import (
    PARAMETERS,
    Trajectory,
    episode_row,
    phase_parameters,
    quat_to_axis,
)
from cbmc.learners.segmentation import segment

NAN = math.nan


def rows(*pairs: tuple[float, float]) -> np.ndarray:
    return np.array(pairs, dtype=float).reshape(-1, 2)


def test_segmentation_follows_lift_and_leaving():
    events = {
        "lift": rows((1.0, NAN)),
        "rotation": rows((2.0, 4.0)),
        "leaving": rows((3.0, 3.2), (3.5, 4.5)),
    }
    seg = segment(events, end_time_s=9.0)
    assert seg.valid and seg.bounds == (1.0, 3.0, 4.5, 9.0)


def test_a_rotation_that_began_just_before_the_lift_counts():
    """A controller tilts and lifts at once: the rotation starts a few ms before the
    geometric lift detector fires and goes on while the cup is lifted."""
    events = {"lift": rows((1.03, 8.0)), "rotation": rows((1.0, 2.0)), "leaving": rows((3.0, 4.0))}
    assert segment(events, 9.0).valid
    open_rotation = {**events, "rotation": rows((1.0, NAN))}
    assert segment(open_rotation, 9.0).valid


@pytest.mark.parametrize(
    "events, reason",
    [
        ({"leaving": rows((3.0, 4.0))}, "never lifted"),
        ({"lift": rows((1.0, 8.0))}, "no liquid left"),
        ({"lift": rows((1.0, 8.0)), "leaving": rows((0.5, 2.0))}, "before it was lifted"),
        (
            {"lift": rows((1.0, 8.0)), "rotation": rows((2.0, 3.0)), "leaving": rows((3.0, 8.5))},
            "after it was set down",
        ),
        (
            {"lift": rows((1.0, 8.0)), "rotation": rows((0.5, 0.9)), "leaving": rows((3.0, 4.0))},
            "no rotation between lift and leaving",
        ),
        (
            {"lift": rows((1.0, 8.0)), "rotation": rows((3.5, 4.0)), "leaving": rows((3.0, 4.0))},
            "no rotation between lift and leaving",
        ),
    ],
)
def test_episodes_off_the_pattern_are_flagged(events, reason):
    seg = segment(events, end_time_s=9.0)
    assert not seg.valid and reason in seg.reason


def synthetic() -> Trajectory:
    """1 kHz, 3 s: the cup moves at (0.2, -0.1, 0.05) m/s for 1 s, then turns about world y
    at 0.5 rad/s for 1 s, then stands still for 1 s."""
    dt = 0.001
    t = np.arange(0.0, 3.0, dt)
    v = np.where((t < 1.0)[:, None], [0.2, -0.1, 0.05], 0.0)
    w = np.where(((t >= 1.0) & (t < 2.0))[:, None], [0.0, 0.5, 0.0], 0.0)
    pos = np.array([0.3, -0.2, 0.0]) + np.cumsum(v, axis=0) * dt
    angle = np.cumsum(w[:, 1]) * dt
    axis = np.stack([np.sin(angle), np.zeros_like(angle), np.cos(angle)], axis=1)
    return Trajectory(
        t, pos, axis, np.hstack([v, w]), target_pos=np.array([0.5, 0.1, 0.02]), cup_height_m=0.108
    )


def test_phase_parameters_of_a_known_trajectory():
    traj = synthetic()
    p = phase_parameters(traj, 0.0, 3.0)
    bottom = np.array([0.3, -0.2, 0.0]) + np.array([0.2, -0.1, 0.05]) * 1.0
    top = bottom + 0.108 * np.array([math.sin(0.5), 0.0, math.cos(0.5)])
    target = np.array([0.5, 0.1, 0.02])
    np.testing.assert_allclose(
        [p["cup-bottom-behind-maker"], p["cup-bottom-left-maker"], p["cup-bottom-above-maker"]],
        bottom - target,
        atol=1e-9,
    )
    np.testing.assert_allclose(
        [p["cup-top-behind-maker"], p["cup-top-above-maker"]], (top - target)[[0, 2]], atol=1e-6
    )
    np.testing.assert_allclose(
        [p["cup-top-behind-bottom"], p["cup-top-above-bottom"]], (top - bottom)[[0, 2]], atol=1e-6
    )
    assert p["min-trans-velocity"] == pytest.approx(-0.1)
    assert p["max-trans-velocity"] == pytest.approx(0.2)
    assert p["min-rot-velocity"] == 0.0 and p["max-rot-velocity"] == pytest.approx(0.5)
    assert p["wait"] == pytest.approx(1.0, abs=1e-3)  # still for the last second
    first = phase_parameters(traj, 0.0, 1.0)
    assert first["wait"] == 0.0 and first["max-rot-velocity"] == 0.0
    # the longest still stretch counts, wherever it lies in the phase
    assert phase_parameters(traj, 1.5, 3.0)["wait"] == pytest.approx(1.0, abs=1e-3)


def test_deepest_tilt_pose_of_the_pouring_phase():
    """The cup turns 0.5 rad during [1, 2) s and stays there; tilted back at the end it
    would read upright, the deepest tilt reads 0.5 rad wherever the phase ends."""
    base = synthetic()
    angle = np.where(base.time_s < 2.5, np.arccos(base.cup_axis[:, 2]), 0.0)
    axis = np.stack([np.sin(angle), np.zeros_like(angle), np.cos(angle)], axis=1)
    traj = Trajectory(base.time_s, base.cup_pos, axis, base.cup_twist, base.target_pos, 0.108)
    end = phase_parameters(traj, 0.0, 3.0)
    deepest = phase_parameters(traj, 0.0, 3.0, pose_at="deepest-tilt")
    assert end["cup-top-above-bottom"] == pytest.approx(0.108)
    assert deepest["cup-top-above-bottom"] == pytest.approx(0.108 * math.cos(0.5), abs=1e-4)
    assert deepest["cup-top-behind-bottom"] == pytest.approx(0.108 * math.sin(0.5), abs=1e-4)
    with pytest.raises(ValueError, match="allowed"):
        phase_parameters(traj, 0.0, 3.0, pose_at="middle")


def test_upright_pose_of_the_tilt_back_phase():
    """Tilted 0.5 rad until 2.5 s, upright after: the phase-3 pose is read at 2.5 s, where
    the cup is upright again, not at the end (the set-down)."""
    base = synthetic()
    t = base.time_s
    angle = np.where(t < 2.5, 0.5, 0.0)
    axis = np.stack([np.sin(angle), np.zeros_like(angle), np.cos(angle)], axis=1)
    pos = base.cup_pos + np.where((t > 2.5)[:, None], [0.0, 0.0, -0.1], 0.0) * (t[:, None] - 2.5)
    traj = Trajectory(t, pos, axis, base.cup_twist, base.target_pos, 0.108)
    upright = phase_parameters(traj, 2.0, 3.0, pose_at="upright")
    at = int(np.flatnonzero(t >= 2.5)[0])
    assert upright["cup-top-above-bottom"] == pytest.approx(0.108)
    assert upright["cup-bottom-above-maker"] == pytest.approx(pos[at, 2] - 0.02)
    assert (
        phase_parameters(traj, 2.0, 3.0)["cup-bottom-above-maker"]
        < upright["cup-bottom-above-maker"] - 0.04
    )  # the end is the lowered cup
    # never upright in the phase: the end
    assert phase_parameters(traj, 1.0, 2.4, pose_at="upright") == phase_parameters(traj, 1.0, 2.4)
    assert len(PARAMETERS) == 14


def test_row_has_every_column_and_nan_for_unsegmented_episodes():
    traj = synthetic()
    good = segment(
        {"lift": rows((0.0, NAN)), "rotation": rows((1.0, 2.0)), "leaving": rows((1.5, 2.2))}, 3.0
    )
    row = episode_row(traj, good, ["a", "b", "c"], {"episode": "x", "fill": 0.5})
    assert row["valid"] and len([k for k in row if "/" in k]) == 42
    assert row["task_time_s"] == pytest.approx(3.0)  # lift start 0 s -> end of recording 3 s
    assert row["b/max-rot-velocity"] == pytest.approx(0.5)
    bad = episode_row(traj, segment({}, 3.0), ["a", "b", "c"], {"episode": "y"})
    # liquid left only as the cup was set down: phase 3 is empty, its columns NaN
    late = segment(
        {"lift": rows((0.0, 2.0)), "rotation": rows((1.0, 1.5)), "leaving": rows((1.8, 2.5))}, 3.0
    )
    empty = episode_row(traj, late, ["a", "b", "c"], {"episode": "z"})
    assert not empty["valid"] and math.isnan(empty["c/wait"]) and not math.isnan(empty["a/wait"])
    assert not bad["valid"] and math.isnan(bad["a/wait"]) and "never lifted" in bad["flag"]


def test_quaternion_axis():
    half = 0.25  # rotation of 0.5 rad about y
    axis = quat_to_axis(np.array([[math.cos(half), 0.0, math.sin(half), 0.0]]))
    np.testing.assert_allclose(axis[0], [math.sin(0.5), 0.0, math.cos(0.5)], atol=1e-12)


def test_features_command_on_a_recorded_plant_episode(tmp_path):
    store = tmp_path / "demos.h5"
    assert (
        main(
            [
                "run",
                "motionframes/pour.yaml",
                "--fill",
                "0.3",
                "--seed",
                "1",
                "--record",
                str(store),
            ]
        )
        == 0
    )
    out = tmp_path / "demos.csv"
    assert main(["demos", "features", str(store), "--out", str(out)]) == 0
    (row,) = list(csv.DictReader(out.open()))
    assert row["valid"] == "True" and float(row["poured_ml"]) > 0
    assert float(row["fill"]) == 0.3 and float(row["volume_ml"]) == pytest.approx(
        0.3 * 816.81, 0.01
    )
    tilt = float(row["tilt-bottle-down/cup-top-above-bottom"])  # e3.z at the deepest tilt
    assert 0.03 - 0.002 <= tilt <= 0.045 + 0.002  # pour.yaml's phase-2 bounds [0.03, 0.045]
