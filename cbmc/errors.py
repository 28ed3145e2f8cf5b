"""The exceptions a user of cbmc can cause, all under one base class."""

from __future__ import annotations


class CbmcError(Exception):
    """Base class of every error cbmc raises on purpose."""


class ConfigurationError(CbmcError, ValueError):
    """A controller, task or limit was set up with values that cannot work.

    Raised at construction time only; the control loop itself never raises.
    """


class SolverUnavailableError(CbmcError):
    """A QP solver was asked for by a name that is unknown or not installed."""
