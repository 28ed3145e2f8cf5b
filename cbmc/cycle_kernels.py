"""The compiled parts of one control cycle: the fused task rows and the hard-limit guard.

Loops over a few dozen numbers each, written here in plain Python and compiled by numba on
first use (``kernels()``, ``cbmc.compiled``); ``compiled()`` says whether they are. The maths is in
``cbmc.fused_rows``; ``PhaseController(fused=False)`` is the per-row NumPy path that computes
the same command without these kernels.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from cbmc.compiled import compile_kernels

Kernels = tuple[Callable[..., int], Callable[..., bool], Callable[..., None]]
_KERNELS: Kernels | None = None
_COMPILED = False


def kernels() -> Kernels:
    """(fused_rows, guard, joint_margin_rows), compiled by numba if it is installed (once
    per process)."""
    global _KERNELS, _COMPILED
    if _KERNELS is None:
        functions, _COMPILED = compile_kernels(fused_rows, guard, joint_margin_rows)
        _KERNELS = (functions[0], functions[1], functions[2])
    return _KERNELS


def compiled() -> bool:
    """True when ``kernels()`` are compiled (numba installed and not disabled)."""
    kernels()
    return _COMPILED


def fused_rows(
    q: np.ndarray,
    rotation: np.ndarray,
    origin: np.ndarray,
    jacobian: np.ndarray,
    limits_jacobian: np.ndarray,
    world: np.ndarray,
    plan: np.ndarray,
    hard_rows: np.ndarray,
    task: np.ndarray,
    box_limits: np.ndarray,
    inv_dt: float,
    a_matrix: np.ndarray,
    bounds: np.ndarray,
) -> int:
    """Fill one cycle's QP: task values, J, G, the task and the box bounds.

    ``rotation``/``origin``/``jacobian``: pose and 6 x m Jacobian of the model frame the
    points move with; ``limits_jacobian``: the velocity-limit frame's; ``world``: (w, 12)
    rows [R (row-major), p] of the observed frames. ``plan`` row i (see ``FusedRows``):
    [axis a (3), s, o (3), constant, then s_w, o_w (3) per observed frame]. ``task``: rows
    g_l, g_u, gain, e (e written here). ``box_limits``: rows q_min/dt, q_max/dt, v_min,
    v_max (inv_dt 0: no position limits, the box is left as it is).

    Returns 0, or 1 + w for the first observed frame w whose pose is not finite (nothing
    is written then)."""
    for w in range(world.shape[0]):
        total = 0.0
        for j in range(12):
            total += world[w, j] * world[w, j]
        if not math.isfinite(total):
            return 1 + w
    p = plan.shape[0]
    m = jacobian.shape[1]
    k = hard_rows.shape[0]
    for i in range(p):
        a0, a1, a2 = plan[i, 0], plan[i, 1], plan[i, 2]
        s = plan[i, 3]
        # r = R o: the row's combined offset in world axes
        r0 = rotation[0, 0] * plan[i, 4] + rotation[0, 1] * plan[i, 5] + rotation[0, 2] * plan[i, 6]
        r1 = rotation[1, 0] * plan[i, 4] + rotation[1, 1] * plan[i, 5] + rotation[1, 2] * plan[i, 6]
        r2 = rotation[2, 0] * plan[i, 4] + rotation[2, 1] * plan[i, 5] + rotation[2, 2] * plan[i, 6]
        value = a0 * (s * origin[0] + r0) + a1 * (s * origin[1] + r1) + a2 * (s * origin[2] + r2)
        value += plan[i, 7]
        for w in range(world.shape[0]):
            c = 8 + 4 * w
            sw = plan[i, c]
            for d in range(3):
                rw = (
                    world[w, 3 * d] * plan[i, c + 1]
                    + world[w, 3 * d + 1] * plan[i, c + 2]
                    + world[w, 3 * d + 2] * plan[i, c + 3]
                )
                value += plan[i, d] * (sw * world[w, 9 + d] + rw)
        task[3, i] = value
        # J_i = s a^T J_v - (a x r)^T J_omega
        b0 = a1 * r2 - a2 * r1
        b1 = a2 * r0 - a0 * r2
        b2 = a0 * r1 - a1 * r0
        row = k + i
        for j in range(m):
            a_matrix[row, j] = (
                s * (a0 * jacobian[0, j] + a1 * jacobian[1, j] + a2 * jacobian[2, j])
                - b0 * jacobian[3, j]
                - b1 * jacobian[4, j]
                - b2 * jacobian[5, j]
            )
        gain = task[2, i]
        bounds[0, m + k + i] = (task[0, i] - value) * gain
        bounds[1, m + k + i] = (task[1, i] - value) * gain
    for h in range(k):
        for j in range(m):
            a_matrix[h, j] = limits_jacobian[hard_rows[h], j]
    if inv_dt > 0.0:
        for j in range(m):
            t = q[j] * inv_dt
            lower = max(box_limits[0, j] - t, box_limits[2, j])
            bounds[0, j] = min(lower, 0.0)
            upper = min(box_limits[1, j] - t, box_limits[3, j])
            bounds[1, j] = max(upper, 0.0)
    return 0


def joint_margin_rows(
    q: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    first: int,
    k: int,
    task: np.ndarray,
    a_matrix: np.ndarray,
    bounds: np.ndarray,
) -> None:
    """Fill the task rows ``first .. first + m`` with each joint's distance to its nearer
    limit (``cbmc.tasks.JointMargin``, the same formula): e, J (a signed unit row) and the
    task bounds (g - e) * gain; ``k`` hard rows come before the task rows in A."""
    m = q.shape[0]
    for j in range(m):
        i = first + j
        if q[j] > 0.5 * (lower[j] + upper[j]):
            value, sign = upper[j] - q[j], -1.0
        else:
            value, sign = q[j] - lower[j], 1.0
        task[3, i] = value
        row = k + i
        for c in range(m):
            a_matrix[row, c] = 0.0
        a_matrix[row, j] = sign
        gain = task[2, i]
        bounds[0, m + k + i] = (task[0, i] - value) * gain
        bounds[1, m + k + i] = (task[1, i] - value) * gain


def guard(s: np.ndarray, bounds: np.ndarray, a_matrix: np.ndarray, k: int, out: np.ndarray) -> bool:
    """c_dot = s[:m] made safe (``PhaseController._make_safe``'s rule): clipped to the box,
    then scaled toward zero until the k hard rows G c_dot hold. False if not finite."""
    m = out.shape[0]
    total = 0.0
    for j in range(m):
        v = s[j]
        if v < bounds[0, j]:
            v = bounds[0, j]
        if v > bounds[1, j]:
            v = bounds[1, j]
        out[j] = v
        total += v * v
    if not math.isfinite(total):
        return False
    scale = math.inf
    for h in range(k):
        value = 0.0
        for j in range(m):
            value += a_matrix[h, j] * out[j]
        lower, upper = bounds[0, m + h], bounds[1, m + h]
        if value > upper or value < lower:
            ratio = (upper if value > 0.0 else lower) / value
            scale = min(scale, ratio)
    if scale < math.inf:
        scale = max(0.0, scale)
        for j in range(m):
            out[j] *= scale
    return True
