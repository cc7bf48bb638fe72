"""Diop et al. as the offline reference: the rule for even and uneven stamps.

On stamps within :data:`~sihd_ros.analysis.sampling.UNIFORM_TOLERANCE` of a
uniform grid the observer runs as FIR filters at the median step; otherwise
on the real time axis (:func:`~sihd_ros.estimation.diop.diop_resampled`),
over the rows whose stamp advances the clock
(:func:`~sihd_ros.analysis.sampling.advancing_clock`). The replay and the
tuner both fit it here.
"""

from __future__ import annotations

from typing import Optional

import numpy as np

from sihd_ros.analysis.diop_settings import DIOP_AT, DIOP_DEGREE
from sihd_ros.estimation.diop import diop_resampled, diop_uniform
from sihd_ros.estimation.inputs import Estimate

__all__ = ['fit_diop']


def fit_diop(seconds: np.ndarray, angles: np.ndarray, step: float, window: int,
             degree: int = DIOP_DEGREE, at: str = DIOP_AT,
             advancing: Optional[np.ndarray] = None) -> Estimate:
    """Diop et al. over consecutive rows of a recording.

    Args:
        seconds: (T,) row times (s).
        angles: (T, J) angles without gaps (:func:`~sihd_ros.analysis.gaps.fill_gaps`).
        step: The median step (s): the FIR step, or the grid step on uneven stamps.
        window: w in (grid) steps.
        degree: N.
        at: ``'center'`` or ``'end'``.
        advancing: None for uniform stamps (the FIR path); else (T,) bool, the
            rows whose stamp advances the recording's clock, the only ones fit.

    Returns:
        The estimate on every row; NaN where the window is incomplete and on
        rows that do not advance.
    """
    if advancing is None:
        return diop_uniform(angles, step, window, degree, at)
    out = [np.full(angles.shape, np.nan) for _ in range(3)]
    if advancing.sum() > 1:
        fit = diop_resampled(seconds[advancing], angles[advancing], step, window, degree, at)
        for values, fitted in zip(out, (fit.position, fit.velocity, fit.acceleration)):
            values[advancing] = fitted
    return Estimate(*out)
