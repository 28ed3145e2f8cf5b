"""The compiled geometry of a streamed pour: the lip height (``cbmc.learners.lip_height``)
and the bounds a commanded tilt becomes (``cbmc.learners.tilt_stream``), the maths of both
in one place.

The streamed skills update at 60 Hz and these few dozen numbers were, in Python, half of
one update (``benchmarks/lstm.py``'s ``parts``; docs/results.md, Paper 000). Plain
Python over floats and small arrays, compiled by numba on first use (``cbmc.compiled``:
this module is imported when the first ``LipHeight`` or ``TiltStream`` is made, not with
cbmc). The modules named above own the meaning and the docs; this one owns the arithmetic.
"""

from __future__ import annotations

import math

import numpy as np

from cbmc.compiled import compile_kernels

LIP = ("height_m", "lip_radius_m", "lip_above_m", "clearance_m", "rim_m", "floor_m")
"""The lip height's numbers as the kernels take them (``LipHeight.numbers``): these, in this
order, then the last height given [m] (at ``LAST``: ``lip_step`` updates it), then the outer
silhouette's (t, radius) points in pairs [m] (from ``SILHOUETTE``)."""

LAST = len(LIP)
SILHOUETTE = LAST + 1

STREAM = (
    "height_m",
    "lip_radius_m",
    "tolerance_m",
    "lip_short_m",
    "rate_margin_rad_s",
    "lean_x",
    "lean_y",
)
"""``stream_bounds``'s ``geometry`` array, in this order (``TiltStream``'s attributes and
its lean prior)."""

STREAM_OUT = 13
"""``stream_bounds``'s output: the tilt rows, lip rows and height row as (low, high)
pairs (10), then the rotational velocity limits (2) and the wait (1)."""


def _lip_needed(lip: np.ndarray, s: float, c: float, bottom_u_m: float) -> float:
    """``LipHeight.needed_m``: the lowest bottom height [m] for an axis with horizontal part
    ``s`` and vertical ``c``, the bottom ``bottom_u_m`` along the lean from the glass's axis;
    the outer wall the polyline of the silhouette's points (``lip``: ``LIP``)."""
    height, lip_radius, lip_above, clearance, rim, floor = (
        lip[0],
        lip[1],
        lip[2],
        lip[3],
        lip[4],
        lip[5],
    )
    need = lip_above - (height * c - lip_radius * s)  # the lip over the rim
    z_low = math.inf  # the wall's lowest point anywhere
    over = math.inf  # and where it is over the glass: at its points, where it crosses the rim
    u0 = z0 = 0.0
    for k in range(SILHOUETTE, lip.shape[0], 2):
        t, r = lip[k], lip[k + 1]
        u = bottom_u_m + t * s + r * c
        z = t * c - r * s
        z_low = min(z_low, z)
        if -rim <= u <= rim and z < over:
            over = z
        if k > SILHOUETTE:
            for edge in (-rim, rim):
                if (u0 - edge) * (u - edge) < 0.0:
                    over = min(over, z0 + (edge - u0) / (u - u0) * (z - z0))
        u0, z0 = u, z
    need = max(need, floor - z_low)
    return need if over == math.inf else max(need, clearance - over)


(lip_needed,), _ = compile_kernels(_lip_needed)


def _lip_step(lip: np.ndarray, s: float, c: float, bottom_u_m: float, descent_m: float) -> float:
    """``LipHeight.step``: ``lip_needed``, lowering at most ``descent_m`` from the last
    height (``lip[LAST]``, updated) [m]."""
    lip[LAST] = max(lip_needed(lip, s, c, bottom_u_m), lip[LAST] - descent_m)
    return lip[LAST]


(lip_step,), _ = compile_kernels(_lip_step)


def _stream_bounds(
    out: np.ndarray,
    geometry: np.ndarray,
    lip: np.ndarray,
    ax: float,
    ay: float,
    az: float,
    alpha_rad: float,
    omega_rad_s: float,
    wait_s: float,
    descent_m: float,
) -> None:
    """``TiltStream.values`` into ``out`` (``STREAM_OUT``) for the stream's ``geometry``
    (``STREAM``), the measured axis (``ax``, ``ay``, ``az``), the commanded tilt and rate;
    the height row from the lip height (``lip``, ``descent_m``: as ``lip_step``) where
    ``lip`` is not empty, else left as it was."""
    h, lip_radius, tol, lip_short, margin, lean_x, lean_y = (
        geometry[0],
        geometry[1],
        geometry[2],
        geometry[3],
        geometry[4],
        geometry[5],
        geometry[6],
    )
    tx, ty = ax + lean_x, ay + lean_y  # nearly upright: toward the glass
    norm = math.hypot(tx, ty)
    reach = lip_short + lip_radius * min(max(az, -1.0), 1.0)
    bx, by = -reach * tx / norm - h * ax, -reach * ty / norm - h * ay
    top_x, top_z = h * math.sin(alpha_rad), h * math.cos(alpha_rad)
    out[0], out[1] = top_x - tol, top_x + tol
    out[2], out[3] = top_z - tol, top_z + tol
    out[4], out[5] = bx - tol, bx + tol
    out[6], out[7] = by - tol, by + tol
    if lip.shape[0] > 0:  # the bottom's u along the lean: the lip's reach, then the axis's
        s = math.hypot(ax, ay)
        z = lip_step(lip, s, az, -reach - h * s, descent_m)
        out[8], out[9] = z - tol, z + tol
    cap = abs(omega_rad_s) + margin
    out[10], out[11], out[12] = -cap, cap, wait_s


(stream_bounds,), _ = compile_kernels(_stream_bounds)
