"""The shipped data of cbmc, installed as package data (``cbmc.data``).

This folder holds files only; ``demos_table()``, ``sequence_set()``, ``drinks_set()`` and
``turntable_table()`` tell code where the default demonstration feature tables and the
sequence data sets are installed, wherever cbmc was installed from.
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path


def sequence_set() -> Path:
    """The sequence data set, ``sequences.h5``: 60 Hz pours into the glass (this folder's
    README; read it with ``cbmc.learners.sequence_set.read_sequence_set``)."""
    return Path(str(files(__name__) / "sequences.h5"))


def drinks_set() -> Path:
    """Paper 004's drinks, ``drinks.h5``: four-drink sequences, each drink in a fresh glass,
    in the sequence data set's format (60 Hz; this folder's README)."""
    return Path(str(files(__name__) / "drinks.h5"))


def demos_table() -> Path:
    """The default demonstration feature table, ``demos.csv`` (see this folder's README)."""
    # pip installs wheels unpacked, so the resource is a file on disk
    return Path(str(files(__name__) / "demos.csv"))


def turntable_table() -> Path:
    """Paper 003's demonstrations onto the turntable, ``turntable.csv``: a row per pour,
    successes and failures with their penalties and the parameter the demonstrator would
    change (this folder's README; ``cbmc.runner.turntable_demos.read_rows``)."""
    return Path(str(files(__name__) / "turntable.csv"))
