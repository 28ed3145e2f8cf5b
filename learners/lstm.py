"""Paper 000's peephole LSTM (1 layer, eqs. 3-8, output eq. 11) in numpy: its weights, a
plain weights file, the cell as written and the fast stepper the control loop runs.

Inputs x_t = [theta_t, v_t, h, kappa, v_initial, v_desired] (eqs. 9-10, ``INPUTS``: the
container's tilt [rad], the volume in the receiving glass from the scale [ml], the
container's height [m] and body curvature 2 / d [1/m], the volume it held before the pour
and the volume wanted [ml]); output omega_t [rad/s], the tilt rate. The inputs are
standardised (``x_mean``, ``x_scale``) and omega scaled (``omega_scale_rad_s``) around the
network, which ``PeepholeCell`` folds into the first layer and the output.

Gates stacked in the order i, f, g, o (rows of ``w``, ``u``, ``b``); the peepholes are
per-unit vectors (``p``: rows i, f, o), as the paper writes them (a diagonal peephole
matrix). Torch is needed only to train (``cbmc.learners.lstm_training``); a weights file
(``save_weights``: ``.npz``, its provenance as JSON inside) loads without it.
"""

from __future__ import annotations

import json
import math
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cbmc.compiled import compile_kernels
from cbmc.learners.base import atomic_path

INPUTS = ("tilt_rad", "scale_ml", "h_m", "kappa_1_m", "v_initial_ml", "v_desired_ml")
"""The network's inputs, in order (eq. 9): the sequence set's channels and setting."""
FORMAT = "cbmc-peephole-lstm-1"


@dataclass(frozen=True)
class PeepholeWeights:
    """One layer of ``hidden`` peephole LSTM units and its output layer (see the module)."""

    w: np.ndarray  # (4H, D) input weights W_i, W_f, W_g, W_o
    u: np.ndarray  # (4H, H) recurrent weights U_*
    b: np.ndarray  # (4H,) biases b_*
    p: np.ndarray  # (3, H) peepholes p_i, p_f, p_o
    w_out: np.ndarray  # (H,) W_omega
    b_out: float  # b_omega
    x_mean: np.ndarray  # (D,) input standardisation: x_std = (x - mean) / scale
    x_scale: np.ndarray  # (D,)
    omega_scale_rad_s: float  # omega = scale * (W_omega y + b_omega)
    provenance: dict[str, Any] = field(default_factory=dict)

    @property
    def hidden(self) -> int:
        return int(self.u.shape[1])

    def __post_init__(self) -> None:
        h, d = self.u.shape[1], self.w.shape[1]
        shapes = {
            "w": (self.w.shape, (4 * h, d)),
            "u": (self.u.shape, (4 * h, h)),
            "b": (self.b.shape, (4 * h,)),
            "p": (self.p.shape, (3, h)),
            "w_out": (self.w_out.shape, (h,)),
            "x_mean": (self.x_mean.shape, (d,)),
            "x_scale": (self.x_scale.shape, (d,)),
        }
        wrong = [f"{k} {got} (expected {want})" for k, (got, want) in shapes.items() if got != want]
        if wrong:
            raise ValueError(f"peephole LSTM weights of the wrong shape: {', '.join(wrong)}")
        arrays = (self.w, self.u, self.b, self.p, self.w_out, self.x_mean, self.x_scale)
        if not all(np.all(np.isfinite(a)) for a in arrays) or not np.all(self.x_scale > 0):
            raise ValueError("peephole LSTM weights must be finite (and the input scales > 0)")


def sigmoid(z: np.ndarray) -> np.ndarray:
    """The logistic function, by tanh (no overflow for large |z|)."""
    return 0.5 * (1.0 + np.tanh(0.5 * z))


def cell_step(
    weights: PeepholeWeights, x_std: np.ndarray, y: np.ndarray, c: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Eqs. 3-8 as written, on a standardised input: (y_t, c_t) from (y_{t-1}, c_{t-1})."""
    h = weights.hidden
    w, u, b, p = weights.w, weights.u, weights.b, weights.p

    def pre(k: int) -> np.ndarray:
        rows = slice(k * h, (k + 1) * h)
        return w[rows] @ x_std + u[rows] @ y + b[rows]

    i = sigmoid(pre(0) + p[0] * c)  # (3)
    f = sigmoid(pre(1) + p[1] * c)  # (4)
    g = np.tanh(pre(2))  # (5)
    c_new = f * c + i * g  # (6)
    o = sigmoid(pre(3) + p[2] * c_new)  # (7)
    return o * np.tanh(c_new), c_new  # (8)


def run_sequence(weights: PeepholeWeights, x: np.ndarray) -> np.ndarray:
    """omega_t [rad/s] (T,) for raw inputs x (T, D) from a zero state (eqs. 3-11)."""
    x_std = (np.asarray(x, dtype=float) - weights.x_mean) / weights.x_scale
    y, c = np.zeros(weights.hidden), np.zeros(weights.hidden)
    out = np.empty(len(x_std))
    for t, xt in enumerate(x_std):
        y, c = cell_step(weights, xt, y, c)
        out[t] = weights.omega_scale_rad_s * (weights.w_out @ y + weights.b_out)  # (11)
    return out


def peephole_step(
    wu_t: np.ndarray,
    b: np.ndarray,
    p_if: np.ndarray,
    p_o: np.ndarray,
    w_out: np.ndarray,
    b_out: float,
    x: tuple[float, ...],
    xy: np.ndarray,
    z: np.ndarray,
    c: np.ndarray,
) -> float:
    """One step of ``PeepholeCell`` in place (compiled by numba: ``cbmc.compiled``): xy =
    [x_{t-1}; y_{t-1}] -> [x_t; y_t], c = c_{t-1} -> c_t, z scratch (4h); returns omega_t.
    ``wu_t`` = [W U]^T and ``b`` hold the halved sigmoid rows, ``p_if`` (2, h) and ``p_o``
    (h,) the halved peepholes, ``w_out``, ``b_out`` the output scaled to rad/s (see
    ``PeepholeCell``). z = b + sum_k [W U][:, k] xy_k, k rising: each row sums in the order
    of a row-by-row dot product, and the rows vectorise."""
    h = c.shape[0]
    n = xy.shape[0]
    d = n - h
    for k in range(d):
        xy[k] = x[k]
    for r in range(4 * h):
        z[r] = b[r]
    for k in range(n):  # [W U] [x_t; y_{t-1}] + b
        xk = xy[k]
        for r in range(4 * h):
            z[r] += wu_t[k, r] * xk
    omega = b_out
    for j in range(h):
        i = 0.5 * (1.0 + math.tanh(z[j] + p_if[0, j] * c[j]))  # peepholes on c_{t-1}
        f = 0.5 * (1.0 + math.tanh(z[h + j] + p_if[1, j] * c[j]))
        cj = f * c[j] + i * math.tanh(z[2 * h + j])
        o = 0.5 * (1.0 + math.tanh(z[3 * h + j] + p_o[j] * cj))  # the o peephole on c_t
        y = o * math.tanh(cj)
        c[j] = cj
        xy[d + j] = y
        omega += w_out[j] * y
    return omega


_STEP: list[Any] = []  # peephole_step compiled, once per process


class PeepholeCell:
    """The network stepped one sample at a time on raw inputs, for the control loop: the
    standardisation folded into the first layer, [W U] as one matrix, the sigmoid gates'
    halving (sigmoid(z) = (1 + tanh(z / 2)) / 2) folded into their rows and peepholes (a
    power of two: the same values), one compiled loop (``peephole_step``) over buffers made
    once. ``reset()`` zeroes the state; ``step(x)`` returns omega [rad/s]."""

    def __init__(self, weights: PeepholeWeights) -> None:
        d, h = weights.w.shape[1], weights.hidden
        w = weights.w / weights.x_scale  # W (x - m) / s = (W / s) x - (W / s) m
        half = np.full(4 * h, 0.5)
        half[2 * h : 3 * h] = 1.0  # g is a tanh; i, f, o are sigmoids
        self._wu_t = np.ascontiguousarray((np.hstack([w, weights.u]) * half[:, None]).T)
        self._b = (weights.b - w @ weights.x_mean) * half
        self._p_if = np.ascontiguousarray(0.5 * weights.p[:2])
        self._p_o = np.ascontiguousarray(0.5 * weights.p[2])
        self._w_out = np.ascontiguousarray(weights.omega_scale_rad_s * weights.w_out)
        self._b_out = float(weights.omega_scale_rad_s * weights.b_out)
        self._d = d
        self._xy = np.zeros(d + h)
        self._z = np.zeros(4 * h)
        self._c = np.zeros(h)
        if not _STEP:
            _STEP.extend(compile_kernels(peephole_step)[0])
        self._step = _STEP[0]

    def reset(self) -> None:
        self._xy[self._d :] = 0.0
        self._c[:] = 0.0

    def step(self, x: Sequence[float] | np.ndarray) -> float:
        """omega_t [rad/s] for the raw inputs x_t (d numbers)."""
        values = tuple(map(float, x))
        if len(values) != self._d:
            raise ValueError(f"the cell takes {self._d} inputs, not {len(values)}")
        return self.step_floats(values)

    def step_floats(self, x: tuple[float, ...]) -> float:
        """``step`` for a tuple of d Python floats, passed to the kernel as it is (the skill's
        60 Hz path: nothing converted or checked)."""
        return float(
            self._step(
                self._wu_t,
                self._b,
                self._p_if,
                self._p_o,
                self._w_out,
                self._b_out,
                x,
                self._xy,
                self._z,
                self._c,
            )
        )


def save_weights(weights: PeepholeWeights, path: str | Path) -> None:
    """Write ``weights`` as a plain ``.npz`` (atomically), provenance as JSON inside."""
    path = Path(path)
    arrays = {k: getattr(weights, k) for k in ("w", "u", "b", "p", "w_out", "x_mean", "x_scale")}
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as handle:
            np.savez(
                handle,
                format=np.array(FORMAT),
                inputs=np.array(json.dumps(INPUTS)),
                b_out=np.array(weights.b_out),
                omega_scale_rad_s=np.array(weights.omega_scale_rad_s),
                provenance=np.array(json.dumps(weights.provenance)),
                **arrays,
            )


def load_weights(path: str | Path) -> PeepholeWeights:
    """Weights written by ``save_weights``; ``ValueError`` names what is wrong."""
    path = Path(path)
    if path.exists() and not zipfile.is_zipfile(path):
        raise ValueError(f"{path}: not a peephole LSTM weights file (not an .npz archive)")
    try:
        data = np.load(path, allow_pickle=False)
    except FileNotFoundError:
        raise
    except Exception as exc:  # not a zip, not numpy
        raise ValueError(f"{path}: not a peephole LSTM weights file ({exc})") from None
    with data:
        if "format" not in data or str(data["format"]) != FORMAT:
            raise ValueError(f"{path}: not a peephole LSTM weights file (format {FORMAT!r})")
        if tuple(json.loads(str(data["inputs"]))) != INPUTS:
            raise ValueError(f"{path}: inputs {str(data['inputs'])}, this version reads {INPUTS}")
        try:
            return PeepholeWeights(
                **{k: np.array(data[k], dtype=float) for k in ("w", "u", "b", "p", "w_out")},
                b_out=float(data["b_out"]),
                x_mean=np.array(data["x_mean"], dtype=float),
                x_scale=np.array(data["x_scale"], dtype=float),
                omega_scale_rad_s=float(data["omega_scale_rad_s"]),
                provenance=json.loads(str(data["provenance"])),
            )
        except KeyError as exc:
            raise ValueError(f"{path}: a weights file without {exc}") from None


def random_weights(
    hidden: int = 16, inputs: int = len(INPUTS), seed: int = 0, scale: float = 0.5
) -> PeepholeWeights:
    """Random weights (tests, the benchmark, a training's start): N(0, scale^2 / fan-in)."""
    rng = np.random.default_rng(seed)
    fan = math.sqrt(inputs + hidden)
    return PeepholeWeights(
        w=rng.normal(0.0, scale / fan, (4 * hidden, inputs)),
        u=rng.normal(0.0, scale / fan, (4 * hidden, hidden)),
        b=rng.normal(0.0, 0.1, 4 * hidden),
        p=rng.normal(0.0, 0.1, (3, hidden)),
        w_out=rng.normal(0.0, scale / math.sqrt(hidden), hidden),
        b_out=0.0,
        x_mean=np.zeros(inputs),
        x_scale=np.ones(inputs),
        omega_scale_rad_s=1.0,
    )
