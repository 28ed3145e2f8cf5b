"""Command-line argument types that check a value where it enters, before any work starts.

Each is an ``argparse`` ``type=``: it returns the parsed value or raises
``argparse.ArgumentTypeError`` with what is allowed, which the CLI prints as one line with
exit status 2. Output paths are checked too (their folder exists and is writable), so an
episode is never run only to find that its result cannot be written.
"""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path

MAX_DURATION_S = 86_400.0
"""The longest time limit a command accepts [s] (a day of simulated time)."""


def _number(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return value


def _integer(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None


def fraction(text: str) -> float:
    """A fraction in [0, 1], e.g. the cup's fill."""
    value = _number(text)
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"{text} is outside [0, 1] (a fraction)")
    return value


def share(text: str) -> float:
    """A share strictly between 0 and 1, e.g. the LSTM skill's ``finish_share``."""
    value = _number(text)
    if not 0.0 < value < 1.0:
        raise argparse.ArgumentTypeError(f"{text} is outside (0, 1) (a share, ends excluded)")
    return value


def learning_rate(text: str) -> float:
    """A learning rate in (0, 1] (GiP's fine-tuning: paper 000 uses 1e-4)."""
    value = _number(text)
    if not 0.0 < value <= 1.0:
        raise argparse.ArgumentTypeError(f"{text} is outside (0, 1] (a learning rate)")
    return value


def seed(text: str) -> int:
    """A random seed: a whole number >= 0."""
    value = _integer(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"{text} is negative (a seed is >= 0)")
    return value


def count(text: str) -> int:
    """A whole number >= 1 (episodes, workers)."""
    value = _integer(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text} is below 1 (a count is >= 1)")
    return value


def duration_s(text: str) -> float:
    """A time limit [s] in (0, MAX_DURATION_S]."""
    value = _number(text)
    if not 0.0 < value <= MAX_DURATION_S:
        raise argparse.ArgumentTypeError(
            f"{text} s is outside (0, {MAX_DURATION_S:g}] s (a time limit)"
        )
    return value


def rate_hz(text: str) -> float:
    """A sampling rate [Hz] in (0, 1000] (the plant steps at 1 kHz)."""
    value = _number(text)
    if not 0.0 < value <= 1000.0:
        raise argparse.ArgumentTypeError(f"{text} Hz is outside (0, 1000] Hz (a sampling rate)")
    return value


def existing_file(text: str) -> Path:
    """A file that exists and can be read."""
    path = Path(text)
    if not path.exists():
        raise argparse.ArgumentTypeError(f"{text}: no such file")
    if not path.is_file():
        raise argparse.ArgumentTypeError(f"{text}: not a file")
    if not os.access(path, os.R_OK):
        raise argparse.ArgumentTypeError(f"{text}: not readable")
    return path


def _writable_folder(folder: Path, text: str) -> None:
    if not folder.is_dir():
        raise argparse.ArgumentTypeError(f"{text}: the folder {folder} does not exist")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise argparse.ArgumentTypeError(f"{text}: the folder {folder} is not writable")


def output_file(text: str) -> Path:
    """A file to write: not a folder, in a folder that exists and is writable."""
    path = Path(text)
    if not text or path.is_dir():
        raise argparse.ArgumentTypeError(f"{text!r} is a folder, not a file name")
    _writable_folder(path.parent, text)
    if path.exists() and not os.access(path, os.W_OK):
        raise argparse.ArgumentTypeError(f"{text}: not writable")
    return path


def optional_output_file(text: str) -> Path | None:
    """``output_file``, or None for '' (write none)."""
    return output_file(text) if text else None


def output_folder(text: str) -> Path:
    """A folder to write into (made if missing): not a file, under a writable folder."""
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(f"{text}: is a file, not a folder")
    existing = path
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir() or not os.access(existing, os.W_OK | os.X_OK):
        raise argparse.ArgumentTypeError(f"{text}: the folder {existing} is not writable")
    return path


def cup_position(text: str) -> tuple[float, float]:
    """A cup start ``X,Y`` [m] inside the region the demonstrations and the evaluation draw
    from (``cbmc.robots.scene.START_REGION``), where the arm reaches it upright."""
    from cbmc.robots.scene import START_REGION

    parts = text.split(",")
    if len(parts) != 2:
        raise argparse.ArgumentTypeError(f"{text!r} is not X,Y (two numbers [m])")
    x, y = (_number(part.strip()) for part in parts)
    (x0, y0), (x1, y1) = START_REGION
    if not (x0 <= x <= x1 and y0 <= y <= y1):
        raise argparse.ArgumentTypeError(
            f"({x:g}, {y:g}) m is outside the start region x in [{x0:g}, {x1:g}] m, "
            f"y in [{y0:g}, {y1:g}] m"
        )
    return x, y


def grasp(text: str) -> str:
    """A grasp of ``cbmc.robots.scene.GRASPS``: where the hand holds the container from."""
    from cbmc.robots.scene import GRASPS

    if text not in GRASPS:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a grasp (choose from {', '.join(sorted(GRASPS))})"
        )
    return text
