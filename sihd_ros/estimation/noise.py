"""The encoder's own noise, per joint, from the angles an estimator takes.

White angle noise of variance r gives second differences of variance 6r (the
motion adds about h²·jerk, negligible at encoder rates), so r is estimated as
var(second difference) / 6 over each joint's finite samples, taken in order
(NaN rows, such as samples ``skip_stale`` skipped, are left out rather than
cutting the sequence). An encoder quantises: its smallest nonzero increment
between consecutive samples, the **resolution** q, bounds the error from below
by the uniform quantisation noise q² / 12, which is the estimate's floor.
When the samples give no variance above it (fewer than
:data:`MIN_SECOND_DIFFERENCES` second differences, all of them zero or at the
level of rounding) the floor is the estimate, and the joint is marked
``from_resolution`` so that the tools can say so. A joint
whose angle never changes has no estimate at all (NaN).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ['AngleNoise', 'angle_noise', 'MIN_SECOND_DIFFERENCES', 'without_repeats']

#: Fewest second differences a variance is taken from.
MIN_SECOND_DIFFERENCES = 2


@dataclass(frozen=True)
class AngleNoise:
    """Angle noise per joint.

    Attributes:
        variance: (J,) r (rad²): max(var(second difference) / 6, q² / 12);
            NaN when the angle never changes (no information at all).
        resolution: (J,) q, the smallest nonzero increment between consecutive
            finite samples (rad), NaN when there is none.
        from_resolution: (J,) bool, the samples gave no variance above the
            quantisation floor: ``variance`` is q² / 12.
    """

    variance: np.ndarray
    resolution: np.ndarray
    from_resolution: np.ndarray

    @property
    def sigma(self) -> np.ndarray:
        """(J,) standard deviation of the angle noise (rad), NaN where unknown."""
        sigma: np.ndarray = np.sqrt(self.variance)
        return sigma


def angle_noise(angles: np.ndarray) -> AngleNoise:
    """Estimate each joint's angle noise from (T, J) or (T,) angles (NaN: no sample).

    Returns:
        The noise of each column (one column for (T,) input).
    """
    values = np.asarray(angles, dtype=np.float64)
    values = values.reshape(values.shape[0], -1)
    n_joints = values.shape[1]
    variance = np.full(n_joints, np.nan)
    resolution = np.full(n_joints, np.nan)
    from_resolution = np.zeros(n_joints, dtype=bool)
    for j in range(n_joints):
        column = values[:, j]
        taken = column[np.isfinite(column)]
        increments = np.abs(np.diff(taken))
        moved = increments[increments > 0]
        if moved.size:
            resolution[j] = moved.min()
        floor = resolution[j] ** 2 / 12.0
        second = np.diff(taken, 2)
        measured = float(np.var(second)) / 6.0 if second.size >= MIN_SECOND_DIFFERENCES else 0.0
        if measured > floor:  # then some increment is nonzero: the floor is known
            variance[j] = measured
        elif moved.size:
            variance[j], from_resolution[j] = floor, True
    return AngleNoise(variance, resolution, from_resolution)


def without_repeats(angles: np.ndarray) -> np.ndarray:
    """Return (T, J) angles with NaN where a sample repeats its joint's previous finite one.

    An exact repeat carries no new information about the angle (a driver
    publishing faster than its encoder updates): left in, it makes a
    staircase whose second differences understate the noise.
    """
    values = np.array(angles, dtype=np.float64).reshape(len(angles), -1)
    for j in range(values.shape[1]):
        taken = np.flatnonzero(np.isfinite(values[:, j]))
        repeated = taken[1:][np.diff(values[taken, j]) == 0]
        values[repeated, j] = np.nan
    return values
