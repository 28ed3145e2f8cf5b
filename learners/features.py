"""The feature table of paper 002 (Table I; Sec. IV-D) from recorded episodes.

Per phase, the 14 constraint parameters: the relative positions of the three control points
at a phase's characteristic instant (the end of phase 1, the deepest tilt of the pouring
phase, the cup upright again in phase 3: see ``POSE_AT``),
e1 = C_B - M_T, e2 = C_T - M_T, e3 = C_T - C_B (9 numbers, world x/y/z); the minimum and
maximum over the phase of the cup's linear and angular velocity components (4); and the
waiting time, the longest time the cup stayed still in the phase (every linear component
within +-delta_v, every angular one within +-delta_omega) (1). Plus
the environment variables (fill volume, cup start position) and the outcome. Column names
are motion-frame parameter names, ``<phase>/<parameter>``, so a learner's output binds a
frame directly; the names follow ``motionframes/pour.yaml``.
"""

from __future__ import annotations

import csv
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cbmc.learners.segmentation import PHASES, Segmentation, segment
from cbmc.learners.table import TableError

POINT_ROWS = {  # pour.yaml's constraint names of the nine relative-position rows
    "e1": ("cup-bottom-behind-maker", "cup-bottom-left-maker", "cup-bottom-above-maker"),
    "e2": ("cup-top-behind-maker", "cup-top-left-maker", "cup-top-above-maker"),
    "e3": ("cup-top-behind-bottom", "cup-top-left-bottom", "cup-top-above-bottom"),
}
VELOCITY_COLUMNS = (
    "min-trans-velocity",
    "max-trans-velocity",
    "min-rot-velocity",
    "max-rot-velocity",
)
PARAMETERS = (*[name for rows in POINT_ROWS.values() for name in rows], *VELOCITY_COLUMNS, "wait")


@dataclass(frozen=True)
class Trajectory:
    """What feature extraction needs of a recorded episode (SI units, world frame)."""

    time_s: np.ndarray  # (T,)
    cup_pos: np.ndarray  # (T, 3) bottom centre C_B
    cup_axis: np.ndarray  # (T, 3) the cup's z axis (unit)
    cup_twist: np.ndarray  # (T, 6) [v; omega]
    target_pos: np.ndarray  # (3,) the maker's top centre M_T
    cup_height_m: float  # [m] the container's (C_T = C_B + h axis)


def quat_to_axis(quat_wxyz: np.ndarray) -> np.ndarray:
    """The z axis of rotations given as (T, 4) unit quaternions w, x, y, z."""
    w, x, y, z = (quat_wxyz[:, i] for i in range(4))
    return np.stack([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)], axis=1)


POSE_AT = ("end", "deepest-tilt", "upright")
"""Where each segmented phase's relative positions are read. Phase 1: at its end (liquid
starts to leave). The pouring phase: at its deepest tilt, the pose the person held while
liquid flowed (the end of "leaving" falls in the tilt back, a pose no controller should aim
for). Phase 3: where the cup is first upright again (within ``UPRIGHT_DEG``), i.e. the end of
the tilt back above the target, as pour.yaml's third phase; the segment itself runs on to
the set-down, which is no goal of that phase."""
UPRIGHT_DEG = 5.0


def phase_parameters(
    traj: Trajectory,
    start_s: float,
    end_s: float,
    delta_v: float = 0.005,
    delta_omega: float = 0.02,
    pose_at: str = "end",
) -> dict[str, float]:
    """The 14 parameters of one phase [start_s, end_s): relative positions at ``pose_at``
    ("end", "deepest-tilt" or "upright": the first sample within ``UPRIGHT_DEG`` of upright,
    else the end), velocity extremes over the phase, and the wait: the longest
    stretch [s] the cup stood still in the phase (every |v_i| <= delta_v [m/s], every
    |omega_i| <= delta_omega [rad/s]), the convergence period of paper 002's Algorithm 1."""
    inside = (traj.time_s >= start_s) & (traj.time_s < end_s)
    if not inside.any():
        raise ValueError(f"no samples between {start_s} s and {end_s} s")
    index = np.flatnonzero(inside)
    if pose_at == "end":
        at = index[-1]
    elif pose_at == "deepest-tilt":
        at = index[int(np.argmin(traj.cup_axis[index, 2]))]
    elif pose_at == "upright":
        upright = np.flatnonzero(traj.cup_axis[index, 2] >= np.cos(np.radians(UPRIGHT_DEG)))
        at = index[upright[0]] if len(upright) else index[-1]
    else:
        raise ValueError(f"pose_at is {pose_at!r}; allowed: 'end', 'deepest-tilt', 'upright'")
    bottom = traj.cup_pos[at]
    top = bottom + traj.cup_height_m * traj.cup_axis[at]
    vectors = {"e1": bottom - traj.target_pos, "e2": top - traj.target_pos, "e3": top - bottom}
    out: dict[str, float] = {}
    for key, names in POINT_ROWS.items():
        for name, value in zip(names, vectors[key], strict=True):
            out[name] = float(value)
    twist = traj.cup_twist[inside]
    out["min-trans-velocity"] = float(twist[:, :3].min())
    out["max-trans-velocity"] = float(twist[:, :3].max())
    out["min-rot-velocity"] = float(twist[:, 3:].min())
    out["max-rot-velocity"] = float(twist[:, 3:].max())
    still = (np.abs(twist[:, :3]) <= delta_v).all(axis=1) & (
        np.abs(twist[:, 3:]) <= delta_omega
    ).all(axis=1)
    dt = float(np.median(np.diff(traj.time_s))) if len(traj.time_s) > 1 else 0.0
    out["wait"] = _longest_run(still) * dt
    return out


def _longest_run(flags: np.ndarray) -> int:
    """Length of the longest run of True in a boolean array."""
    padded = np.concatenate([[0], flags.astype(np.int8), [0]])
    edges = np.flatnonzero(np.diff(padded))
    return int((edges[1::2] - edges[::2]).max()) if len(edges) else 0


def episode_row(
    traj: Trajectory,
    segmentation: Segmentation,
    phase_names: Sequence[str],
    context: Mapping[str, Any],
) -> dict[str, Any]:
    """One row of the table: context, outcome, validity and (if segmented) 3 x 14 columns."""
    row: dict[str, Any] = dict(context)
    row["valid"] = segmentation.valid
    row["flag"] = segmentation.reason
    b = segmentation.bounds
    row["task_time_s"] = b[3] - b[0] if b is not None else float("nan")  # lift start -> end
    for index, phase in enumerate(phase_names):
        params: dict[str, float] = {}
        if b is not None:
            start, end = segmentation.phase(index)
            if end > start:  # an off-pattern episode can have an empty phase: NaN columns
                params = phase_parameters(traj, start, end, pose_at=POSE_AT[index])
        for name in PARAMETERS:
            row[f"{phase}/{name}"] = params.get(name, float("nan"))
    return row


def rows_from_store(
    path: str | Path, phase_names: Sequence[str] = PHASES
) -> Iterable[dict[str, Any]]:
    """Feature rows of every episode of an ``cbmc.robots.recording.EpisodeStore``."""
    import json

    from cbmc.robots.recording import EpisodeStore

    store = EpisodeStore(path)
    for name in store.episodes():
        data, attrs = store.read_episode(name)
        obs = data["obs"]
        traj = Trajectory(
            time_s=np.asarray(data["time"], dtype=float),
            cup_pos=np.asarray(obs["cup_pos"], dtype=float),
            cup_axis=quat_to_axis(np.asarray(obs["cup_quat_wxyz"], dtype=float)),
            cup_twist=np.asarray(obs["cup_twist"], dtype=float),
            target_pos=np.asarray(attrs["target_pos_m"], dtype=float),
            cup_height_m=_cup_height(attrs, path, name),
        )
        events = data.get("events", {})
        segmentation = segment(events, float(traj.time_s[-1]))
        result = json.loads(attrs["result"]) if "result" in attrs else {}
        cup_xy = np.asarray(attrs.get("cup_start_xy_m", [np.nan, np.nan]), dtype=float)
        context = {
            "episode": name,
            "participant": attrs.get("participant", ""),
            "condition": attrs.get("condition", ""),
            "fill": float(attrs["fill"]),
            "volume_ml": float(attrs["fill"]) * float(attrs.get("capacity_ml", np.nan)),
            "cup_x_m": float(cup_xy[0]),
            "cup_y_m": float(cup_xy[1]),
            "poured_ml": result.get("poured_ml", np.nan),
            "spilled_ml": result.get("spilled_ml", np.nan),
        }
        yield episode_row(traj, segmentation, phase_names, context)


def write_table(rows: Iterable[Mapping[str, Any]], path: str | Path) -> int:
    """Write rows as CSV (columns of the first row); returns the number of rows."""
    rows = list(rows)
    if not rows:
        raise ValueError("no episodes to write")
    with open(path, "w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    return len(rows)


def _cup_height(attrs: Mapping[str, Any], path: str | Path, name: str) -> float:
    """The recorded container height [m] of an episode (every episode records it)."""
    if "cup_height_m" not in attrs:
        raise TableError(f"{path}: episode {name!r} records no cup_height_m; record it again")
    return float(attrs["cup_height_m"])
