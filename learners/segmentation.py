"""Segment a recorded pouring episode into paper 002's three phases (Sec. IV-B).

From the event intervals (lift, leaving) of one episode:

1. lift start -> first leaving start (move above the target, tilt down),
2. first leaving start -> last leaving end (liquid leaving the cup),
3. last leaving end -> lift end (tilt back, set down; the end of the recording if the cup
   was never set down).

An episode that does not match the pattern is kept, with ``valid`` False and the reason.
This module owns paper 002's pattern lift < rotation < leaving, read as: the cup was lifted,
it was rotating at some moment after the lift began and before liquid first left, and
liquid left while it was lifted. (A rotation that begins a few ms before the geometric lift
detector fires and goes on while lifted counts: a controller tilts and lifts at once.)
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

PHASES = ("move-above", "pour", "tilt-back")


@dataclass(frozen=True)
class Segmentation:
    """Phase boundaries [s] (``bounds[i]`` to ``bounds[i + 1]`` is phase i) and validity."""

    bounds: tuple[float, float, float, float] | None
    valid: bool
    reason: str = ""

    def phase(self, index: int) -> tuple[float, float]:
        if self.bounds is None:
            raise ValueError(f"no phases: {self.reason}")
        return self.bounds[index], self.bounds[index + 1]


def _rows(events: Mapping[str, np.ndarray], name: str) -> np.ndarray:
    rows = np.asarray(events.get(name, np.zeros((0, 2))), dtype=float).reshape(-1, 2)
    return rows[np.argsort(rows[:, 0])] if len(rows) else rows


def segment(events: Mapping[str, np.ndarray], end_time_s: float) -> Segmentation:
    """Phases from event rows {name: (n, 2) [start, end] (NaN end: open)}; ``end_time_s``
    closes whatever is still open."""
    lift, leaving = _rows(events, "lift"), _rows(events, "leaving")
    rotation = _rows(events, "rotation")
    if not len(lift):
        return Segmentation(None, False, "the cup was never lifted")
    if not len(leaving):
        return Segmentation(None, False, "no liquid left the cup")
    lift_start = lift[0, 0]
    lift_end = lift[0, 1] if np.isfinite(lift[0, 1]) else end_time_s
    first_leave = leaving[0, 0]
    ends = np.where(np.isfinite(leaving[:, 1]), leaving[:, 1], end_time_s)
    last_leave_end = float(ends.max())
    if first_leave < lift_start:
        return Segmentation(None, False, "liquid left the cup before it was lifted")
    if first_leave > lift_end:
        return Segmentation(None, False, "liquid left the cup only after it was set down")
    bounds = (float(lift_start), float(first_leave), min(last_leave_end, lift_end), float(lift_end))
    rotation_ends = np.where(np.isfinite(rotation[:, 1]), rotation[:, 1], np.inf)
    rotated = (rotation[:, 0] < first_leave) & (rotation_ends > lift_start)
    if not rotated.any():
        return Segmentation(bounds, False, "no rotation between lift and leaving")
    if last_leave_end > lift_end:
        return Segmentation(bounds, False, "liquid left the cup after it was set down")
    if len(lift) > 1 and lift[1, 0] < last_leave_end:
        return Segmentation(bounds, False, "the cup was set down while pouring")
    return Segmentation(bounds, True)
