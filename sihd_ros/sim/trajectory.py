"""Piecewise quintic 6-DoF platform trajectories with exact derivatives."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np
import numpy.typing as npt

#: Pose coordinates: x, y, z (m) and roll, pitch, yaw (rad, R = Rz·Ry·Rx).
POSE_SIZE = 6
#: One step of a plan for :func:`moves`: ``('hold', duration)``, ``('move', duration,
#: pose)`` or ``('cruise', ramp, duration, velocity)``.
Step = tuple[Any, ...]


@dataclass(frozen=True)
class Knot:
    """Pose, velocity and acceleration (6-vectors) at one end of a segment."""

    pose: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray

    @staticmethod
    def rest(pose: npt.ArrayLike) -> Knot:
        """Return a knot at rest at ``pose``."""
        return Knot(np.asarray(pose, float), np.zeros(POSE_SIZE), np.zeros(POSE_SIZE))


def quintic_coefficients(start: Knot, end: Knot, duration: float) -> np.ndarray:
    """Coefficients c0…c5 (6, POSE_SIZE) of the quintic joining two knots."""
    t = duration
    p0, v0, a0 = start.pose, start.velocity, start.acceleration
    p1, v1, a1 = end.pose, end.velocity, end.acceleration
    return np.stack([
        p0, v0, a0 / 2,
        (20 * (p1 - p0) - (8 * v1 + 12 * v0) * t - (3 * a0 - a1) * t ** 2) / (2 * t ** 3),
        (30 * (p0 - p1) + (14 * v1 + 16 * v0) * t + (3 * a0 - 2 * a1) * t ** 2)
        / (2 * t ** 4),
        (12 * (p1 - p0) - 6 * (v1 + v0) * t - (a0 - a1) * t ** 2) / (2 * t ** 5),
    ])


class Trajectory:
    """A sequence of quintic segments; velocity may jump between segments.

    Args:
        segments: ``(t0, t1, start, end)`` tuples, contiguous in time.
    """

    def __init__(self, segments: list[tuple[float, float, Knot, Knot]]) -> None:
        self.starts = np.array([s[0] for s in segments])
        self.end_time = segments[-1][1]
        self.coefficients = np.stack([quintic_coefficients(a, b, t1 - t0)
                                      for t0, t1, a, b in segments])

    def evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return pose, velocity and acceleration (each (T, 6)) at times ``t``.

        A time exactly at a segment boundary belongs to the later segment.
        """
        t = np.asarray(t, dtype=float)
        index = np.clip(np.searchsorted(self.starts, t, side='right') - 1, 0, None)
        tau = (t - self.starts[index])[:, None]
        c = self.coefficients[index]  # (T, 6 coefficients, 6 coordinates)
        powers = tau[:, :, None] ** np.arange(6)[None, :, None]
        pose = np.einsum('tkc,tkc->tc', c, np.broadcast_to(powers, c.shape))
        d1 = np.arange(1, 6)[None, :, None] * c[:, 1:] * powers[:, :5]
        d2 = (np.arange(2, 6) * np.arange(1, 5))[None, :, None] * c[:, 2:] * powers[:, :4]
        return pose, d1.sum(axis=1), d2.sum(axis=1)


def moves(plan: Sequence[Step], start_pose: npt.ArrayLike) -> Trajectory:
    """Build a trajectory from a plan of steps.

    Each step is ``('hold', duration)``, ``('move', duration, pose)`` (rest to
    rest, minimum jerk), or ``('cruise', ramp, duration, velocity)``: a smooth
    ramp to a constant velocity, held, then stopped abruptly (the velocity
    drops to zero at the end of the step, as in the paper's run at 60 s).
    """
    segments = []
    time = 0.0
    knot = Knot.rest(start_pose)
    for step in plan:
        kind = step[0]
        if kind == 'hold':
            segments.append((time, time + step[1], knot, knot))
            time += step[1]
        elif kind == 'move':
            end = Knot.rest(step[2])
            segments.append((time, time + step[1], knot, end))
            time += step[1]
            knot = end
        elif kind == 'cruise':
            ramp, duration, velocity = step[1], step[2], np.asarray(step[3], float)
            ramp_end = Knot(knot.pose + velocity * ramp / 2, velocity, np.zeros(POSE_SIZE))
            segments.append((time, time + ramp, knot, ramp_end))
            cruise_end = Knot(ramp_end.pose + velocity * (duration - ramp), velocity,
                              np.zeros(POSE_SIZE))
            segments.append((time + ramp, time + duration, ramp_end, cruise_end))
            time += duration
            knot = Knot.rest(cruise_end.pose)
        else:
            raise ValueError(f'unknown trajectory step {kind!r}')
    return Trajectory(segments)
