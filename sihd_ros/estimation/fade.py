"""The published estimates move from the old filter's to the new one's after a switch.

A new filter warmed on the latest input (the state it would hold had it run
all along) differs from the old filter at the switch by the old one's error:
taking it at once would step every estimate by that much. A :class:`Fade`
adds the old filter's lead over the new one at the switch to the new
filter's estimates, shrinking linearly to nothing over ``seconds`` of each
joint's own steps: the output is continuous and ends as the new filter's.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from sihd_ros.estimation.arrays import BoolArray, FloatArray
from sihd_ros.estimation.motion import JointMotion

__all__ = ['Fade']


@dataclass
class Fade:
    """The old filter's lead at a switch, faded out over each joint's steps.

    Attributes:
        offset: (3, J) old minus new angle, velocity and acceleration at the
            switch; 0 where a joint has no state in both.
        seconds: Span of the fade (s), > 0.
        elapsed: (J,) seconds each joint has stepped since the switch.
    """

    offset: FloatArray
    seconds: float
    elapsed: FloatArray

    @classmethod
    def between(cls, old: JointMotion, new: JointMotion, seconds: float) -> Optional[Fade]:
        """Fade from ``old`` to ``new`` over ``seconds``; None if they agree or ``seconds`` = 0."""
        both = old.known & new.known
        offset = np.zeros((3, old.n_joints))
        for row, (was, now) in enumerate(((old.angle, new.angle), (old.velocity, new.velocity),
                                          (old.acceleration, new.acceleration))):
            offset[row, both] = was[both] - now[both]
        if seconds <= 0 or not offset.any():
            return None
        return cls(offset, float(seconds), np.zeros(old.n_joints))

    def _share(self, elapsed: FloatArray) -> FloatArray:
        """Share of the lead left after ``elapsed`` seconds of steps: 1 down to 0."""
        share: FloatArray = np.clip(1.0 - elapsed / self.seconds, 0.0, 1.0)
        return share

    def lead(self) -> FloatArray:
        """(3, J) what is left of the lead: what the last estimates had added."""
        lead: FloatArray = self.offset * self._share(self.elapsed)
        return lead

    def apply(self, steps: FloatArray, accepted: BoolArray, reset: BoolArray,
              estimates: tuple[FloatArray, FloatArray, FloatArray]) -> bool:
        """Add what is left of the lead to a block's accepted estimates (in place).

        Args:
            steps, accepted, reset: (T, J) steps taken, samples used, filter
                re-initialised (a joint's fade ends at its first reset).
            estimates: (T, J) angle, velocity, acceleration, changed in place.

        Returns:
            Whether any joint still has a lead to fade.
        """
        taken = np.where(accepted & ~reset, np.nan_to_num(steps), 0.0)
        if not taken.size:
            return bool(self.offset.any())
        taken[0] += self.elapsed  # summed in order: a block and its messages one by one agree
        elapsed = np.cumsum(taken, axis=0)
        weight = self._share(elapsed)
        weight[np.logical_or.accumulate(reset, axis=0) | ~accepted] = 0.0
        for row, estimate in enumerate(estimates):
            estimate += weight * self.offset[row]
        self.elapsed = elapsed[-1]
        self.offset[:, reset.any(axis=0)] = 0.0
        self.offset[:, self.elapsed >= self.seconds] = 0.0
        return bool(self.offset.any())
