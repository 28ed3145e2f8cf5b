"""numba's compiler for the project's small loops, imported when a kernel is first needed
(not with cbmc): ``cache=True``, so the first use on a machine compiles (about a second a
kernel) and later processes load the cache. Without numba, or with ``NUMBA_DISABLE_JIT=1``
(to step through a kernel in a debugger), the plain Python functions run, slowly."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any


def compile_kernels(*functions: Callable[..., Any]) -> tuple[tuple[Callable[..., Any], ...], bool]:
    """The functions compiled by numba where it is installed, and whether they are."""
    try:
        import numba
    except ImportError:  # pragma: no cover - numba is a dependency
        return functions, False
    jit = numba.njit(cache=True, nogil=True)
    return tuple(jit(f) for f in functions), numba.config.DISABLE_JIT == 0
