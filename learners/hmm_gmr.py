"""The classic HMM + GMR baseline of paper 004: the same tilt-rate skill as
``cbmc.learners.tilt_gmr.TiltRateGMR`` with means that do not depend on the task parameter
(``PHMM(n_params=0)``) and the paper's five states. The comparison paper 004 makes: it needs
more components and more demonstrations, and it cannot tell a fuller container's F/T in one
phase of the pour from an emptier one's in another."""

from __future__ import annotations

from typing import Any

from cbmc.learners.tilt_gmr import TiltRateGMR


class HMMTiltRateGMR(TiltRateGMR):
    """``TiltRateGMR`` with ``parametric=False`` and, by default, 5 states."""

    def __init__(self, n_states: int | tuple[int, ...] = 5, **params: Any) -> None:
        super().__init__(n_states=n_states, parametric=False, **params)
