"""Training paper 000's peephole LSTM in torch (the optional ``lstm`` extra), to weights the
loop runs without torch (``cbmc.learners.lstm``).

Data: each pour of a sequence set becomes x_t = [theta_t, v_t, h, kappa, v_initial,
v_desired] and the target omega_t (``pour_arrays``). The goal is relabelled by default
(``relabel=True``): v_desired := the scale's reading when the pour ended, the volume the
demonstrator actually poured. This is paper 000's GiP trick (Sec. III-B) applied to the
demonstrations themselves: the modelled demonstrators miss their goals by 17 ml on average
(docs/results/sequences/summary.json), and a model trained on the goals they were given
learns their misses; trained on what they achieved, every sequence is a correct example of
"pour v_desired". Practice pours are relabelled the same way (``cbmc practice``).

Training (``train``): the cell of eqs. 3-8 written out (torch has no peephole LSTM), one
layer of 16 units, MSE on omega over every step of every pour (eq. 12), Adam, dropout on the
hidden state before the output layer, the epoch of least validation loss kept (paper: 2000
epochs, 50 % dropout, learning rate 1e-3, 221 / 63 pours). Against exposure bias (in closed
loop the network sees its own tilts and the plant's volumes, not the demonstrator's) the
inputs theta_t and v_t get noise while training (``noise``: a random-walk drift per pour plus
white noise), so that the network learns to act on the tilt and volume it is given rather
than on a replayed trajectory. ``fine_tune`` continues from given weights (GiP: learning rate
1e-4, epochs = 10 x the number of pours).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from cbmc.learners.lstm import INPUTS, PeepholeWeights, random_weights
from cbmc.learners.sequence_set import Pour

TARGET = "angular_velocity_rad_s"


def pour_arrays(pour: Pour, relabel: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """(x (T, 6) as ``INPUTS``, omega (T,)) of one pour; ``relabel``: v_desired := the
    scale's last reading (what was poured, as the robot weighed it)."""
    scale = pour.channel("scale_ml").astype(float)
    goal = float(scale[-1]) if relabel else float(pour.attrs["v_desired_ml"])
    setting = [float(pour.attrs[k]) for k in ("h_m", "kappa_1_m", "v_initial_ml")] + [goal]
    x = np.column_stack(
        [pour.channel("tilt_rad").astype(float), scale, np.tile(setting, (len(scale), 1))]
    )
    assert x.shape[1] == len(INPUTS)
    return x, pour.channel(TARGET).astype(float)


@dataclass(frozen=True)
class TrainingSettings:
    """How to train (paper 000's values where it gives them)."""

    epochs: int = 2000
    learning_rate: float = 1e-3
    dropout: float = 0.5
    hidden: int = 16
    validation_share: float = 63 / 284  # the paper's 63 of 284 pours
    noise_tilt_rad: float = 0.02  # white noise on theta_t (and as much again as drift)
    noise_volume_ml: float = 2.0  # on v_t
    clip_norm: float = 1.0  # gradient norm clipping (an LSTM's loss has cliffs)
    batch_pours: int = 32  # pours per optimiser step, of similar lengths (less padding)
    seed: int = 0


def _torch_cell(torch: Any, weights: PeepholeWeights) -> Any:
    """The trainable parameters, initialised from ``weights``."""
    names = ("w", "u", "b", "p", "w_out")
    params = {
        n: torch.nn.Parameter(torch.tensor(getattr(weights, n), dtype=torch.float64)) for n in names
    }
    params["b_out"] = torch.nn.Parameter(torch.tensor(weights.b_out, dtype=torch.float64))
    return torch.nn.ParameterDict(params)


_LOOP: Any = None


def _cell_loop(torch: Any) -> Any:
    """The recurrence of eqs. 3-8 over all steps, TorchScript-compiled once (a third of
    the time of the same loop in Python, measured on 2 cores)."""
    global _LOOP
    if _LOOP is None:
        source = """
def cell_loop(pre_x: torch.Tensor, u_t: torch.Tensor, p: torch.Tensor) -> torch.Tensor:
    h = u_t.shape[0]
    y = pre_x.new_zeros(pre_x.shape[0], h)
    c = pre_x.new_zeros(pre_x.shape[0], h)
    p_if = torch.cat([p[0], p[1]])
    outs: List[torch.Tensor] = []
    for pre in pre_x.unbind(1):
        z = pre + y @ u_t
        i_f = torch.sigmoid(z[:, : 2 * h] + p_if * torch.cat([c, c], 1))
        g = torch.tanh(z[:, 2 * h : 3 * h])
        c = i_f[:, h:] * c + i_f[:, :h] * g
        o = torch.sigmoid(z[:, 3 * h :] + p[2] * c)
        y = o * torch.tanh(c)
        outs.append(y)
    return torch.stack(outs, 1)
"""
        _LOOP = torch.jit.CompilationUnit(source).cell_loop
    return _LOOP


def torch_forward(
    torch: Any, params: Any, x_std: Any, dropout: float = 0.0, generator: Any = None
) -> Any:
    """omega_std (B, T) for standardised inputs (B, T, D) from a zero state: eqs. 3-8 and
    11, the same cell as ``cbmc.learners.lstm.cell_step``. Unbinding the steps, not slicing
    them: a slice's backward writes a gradient the size of all steps for each step."""
    pre_x = x_std @ params["w"].T.to(x_std.dtype) + params["b"].to(x_std.dtype)
    ys = _cell_loop(torch)(
        pre_x, params["u"].T.to(x_std.dtype).contiguous(), params["p"].to(x_std.dtype)
    )  # (B, T, H)
    if dropout > 0.0:
        keep = (torch.rand(ys.shape, generator=generator, dtype=ys.dtype) >= dropout).to(ys.dtype)
        ys = ys * keep / (1.0 - dropout)
    return ys @ params["w_out"].to(x_std.dtype) + params["b_out"].to(x_std.dtype)


def _batch(
    arrays: Sequence[tuple[np.ndarray, np.ndarray]],
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Padded (B, T, D) inputs, (B, T) targets and (B, T) mask."""
    t_len = max(len(x) for x, _ in arrays)
    d = arrays[0][0].shape[1]
    xs, ys, mask = (
        np.zeros((len(arrays), t_len, d)),
        np.zeros((len(arrays), t_len)),
        np.zeros((len(arrays), t_len)),
    )
    for k, (x, y) in enumerate(arrays):
        xs[k, : len(x)], ys[k, : len(y)], mask[k, : len(y)] = x, y, 1.0
        xs[k, len(x) :] = x[-1]  # padding repeats the last input (masked out of the loss)
    return xs, ys, mask


def _noise(rng: np.random.Generator, shape: tuple[int, int], sd: float) -> np.ndarray:
    """White noise plus a random-walk drift of the same size at the pour's end."""
    t_len = shape[1]
    drift = np.cumsum(rng.normal(0.0, sd / math.sqrt(t_len), shape), axis=1)
    return rng.normal(0.0, sd, shape) + drift


def standardisation(
    arrays: Sequence[tuple[np.ndarray, np.ndarray]],
) -> tuple[np.ndarray, np.ndarray, float]:
    """Input means and scales (a constant input: scale 1) and the omega scale [rad/s]."""
    x = np.concatenate([a for a, _ in arrays])
    y = np.concatenate([b for _, b in arrays])
    scale = x.std(axis=0)
    return x.mean(axis=0), np.where(scale > 1e-9, scale, 1.0), float(max(y.std(), 1e-6))


def train(
    arrays: Sequence[tuple[np.ndarray, np.ndarray]],
    settings: TrainingSettings = TrainingSettings(),
    start: PeepholeWeights | None = None,
    validation: Sequence[tuple[np.ndarray, np.ndarray]] | None = None,
    progress: Any = None,
) -> tuple[PeepholeWeights, dict[str, Any]]:
    """Weights fitted to ``arrays`` (``pour_arrays``) and a report (losses per epoch, the
    epoch kept). From ``start`` (fine-tuning: its standardisation kept) or from random
    weights; the validation pours are ``validation`` or a ``validation_share`` drawn from
    ``arrays`` (none if too few: then the last epoch is kept). ``progress(epoch, train,
    valid)`` is called every epoch."""
    import torch

    if not arrays:
        raise ValueError("training needs at least one pour")
    rng = np.random.default_rng(settings.seed)
    generator = torch.Generator().manual_seed(settings.seed)
    arrays = list(arrays)
    if validation is None:
        n_valid = int(round(settings.validation_share * len(arrays))) if len(arrays) >= 5 else 0
        order = rng.permutation(len(arrays))
        validation = [arrays[k] for k in order[:n_valid]]
        arrays = [arrays[k] for k in order[n_valid:]]
    if start is None:
        mean, scale, omega_scale = standardisation(arrays)
        start = replace(
            random_weights(settings.hidden, len(INPUTS), settings.seed),
            x_mean=mean,
            x_scale=scale,
            omega_scale_rad_s=omega_scale,
        )
    params = _torch_cell(torch, start)
    optimiser = torch.optim.Adam(params.parameters(), lr=settings.learning_rate)
    mean, scale = start.x_mean, start.x_scale
    sd = np.zeros(len(INPUTS))
    sd[0], sd[1] = settings.noise_tilt_rad, settings.noise_volume_ml
    # batches of pours of similar length (sorted), drawn in a new order every epoch
    by_length = sorted(range(len(arrays)), key=lambda k: len(arrays[k][0]))
    size = max(1, settings.batch_pours)
    batches = [
        _batch([arrays[k] for k in by_length[j : j + size]]) for j in range(0, len(arrays), size)
    ]
    valid = _batch(validation) if validation else None

    def loss_of(xs: np.ndarray, ys: np.ndarray, mask: np.ndarray, dropout: float) -> Any:
        x_std = torch.tensor((xs - mean) / scale, dtype=torch.float32)
        out = torch_forward(torch, params, x_std, dropout, generator)
        target = torch.tensor(ys / start.omega_scale_rad_s, dtype=torch.float32)
        m = torch.tensor(mask, dtype=torch.float32)
        return ((out - target) ** 2 * m).sum() / m.sum()

    best = (math.inf, -1, {k: v.detach().clone() for k, v in params.items()})
    history: list[list[float]] = []
    for epoch in range(settings.epochs):
        total, weight = 0.0, 0.0
        for j in rng.permutation(len(batches)):
            xs, ys, mask = batches[j]
            noisy = xs.copy()
            for k in range(2):
                if sd[k] > 0.0:
                    noisy[:, :, k] += _noise(rng, noisy.shape[:2], sd[k])
            optimiser.zero_grad()
            loss = loss_of(noisy, ys, mask, settings.dropout)
            loss.backward()
            torch.nn.utils.clip_grad_norm_(params.parameters(), settings.clip_norm)
            optimiser.step()
            total, weight = total + float(loss.detach()) * mask.sum(), weight + mask.sum()
        with torch.no_grad():
            v_loss = float(loss_of(*valid, 0.0)) if valid else total / weight
        history.append([total / weight, v_loss])
        if v_loss < best[0] or not valid:
            best = (v_loss, epoch, {k: v.detach().clone() for k, v in params.items()})
        if progress is not None:
            progress(epoch, history[-1][0], v_loss)
    kept = best[2]
    weights = replace(
        start,
        **{k: kept[k].numpy().copy() for k in ("w", "u", "b", "p", "w_out")},
        b_out=float(kept["b_out"]),
    )
    report = {
        "pours_train": len(arrays),
        "pours_validation": len(validation),
        "epochs": settings.epochs,
        "epoch_kept": best[1],
        "validation_mse_std": round(best[0], 5),  # in units of omega_scale^2
        "train_mse_std_last": round(history[-1][0], 5),
        "history": [[round(a, 5), round(b, 5)] for a, b in history],
        "settings": settings.__dict__,
    }
    return weights, report
