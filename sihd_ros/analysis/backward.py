"""Backward difference of the samples an estimator takes: the one rule of the replay and the tuner.

The smoothing ratio divides backward difference's noise by an estimate's, so
both tools difference the same samples: those the node's estimator takes
(``WinchEstimator.process``'s angles, NaN where it skips one: a rejected
message, a stale repeat with ``skip_stale``), each to the previous taken
sample of its joint over the step the estimator used (which spans the
skipped ones). A skipped row has no backward difference (NaN).
"""

from __future__ import annotations

import numpy as np

from sihd_ros.estimation import Estimate

__all__ = ['TakenBackwardDifference']


class TakenBackwardDifference:
    """Backward difference over blocks of taken samples, carrying each joint's last one."""

    def __init__(self, joints: int) -> None:
        """Start with no sample of any of ``joints`` joints."""
        self.position = np.full(joints, np.nan)
        self.velocity = np.full(joints, np.nan)

    def run(self, angles: np.ndarray, steps: np.ndarray, reset: np.ndarray) -> Estimate:
        """Backward difference of a (T, J) block of the estimator's angles, steps (s), resets.

        A reset (the estimator re-initialising: a gap, a stamp going back)
        starts the differences afresh: no difference spans it.
        """
        out = [np.full(angles.shape, np.nan) for _ in range(3)]
        for j in range(angles.shape[1]):
            taken = np.flatnonzero(np.isfinite(angles[:, j]))
            if not taken.size:
                continue
            y, h = angles[taken, j], steps[taken, j]
            # The previous block's last taken sample leads, so the first difference is to it.
            before = np.where(reset[taken, j], np.nan, np.r_[self.position[j], y[:-1]])
            velocity = (y - before) / h
            acceleration = (velocity - np.r_[self.velocity[j], velocity[:-1]]) / h
            out[0][taken, j] = y
            out[1][taken, j] = velocity
            out[2][taken, j] = acceleration
            self.position[j], self.velocity[j] = y[-1], velocity[-1]
        return Estimate(*out)
