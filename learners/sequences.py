"""Per-step sequences from recorded episodes, for sequence learners and sensor monitors.

``load_sequence(store, episode, rate_hz=100.0)`` turns one episode of an episode store
(``cbmc.robots.recording.EpisodeStore``) into arrays on a regular time grid, kept in two
separate halves: ``SequenceData.sensors`` (``SensorSequence``: only what the robot senses,
from the recorded ``sensors/`` group: the cup's tilt and tilt rate from its kinematic pose and
twist, the wrist F/T, the scale, and volume estimates computed from them) and
``SequenceData.truth`` (``TruthSequence``: the particle bookkeeping, the counted volumes out
of the cup, poured and spilled, for evaluation only). A learner fits on ``sensors``; a report
compares with ``truth``. docs/sequences.md has the definitions.

Resampling is sample-and-hold by default (``method="hold"``): each grid time t_j takes the
latest recorded sample at or before t_j, which is what an online monitor running at that rate
would have seen; ``method="linear"`` interpolates between the two neighbouring samples instead
(not causal). The F/T-derived signals are smoothed causally at the recording's own rate
before resampling (a moving average over ``smooth_s``).

Volume out of the cup from the wrist F/T: the F/T force (the hand's force on the cup, cup
axes) is turned into world axes with the cup's kinematic rotation, and its vertical component
w(t) [N] is the weight of cup + liquid (plus inertial forces while the cup accelerates); a
vertical component and not the sensor's own F_z, which falls with cos(tilt) while nothing
leaves. The estimate is V_out(t) = (w_0 - w(t)) / g / rho, with rho the liquid's density
(the recording's ``liquid/density_kg_m3``, or ``density_kg_m3``) and w_0 the median of w over
the upright start: from ``settle_s`` after the first sample (the liquid settles into the cup
in the first tens of ms) until the cup first tilts beyond ``upright_rad``, over the samples
there in which the cup is still (``STILL``: kinematic twist), or all of them if the cup is
still for less than ``smooth_s``. A median of still samples, because lifting the cup off the
table jerks the load for a few hundred ms and the liquid sloshes while the cup moves.

Plain numpy and dataclasses; imports only ``cbmc.robots.recording`` of cbmc.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

METHODS = ("hold", "linear")
STILL = (0.01, 0.05)
"""The cup is still while every |v_i| <= 0.01 m/s and every |omega_i| <= 0.05 rad/s."""


class SequenceError(ValueError):
    """An episode cannot be turned into sequences (the message names file and episode)."""


@dataclass(frozen=True)
class SensorSequence:
    """What the robot sensed, on the grid ``time_s`` (T samples; SI units, world z up)."""

    time_s: np.ndarray  # (T,) [s]
    tilt_rad: np.ndarray  # (T,) angle between the cup's axis and world up [rad]
    tilt_rate_rad_s: np.ndarray  # (T,) d tilt / dt [rad/s], + while tilting further down
    cup_position: np.ndarray  # (T, 3) [m] cup origin (bottom centre)
    wrist_ft: np.ndarray  # (T, 6) [N, N m] as recorded: hand on cup, cup axes, with noise
    wrist_load_n: np.ndarray  # (T,) [N] world-vertical F/T force, smoothed (weight + inertia)
    volume_out_ml: np.ndarray  # (T,) [ml] F/T estimate of the volume out of the cup
    scale_kg: np.ndarray | None  # (T,) [kg] tared scale reading (glass scene), else None
    volume_in_glass_ml: np.ndarray | None  # (T,) [ml] scale_kg / rho (glass scene), else None

    COLUMNS = (
        "tilt_rad",
        "tilt_rate_rad_s",
        "cup_x_m",
        "cup_y_m",
        "cup_z_m",
        "fx_n",
        "fy_n",
        "fz_n",
        "tx_nm",
        "ty_nm",
        "tz_nm",
        "wrist_load_n",
        "volume_out_ml",
    )

    def columns(self) -> tuple[str, ...]:
        """Names of the columns of ``array()`` (``scale_kg`` last in the glass scene)."""
        return self.COLUMNS + (("scale_kg",) if self.scale_kg is not None else ())

    def array(self) -> np.ndarray:
        """(T, C) float array of ``columns()``, for a sequence learner."""
        parts = [
            self.tilt_rad[:, None],
            self.tilt_rate_rad_s[:, None],
            self.cup_position,
            self.wrist_ft,
            self.wrist_load_n[:, None],
            self.volume_out_ml[:, None],
        ]
        if self.scale_kg is not None:
            parts.append(self.scale_kg[:, None])
        return np.hstack(parts)


@dataclass(frozen=True)
class TruthSequence:
    """The particle bookkeeping on the same grid, for evaluation only (``particle_ml`` each)."""

    time_s: np.ndarray  # (T,) [s]
    out_of_cup_ml: np.ndarray  # (T,) [ml] poured + spilled + in flight
    poured_ml: np.ndarray  # (T,) [ml]
    spilled_ml: np.ndarray  # (T,) [ml]
    in_cup_ml: np.ndarray  # (T,) [ml]
    in_flight_ml: np.ndarray  # (T,) [ml]
    source: str  # "truth" (per step) or "particles" (the lower-rate particle states)


@dataclass(frozen=True)
class SequenceData:
    """One episode as sequences: ``sensors`` for learners, ``truth`` for evaluation."""

    path: Path
    episode: str
    rate_hz: float
    method: str
    density_kg_m3: float
    context: dict[str, Any]  # the episode's attributes (fill, cup start, seed, ...)
    sensors: SensorSequence
    truth: TruthSequence


def load_sequence(
    store: str | Path | Any,
    episode: str,
    rate_hz: float = 100.0,
    method: str = "hold",
    density_kg_m3: float | None = None,
    smooth_s: float = 0.1,
    settle_s: float = 0.05,
    upright_rad: float = 0.25,
) -> SequenceData:
    """One episode of the store (a path or an ``EpisodeStore``) on a grid of ``rate_hz`` [Hz]
    from its first recorded sample. ``density_kg_m3`` overrides the recorded density;
    ``smooth_s`` [s] is the F/T moving-average window; the F/T baseline is the median load
    of the still samples from t0 + ``settle_s`` until the tilt first exceeds ``upright_rad``
    [rad]. Raises ``SequenceError`` naming file and episode when something it needs is
    missing."""
    from cbmc.robots.recording import EpisodeStore

    if method not in METHODS:
        raise ValueError(f"method {method!r}: use {' or '.join(map(repr, METHODS))}")
    if not (math.isfinite(rate_hz) and rate_hz > 0):
        raise ValueError(f"rate_hz must be a positive number of samples per second, not {rate_hz}")
    store = store if isinstance(store, EpisodeStore) else EpisodeStore(store)
    where = f"{store.path}: episode {episode!r}"
    if episode not in store.episodes():
        raise SequenceError(f"{where} is not in the store (it has {len(store)} episodes)")
    data, attrs = store.read_episode(episode)
    sensors = data.get("sensors")
    if not isinstance(sensors, Mapping):
        raise SequenceError(
            f"{where} has no 'sensors' group: it was recorded before the plant's Sensors "
            "records were stored (cbmc.robots.recording); record it again to load sequences"
        )
    for key in ("time_s", "cup_rotation", "cup_position", "cup_twist", "wrist_ft"):
        if key not in sensors:
            raise SequenceError(f"{where}: 'sensors/{key}' is missing")
    rho = _density(data, attrs, density_kg_m3, where)
    model = data.get("sensor_model", {})
    g = float(model.get("gravity_m_s2", 9.81))

    time = np.asarray(sensors["time_s"], dtype=float)
    if time.size < 2:
        raise SequenceError(f"{where}: {time.size} sensor samples, too few for a sequence")
    rotation = np.asarray(sensors["cup_rotation"], dtype=float).reshape(-1, 3, 3)
    twist = np.asarray(sensors["cup_twist"], dtype=float)
    ft = np.asarray(sensors["wrist_ft"], dtype=float)
    axis = rotation[:, :, 2]
    tilt = np.arccos(np.clip(axis[:, 2], -1.0, 1.0))
    rate = tilt_rate(axis, twist[:, 3:])
    dt = float(np.median(np.diff(time)))
    load = np.einsum("ij,ij->i", rotation[:, 2, :], ft[:, :3])  # (R f)_z [N]
    load = _moving_average(load, max(1, round(smooth_s / dt)))
    tilted = np.flatnonzero(tilt > upright_rad)
    end = tilted[0] if tilted.size else time.size
    window = slice(int(np.searchsorted(time, time[0] + settle_s)), int(end))
    if window.stop - window.start < 10:
        raise SequenceError(
            f"{where}: the cup tilts beyond {upright_rad} rad within {settle_s} s of the start: "
            "no upright start to take the F/T baseline from"
        )
    upright = load[window]
    still = (np.abs(twist[window, :3]) <= STILL[0]).all(axis=1) & (
        np.abs(twist[window, 3:]) <= STILL[1]
    ).all(axis=1)
    baseline = float(np.median(upright[still] if still.sum() * dt >= smooth_s else upright))
    volume_out_ml = (baseline - load) / g / rho * 1e6

    grid = time[0] + np.arange(int(math.floor((time[-1] - time[0]) * rate_hz + 1e-9)) + 1) / rate_hz
    sample = _resampler(time, grid, method)
    scale = sensors.get("scale_kg")
    scale_kg = sample(np.asarray(scale, dtype=float), hold=True) if scale is not None else None
    sensor_sequence = SensorSequence(
        time_s=grid,
        tilt_rad=sample(tilt),
        tilt_rate_rad_s=sample(rate),
        cup_position=sample(np.asarray(sensors["cup_position"], dtype=float)),
        wrist_ft=sample(ft),
        wrist_load_n=sample(load),
        volume_out_ml=sample(volume_out_ml),
        scale_kg=scale_kg,
        volume_in_glass_ml=None if scale_kg is None else scale_kg / rho * 1e6,
    )
    return SequenceData(
        path=Path(store.path),
        episode=episode,
        rate_hz=float(rate_hz),
        method=method,
        density_kg_m3=rho,
        context=dict(attrs),
        sensors=sensor_sequence,
        truth=_truth(data, attrs, grid, where),
    )


def load_sequences(
    store: str | Path | Any,
    episodes: Iterable[str] | None = None,
    rate_hz: float = 100.0,
    **options: Any,
) -> list[SequenceData]:
    """``load_sequence`` for each of ``episodes`` (default: every episode, in store order)."""
    from cbmc.robots.recording import EpisodeStore

    store = store if isinstance(store, EpisodeStore) else EpisodeStore(store)
    names = store.episodes() if episodes is None else list(episodes)
    return [load_sequence(store, name, rate_hz=rate_hz, **options) for name in names]


def tilt_rate(axis: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """d tilt / dt [rad/s] of cup axes (T, 3) under angular velocities (T, 3) [rad/s], world
    axes: the rate about the horizontal axis perpendicular to the tilt's direction, positive
    while the cup tilts away from upright. Where the cup is exactly upright (no direction) the
    angular speed without the spin about the axis, which can only tilt it further."""
    horizontal = np.hypot(axis[:, 0], axis[:, 1])
    safe = np.where(horizontal > 1e-9, horizontal, 1.0)
    hx, hy = axis[:, 0] / safe, axis[:, 1] / safe
    signed = omega[:, 1] * hx - omega[:, 0] * hy
    perpendicular = omega - np.einsum("ij,ij->i", omega, axis)[:, None] * axis
    return np.where(horizontal > 1e-9, signed, np.linalg.norm(perpendicular, axis=1))


def _density(
    data: Mapping[str, Any], attrs: Mapping[str, Any], override: float | None, where: str
) -> float:
    if override is not None:
        rho = float(override)
    elif "density_kg_m3" in data.get("liquid", {}):
        rho = float(data["liquid"]["density_kg_m3"])
    elif "liquid_density_kg_m3" in attrs:
        rho = float(attrs["liquid_density_kg_m3"])
    else:
        raise SequenceError(
            f"{where}: no liquid density recorded ('liquid/density_kg_m3'); pass density_kg_m3"
        )
    if not (math.isfinite(rho) and rho > 0):
        raise SequenceError(f"{where}: liquid density {rho} kg/m^3 is not a positive number")
    return rho


def _moving_average(values: np.ndarray, window: int) -> np.ndarray:
    """Causal moving average over the last ``window`` samples (fewer at the start)."""
    if window <= 1:
        return values
    total = np.cumsum(np.concatenate([[0.0], values]))
    index = np.arange(1, values.size + 1)
    start = np.maximum(index - window, 0)
    return (total[index] - total[start]) / (index - start)


def _resampler(time: np.ndarray, grid: np.ndarray, method: str) -> Any:
    """A function resampling arrays (T, ...) given at ``time`` onto ``grid``."""
    held = np.clip(np.searchsorted(time, grid + 1e-9, side="right") - 1, 0, time.size - 1)

    def sample(values: np.ndarray, hold: bool = False) -> np.ndarray:
        if method == "hold" or hold:
            return values[held]
        flat = values.reshape(values.shape[0], -1)
        columns = [np.interp(grid, time, flat[:, i]) for i in range(flat.shape[1])]
        return np.stack(columns, axis=1).reshape((grid.size, *values.shape[1:]))

    return sample


def _truth(
    data: Mapping[str, Any], attrs: Mapping[str, Any], grid: np.ndarray, where: str
) -> TruthSequence:
    """Counted volumes on the grid (sample-and-hold): per step from ``truth/``, else from the
    lower-rate ``particles/states`` of older stores."""
    truth = data.get("truth", {})
    particle_ml = truth.get("particle_ml", attrs.get("particle_ml"))
    if particle_ml is None:
        raise SequenceError(f"{where}: no particle volume ('truth/particle_ml' or attribute)")
    particle_ml = float(particle_ml)
    if all(k in truth for k in ("in_cup", "in_flight", "poured", "spilled")):
        time = np.asarray(data["sensors"]["time_s"], dtype=float)
        counts = {k: np.asarray(truth[k], dtype=float) for k in ("in_cup", "in_flight")}
        counts |= {k: np.asarray(truth[k], dtype=float) for k in ("poured", "spilled")}
        source = "truth"
    elif "states" in data.get("particles", {}):
        time = np.asarray(data["particles"]["time"], dtype=float)
        states = np.asarray(data["particles"]["states"])
        counts = {
            name: (states == value).sum(axis=1).astype(float)
            for value, name in enumerate(("in_cup", "in_flight", "poured", "spilled"))
        }
        source = "particles"
    else:
        raise SequenceError(f"{where}: no ground truth ('truth/' or 'particles/states')")
    held = np.clip(np.searchsorted(time, grid + 1e-9, side="right") - 1, 0, time.size - 1)
    ml = {name: values[held] * particle_ml for name, values in counts.items()}
    return TruthSequence(
        time_s=grid,
        out_of_cup_ml=ml["poured"] + ml["spilled"] + ml["in_flight"],
        poured_ml=ml["poured"],
        spilled_ml=ml["spilled"],
        in_cup_ml=ml["in_cup"],
        in_flight_ml=ml["in_flight"],
        source=source,
    )
