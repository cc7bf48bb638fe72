"""Optional numba JIT: the kernels are plain Python that numba compiles when present.

``NUMBA_DISABLE_JIT=1`` (or numba not installed) runs the very same source in
the interpreter, which the tests use to check both paths agree.
"""

from __future__ import annotations

from typing import Any, Callable

try:
    import numba
except ImportError:  # pragma: no cover - exercised only without numba
    numba = None


def jit(function: Callable[..., Any]) -> Callable[..., Any]:
    """Compile ``function`` with numba in nopython mode, if numba is available."""
    if numba is None:  # pragma: no cover
        return function
    return numba.njit(cache=True, nogil=True)(function)


def jit_enabled() -> bool:
    """Return whether kernels run compiled."""
    return numba is not None and not numba.config.DISABLE_JIT
