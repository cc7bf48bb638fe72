"""The latest input of the estimator, per joint, in a preallocated ring buffer.

The node adds each message the estimator takes (its stamp and motor-shaft
angles, NaN where a joint is absent) with :meth:`InputWindow.add`, which
writes into arrays sized once: bounded memory, no allocation per message.
"""

from __future__ import annotations

import math
from typing import Optional

import numpy as np

__all__ = ['InputWindow']


class InputWindow:
    """The latest ``seconds`` of input at up to ``max_rate`` samples per second.

    Args:
        joints: Number of joints (columns).
        seconds: Span kept (s).
        max_rate: Rate (Hz) the buffer is sized for; faster input keeps fewer seconds.
    """

    def __init__(self, joints: int, seconds: float, max_rate: float) -> None:
        self.seconds = float(seconds)
        self.capacity = max(2, math.ceil(seconds * max_rate) + 1)
        self._stamps = np.zeros(self.capacity, np.int64)
        self._angles = np.zeros((self.capacity, joints))
        self._next = 0  # row the next sample goes to
        self.count = 0  # rows held
        #: Samples added since the window was made or cleared.
        self.added = 0

    @property
    def joints(self) -> int:
        """Give the number of columns, one per joint."""
        return int(self._angles.shape[1])

    def add(self, stamp_ns: int, motor_angles: np.ndarray) -> None:
        """Keep one message, dropping the oldest when full (no allocation)."""
        row = self._next
        self._stamps[row] = stamp_ns
        self._angles[row] = motor_angles
        self._next = (row + 1) % self.capacity
        if self.count < self.capacity:
            self.count += 1
        self.added += 1

    def clear(self) -> None:
        """Forget every sample (joints or gear ratio changed)."""
        self._next = self.count = self.added = 0

    def _order(self) -> np.ndarray:
        start = (self._next - self.count) % self.capacity
        return (start + np.arange(self.count)) % self.capacity

    def span(self) -> float:
        """Seconds between the oldest and the newest sample kept within ``seconds``."""
        if self.count < 2:
            return 0.0
        last = self._stamps[(self._next - 1) % self.capacity]
        first = self._stamps[(self._next - self.count) % self.capacity]
        return min(self.seconds, max(0.0, (int(last) - int(first)) * 1e-9))

    def latest(self, seconds: Optional[float] = None) -> tuple[np.ndarray, np.ndarray]:
        """Return copies of the samples of the last ``seconds`` s, oldest first: stamps, angles.

        Rows older than ``seconds`` (default: the window's) before the newest
        stamp are left out (a buffer sized for a faster rate holds more); a
        stamp going backwards (a replayed source) starts the window again at
        that sample.
        """
        seconds = self.seconds if seconds is None else min(seconds, self.seconds)
        order = self._order()
        stamps = self._stamps[order]
        if stamps.size > 1:
            back = np.flatnonzero(np.diff(stamps) < 0)
            if back.size:
                order, stamps = order[back[-1] + 1:], stamps[back[-1] + 1:]
        keep = stamps >= stamps[-1] - round(seconds * 1e9) if stamps.size else stamps > 0
        return stamps[keep], self._angles[order[keep]]
