"""Backward difference, the paper's baseline (Table 1, Fig. 7)."""

from __future__ import annotations

import numpy as np

from sihd_ros.estimation.inputs import ArrayLike, Estimate


def backward_difference(y: ArrayLike, h: ArrayLike) -> Estimate:
    """Differentiate twice by backward differences (Matlab ``diff`` divided by h).

    Args:
        y: Samples, (T,) or (T, J).
        h: Step: scalar, or length-T (``h[k] = t_k - t_{k-1}``), or (T, J).

    Returns:
        Estimate: position = ``y``, velocity NaN at the first sample,
        acceleration NaN at the first two.
    """
    samples = np.asarray(y, dtype=np.float64)
    steps = np.asarray(h, dtype=np.float64)
    if steps.ndim == 1 and samples.ndim == 2:
        steps = steps[:, None]
    steps = np.broadcast_to(steps, samples.shape)
    velocity = np.full(samples.shape, np.nan)
    acceleration = np.full(samples.shape, np.nan)
    velocity[1:] = np.diff(samples, axis=0) / steps[1:]
    acceleration[2:] = np.diff(velocity[1:], axis=0) / steps[2:]
    return Estimate(samples.copy(), velocity, acceleration)
