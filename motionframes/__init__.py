"""Declarative motion-frame files (YAML) and their JSON Schema, installed as package data.

This folder holds files only; ``directory()`` tells code where they are installed.
"""

from __future__ import annotations

from importlib.resources import files
from importlib.resources.abc import Traversable


def directory() -> Traversable:
    """The installed folder of the shipped motion-frame files."""
    return files(__name__)
