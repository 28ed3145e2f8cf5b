"""Errors of the robots package (a leaf: it does not import cbmc)."""

from __future__ import annotations


class RobotModelError(ValueError):
    """A robot or object model was built or queried with values that cannot work."""


class PlantUnstableError(RuntimeError):
    """The physics simulation diverged (MuJoCo reset its state): the episode cannot go on."""
