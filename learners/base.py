"""The interfaces every learner offers (docs/learners.md).

A learner is fitted on a ``FeatureTable`` and, for a context (the environment variables of
one situation), returns an interval (lower, upper) for every goal variable it knows, named
like the motion frame's parameters (``<phase>/<parameter>``). Static learners (random
forest, interquartile ranges, later the SVM search) decide all bounds before the episode
starts (``BoundLearner``); streamed learners (PHMM-GMR, LSTM, Q-matrix) recompute them while
it runs (``StreamedLearner``: ``reset(context)`` at the start, then ``update(sensors)`` at
``rate_hz``). Learners follow scikit-learn's conventions: plain constructor parameters,
``fit`` returns self, picklable (joblib) and they report their own goodness of fit. Plain
numbers, arrays and dataclasses in and out: this package never imports cbmc's core.
"""

from __future__ import annotations

import os
import secrets
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

from cbmc.learners.table import FeatureTable

Interval = tuple[float, float]

StreamedValue = Interval | float
"""What a streamed learner gives a parameter: (lower, upper) for a constraint [m], one number
for a velocity limit [m/s, rad/s] or a wait [s] (as ``frame.bind`` takes them)."""

Sensors = Mapping[str, float | np.ndarray]
"""One sample of the sensors: name -> a number or an array, SI units; ``time_s`` [s since
the episode began] always, the rest as the runner names them (e.g. the columns of the
per-step sensor sequences a learner is fitted on: ``tilt_rad``, ``volume_out_ml``, ...)."""


def sensor(sensors: Sensors | Any, name: str) -> Any:
    """One signal of a sensor sample by name: from the plant's ``Sensors`` record (the
    runner's loop passes its attributes: ``wrist_ft``, ``cup_rotation``, ...) or from a
    mapping (a replayed sequence, a test)."""
    return getattr(sensors, name) if hasattr(sensors, name) else sensors[name]


@runtime_checkable
class BoundLearner(Protocol):
    """Fitted on demonstrations; bounds for a context."""

    def fit(self, table: FeatureTable) -> BoundLearner: ...

    def predict_bounds(self, context: Mapping[str, float]) -> dict[str, Interval]: ...

    def fit_report(self) -> list[dict[str, Any]]: ...


@runtime_checkable
class StreamedLearner(Protocol):
    """Fitted on demonstrations as per-step sequences (plain arrays / dataclasses: one per
    demonstration, its context and its sensors on a time grid); recomputes bounds while an
    episode runs.

    The runner calls ``reset(context)`` before the episode, then ``update(sensors)`` every
    1 / ``rate_hz`` seconds (at most the control rate, 1 kHz), and holds the values between
    updates. ``update`` returns ``{parameter name: value}`` (``StreamedValue``; velocity
    limits and the wait included), names as the frame's (``<phase>/<parameter>``); it may
    name parameters of any phase, the running phase's are applied (``PhaseBounds.update``).
    It must be quick (it runs inside the control loop) and never raise for a sensor value
    (give no value instead: a name left out keeps its last value). Optionally
    ``begin_phase(name, streamed)``: called when a phase begins, with its name and its
    streamed parameters (``{parameter name: channel}``), before that phase's first
    ``update`` (which follows at once)."""

    rate_hz: float
    """How often ``update`` is called [Hz]."""

    def fit(self, sequences: Sequence[Any]) -> StreamedLearner: ...

    def reset(self, context: Mapping[str, float]) -> None: ...

    def update(self, sensors: Sensors) -> dict[str, StreamedValue]: ...


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """A temporary path beside ``path`` to write in the block; when the block ends without an
    error it is synced and renamed over ``path`` (and the rename synced), otherwise removed.
    A kill leaves the old file or the new one, never a part of one; a leftover temporary
    file is named ``.<name>.<pid>.<random>.tmp``."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp")
    try:
        yield tmp
        with open(tmp, "rb+") as handle:
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    folder = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(folder)  # the rename itself survives a power cut
    finally:
        os.close(folder)


def save_learner(learner: BoundLearner | StreamedLearner, path: str | Path) -> None:
    """Persist a fitted learner (joblib, compressed), atomically (``atomic_path``)."""
    import joblib

    with atomic_path(path) as tmp:
        joblib.dump(learner, tmp, compress=3)


def load_learner(path: str | Path) -> BoundLearner | StreamedLearner:
    """A learner saved by ``save_learner``; raises ``ValueError`` for anything else."""
    import joblib

    try:
        learner = joblib.load(path)
    except FileNotFoundError:
        raise
    except Exception as exc:  # joblib/pickle raise many kinds for a file of another sort
        raise ValueError(f"{path}: not a saved learner ({exc})") from exc
    if not isinstance(learner, (BoundLearner, StreamedLearner)):
        raise ValueError(f"{path}: holds a {type(learner).__name__}, not a learner")
    return learner
