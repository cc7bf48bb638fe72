"""The joint state every streaming filter gives and takes: a run-time switch carries it.

A switch from one filter to another (SIHD-2 ↔ Kalman, or a new Kalman noise
model) reads this state from the old filter and starts the new one from it,
so that a moving joint's estimate does not start again from rest.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sihd_ros.estimation.arrays import BoolArray, FloatArray

__all__ = ['JointMotion']


@dataclass(frozen=True)
class JointMotion:
    """Angle, velocity and acceleration of J joints, and which of them have a state.

    Attributes:
        angle: (J,) output-shaft angle (rad).
        velocity: (J,) angular velocity (rad/s).
        acceleration: (J,) angular acceleration (rad/s²).
        known: (J,) bool, the joint has received a sample since its last
            reset; the others wait for their next sample (as from a first one),
            and their values mean nothing.
    """

    angle: FloatArray
    velocity: FloatArray
    acceleration: FloatArray
    known: BoolArray

    def __post_init__(self) -> None:
        """Refuse arrays of different shapes (the message names them)."""
        shapes = {np.shape(a) for a in (self.angle, self.velocity, self.acceleration,
                                        self.known)}
        if len(shapes) != 1 or len(next(iter(shapes))) != 1:
            raise ValueError(f'JointMotion needs four (J,) arrays, got shapes {sorted(shapes)}')

    @property
    def n_joints(self) -> int:
        """Number of joints."""
        return int(self.known.size)
