"""Array types of the compiled kernels' arguments, for the type checker."""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

__all__ = ['BoolArray', 'Fields', 'FloatArray', 'Int8Array', 'IntArray']

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
Int8Array = npt.NDArray[np.int8]
BoolArray = npt.NDArray[np.bool_]
#: A named structure (NamedTuple) of the kernels as the plain tuple of its fields, the form in
#: which it crosses from Python into compiled code: numba's dispatcher types a plain tuple of
#: arrays in C, a NamedTuple in Python, which measured 8 µs more per node message (on 19).
Fields = tuple[Any, ...]
