"""Error and noise measures of estimates, gathered block by block."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

__all__ = ['compared_rows', 'ErrorSums', 'finite_std']


@dataclass
class ErrorSums:
    """Running sums of a (T, J) difference, per joint: squares, count, max |·|.

    NaN rows are missing ones: they count in none of the sums.
    """

    squares: np.ndarray
    count: np.ndarray
    largest: np.ndarray

    @classmethod
    def zeros(cls, joints: int) -> ErrorSums:
        """Empty sums for ``joints`` joints."""
        return cls(np.zeros(joints), np.zeros(joints, dtype=np.int64), np.zeros(joints))

    def add(self, difference: np.ndarray) -> None:
        """Add the finite values of a (T, J) block."""
        finite = np.isfinite(difference)
        values = np.where(finite, difference, 0.0)
        self.squares += (values ** 2).sum(axis=0)
        self.count += finite.sum(axis=0)
        self.largest = np.maximum(self.largest, np.abs(values).max(axis=0, initial=0.0))

    def rmse(self) -> np.ndarray:
        """(J,) root mean square; NaN for a joint without a finite value."""
        with np.errstate(invalid='ignore', divide='ignore'):
            rms: np.ndarray = np.where(self.count > 0, np.sqrt(self.squares / self.count),
                                       np.nan)
        return rms


def finite_std(values: np.ndarray) -> Optional[float]:
    """Return the standard deviation of the finite values (Table 1's σ); None for under two."""
    finite = values[np.isfinite(values)]
    return float(np.std(finite)) if finite.size > 1 else None


def compared_rows(reference: np.ndarray, estimates: Sequence[np.ndarray]) -> np.ndarray:
    """(T, J) bool: where ``reference`` and every one of ``estimates`` (T, J each) are finite.

    Methods compared on these rows only are scored on the same samples.
    """
    common: np.ndarray = np.isfinite(reference)
    for values in estimates:
        common &= np.isfinite(values)
    return common
