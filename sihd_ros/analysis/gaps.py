"""Gap filling for the FIR references (Diop et al., backward difference)."""

from __future__ import annotations

import numpy as np

__all__ = ['fill_gaps']


def fill_gaps(angles: np.ndarray) -> np.ndarray:
    """Linearly interpolate NaN samples per joint, over rows (for the FIR references)."""
    filled = angles.copy()
    rows = np.arange(angles.shape[0])
    for j in range(angles.shape[1]):
        missing = ~np.isfinite(filled[:, j])
        if missing.any() and not missing.all():
            filled[missing, j] = np.interp(rows[missing], rows[~missing], filled[~missing, j])
    return filled
