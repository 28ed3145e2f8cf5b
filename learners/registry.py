"""Learners by the names the command line uses (its ``--learner`` choices come from here).

A name maps to ``"module:Class"`` and the class is imported only when a learner is made, so
listing the names (the CLI does, at start) costs no scikit-learn import.
"""

from __future__ import annotations

from importlib import import_module

from cbmc.learners.base import BoundLearner

LEARNERS: dict[str, str] = {
    "rf": "cbmc.learners.random_forest:RandomForestBounds",
    "fixed": "cbmc.learners.interquartile:InterquartileBounds",
}
"""Static learners: name -> where its class lives."""

CAMPAIGN_LEARNERS = tuple(name for name in LEARNERS if name != "fixed")
"""The learners an evaluation compares (``fixed`` is the evaluation's own baseline)."""

STREAMED_LEARNERS: dict[str, str] = {
    "phmm": "cbmc.learners.tilt_gmr:TiltRateGMR",
    "hmm-gmr": "cbmc.learners.hmm_gmr:HMMTiltRateGMR",
    "lstm": "cbmc.learners.lstm_skill:PouringLSTM",
    "constant-velocity": "cbmc.learners.constant_velocity:ConstantVelocityPour",
    "constant-velocity-slow": "cbmc.learners.constant_velocity:SlowConstantVelocityPour",
}
"""Streamed learners: paper 004's drinks (``cbmc evaluate --learner phmm``), paper 000's
single pours (``--learner lstm``) and its constant-velocity baselines."""


STREAMED_CAMPAIGNS = ("phmm", "hmm-gmr", "lstm")
"""Streamed learners with an evaluation campaign (``cbmc evaluate --learner``)."""


def learner_class(name: str) -> type:
    """The class registered as ``name`` (static or streamed); ``ValueError`` names the
    known ones."""
    where = LEARNERS.get(name) or STREAMED_LEARNERS.get(name)
    if where is None:
        known = ", ".join([*LEARNERS, *STREAMED_LEARNERS])
        raise ValueError(f"unknown learner {name!r}; known: {known}")
    module, _, cls = where.partition(":")
    return getattr(import_module(module), cls)


def make_learner(name: str, **params: object) -> BoundLearner:
    """A fresh, unfitted learner; ``ValueError`` names the known ones."""
    return learner_class(name)(**params)
