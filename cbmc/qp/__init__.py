"""The slack QP of paper 002 eqs. 2-7 and the solver backends that solve it."""

from cbmc.qp.backends import (
    DEFAULT_SOLVER,
    NATIVE_BACKENDS,
    QPBackend,
    SolveOutcome,
    available_solvers,
    make_backend,
)
from cbmc.qp.slack_qp import SlackQP

__all__ = [
    "DEFAULT_SOLVER",
    "NATIVE_BACKENDS",
    "QPBackend",
    "SlackQP",
    "SolveOutcome",
    "available_solvers",
    "make_backend",
]
