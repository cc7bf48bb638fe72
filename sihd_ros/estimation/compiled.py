"""Optional numba JIT: the kernels are plain Python that numba compiles when present.

``NUMBA_DISABLE_JIT=1`` (or numba not installed) runs the very same source in
the interpreter, which the tests use to check both paths agree.
"""

from __future__ import annotations

from importlib import import_module
from types import ModuleType
from typing import Any, Callable, Optional, TypeVar

__all__ = ['jit', 'jit_enabled']

Function = TypeVar('Function', bound=Callable[..., Any])


def _numba() -> Optional[ModuleType]:
    try:
        return import_module('numba')
    except ImportError:  # pragma: no cover - exercised only without numba
        return None


_NUMBA = _numba()


def jit(function: Function) -> Function:
    """Compile ``function`` with numba in nopython mode, if numba is available.

    The compiled dispatcher keeps the function's signature for the type checker.
    """
    if _NUMBA is None:  # pragma: no cover
        return function
    compiled: Function = _NUMBA.njit(cache=True, nogil=True)(function)
    return compiled


def jit_enabled() -> bool:
    """Return whether kernels run compiled."""
    if _NUMBA is None:  # pragma: no cover
        return False
    return not _NUMBA.config.DISABLE_JIT
