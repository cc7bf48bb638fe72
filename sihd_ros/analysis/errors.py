"""Error and noise measures of estimates: one compiled error sum for the replay and the tuner.

:class:`ErrorSums` gathers squared errors per joint block by block (the
replay's agreement and truth comparisons) or row set by row set (the tuner's
scored and steady rows); both go through :func:`add_error_sums`.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Optional, Sequence

import numpy as np

from sihd_ros.estimation.compiled import jit

__all__ = ['add_error_sums', 'compared_rows', 'ErrorSums', 'finite_std']


@jit
def add_error_sums(estimate: np.ndarray, rows: np.ndarray, reference: np.ndarray,
                   chosen: np.ndarray, squares: np.ndarray, count: np.ndarray,
                   largest: np.ndarray) -> None:
    """Add ``estimate[rows] - reference`` where chosen and finite, per joint, in place.

    Args:
        estimate: (T, J) full-rate estimate.
        rows: (R,) its rows compared.
        reference: (R, J) values compared with (zeros: ``estimate`` is the difference).
        chosen: (R, J) bool, the samples that count.
        squares: (J,) float sums of squares, updated.
        count: (J,) int counts, updated.
        largest: (J,) float largest |error|, updated.
    """
    n_rows, n_joints = reference.shape
    for i in range(n_rows):
        k = rows[i]
        for j in range(n_joints):
            if not chosen[i, j]:
                continue
            error = estimate[k, j] - reference[i, j]
            if not math.isfinite(error):
                continue
            squares[j] += error * error
            count[j] += 1
            largest[j] = max(largest[j], abs(error))


@dataclass
class ErrorSums:
    """Running sums of a (T, J) difference, per joint: squares, count, max |·|.

    NaN values are missing ones: they count in none of the sums.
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
        shape = difference.shape
        self.compare(difference, np.arange(shape[0]), np.broadcast_to(0.0, shape),
                     np.broadcast_to(True, shape))

    def compare(self, estimate: np.ndarray, rows: np.ndarray, reference: np.ndarray,
                chosen: np.ndarray) -> None:
        """Add ``estimate[rows] - reference`` where ``chosen`` (see :func:`add_error_sums`)."""
        add_error_sums(estimate, rows, reference, chosen, self.squares, self.count,
                       self.largest)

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
