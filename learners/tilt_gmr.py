"""Paper 004's skill as a streamed learner: the tilt rate regressed from the wrist F/T.

``TiltRateGMR`` is fitted on pours of a sequence data set (``cbmc.learners.sequence_set``,
one drink each). Each pour is encoded from the moment its tilt begins (the data set's rest
before it would teach "at rest, stay at rest") as [features of the F/T; omega] at the data
set's rate (60 Hz): the F/T low-passed the same way in fitting and online (first order,
``smoothing_s``), read as ``features`` that do not depend on how the hand turned the cup
about its axis (``ft_features``; by default the force's magnitude, what the hand holds, and
the F/T's own tilt); ``omega`` [rad/s] the cup's tilt rate. With ``parametric=True`` the
model is paper 004's PHMM, its means linear in theta = |F| at rest before the pour [N]
(what the held container weighs: the initial F/T reading, eqs. 1-2; one number, as the six
readings at rest all scale with the held mass); with ``False`` the classic HMM
(``cbmc.learners.hmm_gmr``). ``n_states`` a tuple: the number of states chosen by BIC, as
the paper does.

Choices measured in closed loop on paper 002's cup (issue 15's note has the runs):
- Diagonal covariances (``covariance="diag"``). GMR (eqs. 3-5) then gives each state's mean
  command weighted by the forward variable. With full covariances the within-state
  regression of omega on an F/T that changes only when the cup moves has a resting fixed
  point (the cup stopped at 6 degrees and never poured), and a pouring state stretched
  along its own trend (weight falling as the tilt grows) explained a pour far beyond the
  demonstrated one, so the tilt back never came (all the liquid out).
- The force's magnitude and the F/T's tilt. With the force alone the forward variable
  moved through the tilting states by their durations only, and a slow state before the
  onset could hold the cup short of it (a drink timed out); with the torque across the
  axis as well, the robot's own tilt profile decided when the states changed (drinks of
  40-200 ml, phases that timed out). Theta carries the fill.

Two options beside the paper (measured in ``cbmc evaluate --learner phmm``'s condition
``phmm-force-aligned``, with the force's magnitude as the only feature; docs/results.md,
"Paper 004"):
- ``align_back``: EM starts with each pour's tilt back (its first rate below ``BACK_RAD_S``)
  as the last state and the samples before it cut into K - 1 parts. Cut into K equal parts,
  EM ends with a state that mixes the end of the pour with the first of the tilt back; its
  mean command is a slow tilt back, which in closed loop stops the stream before the cup is
  jerked back.
- ``clip_inputs``: the forward variable reads the features clipped to the range of its
  states' means (``cbmc.learners.phmm.StreamedGMR``): a weight that falls past the
  demonstrated one reaches the tilt back instead of a wider state's tail holding the cup.

Online, in each phase that streams parameters on its ``channel`` (the drinks of
``motionframes/pour-drinks.yaml``): the first ``theta_window_s`` hold the cup upright and
read theta, then every update advances the HMM's forward variable with the filtered
features (``cbmc.learners.phmm.StreamedGMR``) and regresses omega. The commanded tilt alpha
is omega integrated; it becomes bounds that pass through the QP (the tilt rows, the lip
rows, the rotational velocity limits: ``cbmc.learners.tilt_stream.TiltStream``) and the
phase's wait: long while the drink runs; short once the forward variable has reached the
tilt back (the state of the most negative mean command) or a later one (weight >=
``done_weight``) and alpha is back upright, so the phase ends.

The container's height and lip radius come with the context (``cup_height_m``,
``lip_radius_m``: the robot knows what it holds). Plain numpy.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from cbmc.learners.base import Sensors, StreamedValue, sensor
from cbmc.learners.phmm import PHMM, StreamedGMR
from cbmc.learners.sequence_set import Pour
from cbmc.learners.tilt_stream import TiltStream

FT_CHANNELS = ("fx_n", "fy_n", "fz_n", "tx_nm", "ty_nm", "tz_nm")
COMMAND = "angular_velocity_rad_s"
ONSET_RAD_S = 0.05  # a pour's encoding starts where its tilt rate first exceeds this
BACK_RAD_S = -1.0  # a tilt rate below this: the demonstrator's tilt back has begun


FEATURES = ("force_n", "tilt_rad", "torque_nm")
"""What the model can read of the wrist F/T (``ft_features``)."""


def ft_features(ft: np.ndarray, names: Sequence[str] = FEATURES) -> np.ndarray:
    """(..., len(names)) features of (..., 6) wrist F/T [f; tau] in the cup's axes:
    ``force_n`` the force's magnitude [N] (what the hand holds: it falls as the liquid
    leaves), ``tilt_rad`` the angle between the force and the cup's axis (the tilt as the
    F/T sees it), ``torque_nm`` the torque across the axis [N m] (where the liquid's weight
    acts). None depends on how the hand turned the cup about its axis, which differs
    between a demonstrator's hand and the controller's: raw x and y parts would not carry
    over."""
    ft = np.asarray(ft, dtype=float)
    across = np.hypot(ft[..., 0], ft[..., 1])
    every = {
        "force_n": lambda: np.sqrt(across**2 + ft[..., 2] ** 2),
        "tilt_rad": lambda: np.arctan2(across, ft[..., 2]),
        "torque_nm": lambda: np.hypot(ft[..., 3], ft[..., 4]),
    }
    unknown = [n for n in names if n not in every]
    if unknown:
        raise ValueError(f"unknown F/T features {unknown}; known: {', '.join(FEATURES)}")
    return np.stack([every[n]() for n in names], axis=-1)


_SAMPLE_FEATURES = {  # ft_features of one sample, on floats (the 60 Hz loop's path)
    "force_n": lambda fx, fy, fz, tx, ty: math.sqrt(fx * fx + fy * fy + fz * fz),
    "tilt_rad": lambda fx, fy, fz, tx, ty: math.atan2(math.hypot(fx, fy), fz),
    "torque_nm": lambda fx, fy, fz, tx, ty: math.hypot(tx, ty),
}
assert set(_SAMPLE_FEATURES) == set(FEATURES)


def low_pass(samples: np.ndarray, rate_hz: float, smoothing_s: float) -> np.ndarray:
    """First-order low-pass along axis 0 (time constant ``smoothing_s`` [s], 0: none),
    started at the first sample: the filter ``TiltRateGMR`` runs online."""
    if smoothing_s <= 0.0:
        return np.asarray(samples, dtype=float).copy()
    keep = math.exp(-1.0 / (rate_hz * smoothing_s))
    out = np.empty_like(np.asarray(samples, dtype=float))
    state = np.asarray(samples[0], dtype=float)
    for t, sample in enumerate(samples):
        state = keep * state + (1.0 - keep) * sample
        out[t] = state
    return out


class TiltRateGMR:
    """PHMM (or classic HMM) + GMR tilt-rate skill from the wrist F/T (see the module)."""

    align_back = False  # class defaults: a learner saved before these options loads as it ran
    clip_inputs = False

    def __init__(
        self,
        n_states: int | tuple[int, ...] = (2, 3, 4, 5),
        parametric: bool = True,
        channel: str = "tilt",
        rate_hz: float = 60.0,
        smoothing_s: float = 0.1,
        theta_window_s: float = 0.25,
        tolerance_m: float = 0.002,
        rate_margin_rad_s: float = 0.2,
        lip_short_m: float = 0.025,
        done_weight: float = 0.9,
        done_tilt_rad: float = math.radians(3.0),
        reg: float = 1e-3,
        ridge: float = 1e-2,
        covariance: str = "diag",
        features: tuple[str, ...] = ("force_n", "tilt_rad"),
        align_back: bool = False,
        clip_inputs: bool = False,
    ) -> None:
        self.n_states, self.parametric, self.channel = n_states, parametric, channel
        self.rate_hz, self.smoothing_s, self.theta_window_s = rate_hz, smoothing_s, theta_window_s
        self.tolerance_m, self.rate_margin_rad_s = tolerance_m, rate_margin_rad_s
        self.lip_short_m, self.done_weight, self.done_tilt_rad = (
            lip_short_m,
            done_weight,
            done_tilt_rad,
        )
        self.reg, self.ridge, self.covariance = reg, ridge, covariance
        self.features = tuple(features)
        ft_features(np.zeros(6), self.features)  # unknown names: ValueError now
        self.align_back, self.clip_inputs = align_back, clip_inputs
        self._phase: str | None = None

    # -- fitting ---------------------------------------------------------------------------
    def encode(self, pour: Pour) -> tuple[np.ndarray, np.ndarray]:
        """One pour as the model sees it: (T, len(features) + 1) [features of the filtered
        F/T; omega] from the tilt's start, and theta (P,) (none for the classic HMM)."""
        ft = np.column_stack([pour.channel(c) for c in FT_CHANNELS]).astype(float)
        ft = low_pass(ft, self.rate_hz, self.smoothing_s)
        window = max(1, round(self.theta_window_s * self.rate_hz))
        theta = np.array([np.linalg.norm(ft[:window, :3], axis=1).mean()])
        omega = pour.channel(COMMAND).astype(float)
        moving = np.flatnonzero(omega > ONSET_RAD_S)
        start = int(moving[0]) if moving.size else 0  # the skill starts with the tilt
        data = np.column_stack([ft_features(ft, self.features), omega])[start:]
        return data, theta if self.parametric else np.zeros(0)

    def fit(self, sequences: Sequence[Pour]) -> TiltRateGMR:
        """EM on the pours (each one drink); ``n_states`` a tuple: the BIC's choice."""
        if not sequences:
            raise ValueError("fit needs at least one pour")
        rates = {float(p.attrs.get("rate_hz", self.rate_hz)) for p in sequences}
        if rates - {self.rate_hz}:
            raise ValueError(f"pours at {sorted(rates)} Hz; this learner runs at {self.rate_hz}")
        encoded = [self.encode(p) for p in sequences]
        data, thetas = [e[0] for e in encoded], [e[1] for e in encoded]
        p = 1 if self.parametric else 0
        choices = self.n_states if isinstance(self.n_states, tuple) else (self.n_states,)
        self.bic_: dict[int, float] = {}
        best: PHMM | None = None
        last = [self._back_start(d) for d in data] if self.align_back else None
        for k in choices:
            model = PHMM(k, p, self.reg, self.ridge, covariance=self.covariance)
            model = model.fit(data, thetas, last)
            self.bic_[k] = model.bic(data, thetas)
            if best is None or self.bic_[k] < self.bic_[best.n_states]:
                best = model
        assert best is not None
        self.model_ = best
        # the tilt back: the state whose mean command turns the cup back fastest
        self.back_state_ = int(np.argmin(best.means(self._theta_mid(thetas))[:, -1]))
        self.demonstrations_ = [p.name for p in sequences]
        return self

    @staticmethod
    def _back_start(data: np.ndarray) -> int:
        """Where an encoded pour's tilt back begins (its first rate below ``BACK_RAD_S``)."""
        back = np.flatnonzero(data[:, -1] < BACK_RAD_S)
        if not back.size:
            raise ValueError("align_back: a pour without a tilt back (no rate below -1 rad/s)")
        return int(back[0])

    def _theta_mid(self, thetas: list[np.ndarray]) -> np.ndarray | None:
        return np.mean(thetas, axis=0) if self.parametric else None

    def fit_report(self) -> list[dict[str, Any]]:
        """The model chosen, its BIC per number of states and what it was fitted on."""
        return [
            {
                "model": "PHMM" if self.parametric else "HMM",
                "n_states": self.model_.n_states,
                "bic": {str(k): round(v, 1) for k, v in self.bic_.items()},
                "pours": list(self.demonstrations_),
            }
        ]

    # -- streaming -------------------------------------------------------------------------
    def reset(self, context: Mapping[str, float]) -> None:
        """A new episode: the held container's height and lip radius [m] from ``context``."""
        missing = [k for k in ("cup_height_m", "lip_radius_m") if k not in context]
        if missing:
            raise ValueError(f"the context must give {', '.join(missing)}")
        self._h, self._r = float(context["cup_height_m"]), float(context["lip_radius_m"])
        self._phase = None

    def begin_phase(self, name: str, streamed: Mapping[str, str]) -> None:
        """A phase begins: it is a drink if it streams parameters on this channel."""
        self._stream = TiltStream(
            self._h, self._r, self.tolerance_m, self.rate_margin_rad_s, self.lip_short_m
        )
        self._phase = name if self._stream.begin(name, streamed, self.channel) else None
        self._feature_fns = [_SAMPLE_FEATURES[n] for n in self.features]
        self._filtered: list[float] | None = None
        self._keep = math.exp(-1.0 / (self.rate_hz * self.smoothing_s)) if self.smoothing_s else 0.0
        self._window: list[np.ndarray] = []
        self._gmr: StreamedGMR | None = None
        self.weights_ = np.zeros(0)

    def update(self, sensors: Sensors) -> dict[str, StreamedValue]:
        if self._phase is None:
            return {}
        raw = np.asarray(sensor(sensors, "wrist_ft"), dtype=float).tolist()
        rotation = np.asarray(sensor(sensors, "cup_rotation"), dtype=float)
        self._stream.observe_axis(rotation[:, 2].tolist())
        if not math.isfinite(sum(raw)):
            return {}  # a broken sample (NaN, inf): hold the last values
        if self._filtered is None:
            self._filtered = raw
        else:
            keep = self._keep
            self._filtered = [
                keep * y + (1.0 - keep) * u for y, u in zip(self._filtered, raw, strict=True)
            ]
        if self._gmr is None:
            self._window.append(self._filtered)
            if len(self._window) < max(1, round(self.theta_window_s * self.rate_hz)):
                return self._stream.values()
            self._start_regression()
        fx, fy, fz, tx, ty, _ = self._filtered
        f = np.array([fn(fx, fy, fz, tx, ty) for fn in self._feature_fns])
        h = self._gmr.weights(f)
        alpha = self._stream.advance(float(self._gmr.predict(f, h)[0]), 1.0 / self.rate_hz)
        self.weights_ = h
        if h[self.back_state_ :].sum() >= self.done_weight and alpha <= self.done_tilt_rad:
            self._stream.done = True
        return self._stream.values()

    def _start_regression(self) -> None:
        window = np.array(self._window)
        theta = (
            np.array([np.linalg.norm(window[:, :3], axis=1).mean()]) if self.parametric else None
        )
        self.theta_ = theta
        # the forward variable starts with the tilt, as the encoding of the pours does
        n = len(self.features)
        self._gmr = self.model_.regressor(theta, range(n), [n], self.clip_inputs)
