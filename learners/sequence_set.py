"""The sequence data set: one record per pour at a fixed rate, the file streamed learners
learn from (paper 000's pours: 60 Hz, [theta, omega, v] with the setting h, kappa, v_initial,
v_desired; paper 004's force-torque).

A compressed HDF5 file (``FORMAT``). Root attributes: ``format``, ``rate_hz``, ``channels``,
``truth_channels``, ``liquid``, ``density_kg_m3`` and how it was made. One group per pour
under ``pours/``, named after its episode (and drink), with

- ``steps`` (T, len(CHANNELS)) float32: what the robot sensed, from 0.5 s before the tilt
  begins until the cup is back upright and the scale has settled (``CHANNELS``);
- ``truth`` (T, len(TRUTH_CHANNELS)) float32: the particle bookkeeping on the same grid,
  for evaluation only;
- attributes: the setting (``container``, ``h_m``, ``kappa_1_m`` = 2 / d, ``v_initial_ml``,
  ``v_desired_ml``; ``glass_before_ml``: what earlier drinks left in the glass), who poured
  it (``participant``, ``style``: ``paper000`` single pours or ``paper004`` drinks in a row,
  ``drink``, ``drinks``), the episode it comes from, and the outcome (``poured_ml``,
  ``spilled_ml``, ``scale_ml``).

``write_sequence_set`` and ``read_sequence_set`` are the one owner of this layout;
``cbmc.runner.sequence_export`` makes the file from recorded demonstrations. Plain numpy and
h5py.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import h5py
import numpy as np

FORMAT = "cbmc-sequences-1"
CHANNELS = (
    "time_s",  # from the pour's first sample [s]
    "tilt_rad",  # the cup's axis from world up (theta)
    "angular_velocity_rad_s",  # d tilt / dt, + while tilting further (omega)
    "fx_n",  # wrist F/T as recorded: the hand on the cup, cup axes, noise and bias
    "fy_n",
    "fz_n",
    "tx_nm",
    "ty_nm",
    "tz_nm",
    "scale_ml",  # the scale under the glass, tared at the pour's start, as volume (v_t)
)
TRUTH_CHANNELS = (
    "poured_ml",  # into the glass since the pour's start (particles counted)
    "spilled_ml",  # beside it since the pour's start
    "in_cup_ml",  # left in the pouring container
    "in_flight_ml",  # in the air
)
SETTING = ("container", "h_m", "kappa_1_m", "v_initial_ml", "v_desired_ml")


class SequenceSetError(ValueError):
    """A file is not a sequence data set (the message names it)."""


@dataclass(frozen=True)
class Pour:
    """One pour of the data set (see the module docstring)."""

    name: str
    attrs: dict[str, Any]
    steps: np.ndarray  # (T, len(CHANNELS)) float32
    truth: np.ndarray  # (T, len(TRUTH_CHANNELS)) float32

    def channel(self, name: str) -> np.ndarray:
        """One column of ``steps`` or ``truth`` by name."""
        if name in CHANNELS:
            return self.steps[:, CHANNELS.index(name)]
        if name in TRUTH_CHANNELS:
            return self.truth[:, TRUTH_CHANNELS.index(name)]
        raise KeyError(f"no channel {name!r}; channels: {', '.join(CHANNELS + TRUTH_CHANNELS)}")


@dataclass(frozen=True)
class SequenceSet:
    path: Path
    attrs: dict[str, Any]
    pours: list[Pour]

    @property
    def rate_hz(self) -> float:
        return float(self.attrs["rate_hz"])

    @property
    def containers(self) -> list[str]:
        return sorted({str(p.attrs["container"]) for p in self.pours})


def write_sequence_set(path: str | Path, pours: Iterable[Pour], attrs: Mapping[str, Any]) -> int:
    """Write the pours to ``path`` (via a temporary file: a killed run leaves no half
    file); returns how many. ``attrs`` must give ``rate_hz``."""
    path = Path(path)
    temporary = path.with_name(path.name + ".tmp")
    count = 0
    with h5py.File(temporary, "w") as f:
        f.attrs.update({k: v for k, v in attrs.items() if v is not None})
        f.attrs["format"] = FORMAT
        f.attrs["channels"] = list(CHANNELS)
        f.attrs["truth_channels"] = list(TRUTH_CHANNELS)
        group = f.create_group("pours")
        for pour in pours:
            record = group.create_group(pour.name)
            for key, values, width in (
                ("steps", pour.steps, len(CHANNELS)),
                ("truth", pour.truth, len(TRUTH_CHANNELS)),
            ):
                values = np.asarray(values, dtype=np.float32)
                if values.ndim != 2 or values.shape[1] != width:
                    raise ValueError(f"pour {pour.name!r}: {key} must be (T, {width})")
                record.create_dataset(
                    key, data=values, compression="gzip", compression_opts=9, shuffle=True
                )
            record.attrs.update(pour.attrs)
            count += 1
    os.replace(temporary, path)
    return count


def read_sequence_set(path: str | Path) -> SequenceSet:
    """The whole data set (it is small: a few MB)."""
    path = Path(path)
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise SequenceSetError(f"{path}: not a sequence data set ({exc})") from None
    with f:
        if f.attrs.get("format") != FORMAT or "pours" not in f:
            raise SequenceSetError(
                f"{path}: not a sequence data set (format {f.attrs.get('format')!r}, "
                f"expected {FORMAT!r}; make one with `cbmc demos sequences`)"
            )
        pours = [
            Pour(name, dict(g.attrs), np.asarray(g["steps"]), np.asarray(g["truth"]))
            for name, g in f["pours"].items()
        ]
        return SequenceSet(path, dict(f.attrs), pours)


def sequence_set_info(path: str | Path) -> dict[str, Any]:
    """``cbmc demos info``: how many pours (``episodes``), from which containers, at what
    rate, with which per-step channels (the ground truth's under ``truth/``)."""
    data = read_sequence_set(path)
    return {
        "episodes": len(data.pours),
        "containers": data.containers,
        "rate_hz": data.rate_hz,
        "channels": list(CHANNELS) + [f"truth/{c}" for c in TRUTH_CHANNELS],
    }
