"""Per-joint sample steps from header stamps, shared by the node and the replay.

The step of a joint's sample is the difference of its stamp and the stamp of
that joint's previous accepted sample (drivers may split joints across
messages, and stamps come from the drive's clock, so arrival jitter never
enters the estimate).

A *stale* sample repeats its joint's previous position exactly while the
stamp advances (a driver publishing faster than its encoder updates). Stale
samples are counted per joint; with ``skip_stale`` they are skipped, so the
next real update steps over the whole interval since the last update. A
joint that repeats for ``max_gap`` or longer is at rest, not silent: that
repeat is then used (step: since the last sample used), and no reset occurs,
since a gap counts from the last sample *received*.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from sihd_ros.estimation.arrays import BoolArray, FloatArray, Int8Array, IntArray
from sihd_ros.estimation.compiled import jit

__all__ = ['ABSENT', 'ACCEPTED', 'BACKWARDS_RESET', 'ClockState', 'FIRST', 'GAP_RESET',
           'NOT_ADVANCING', 'sample_steps', 'SampleClock', 'STALE_SKIPPED', 'STATUS_NAMES',
           'StepRules', 'ZERO_STAMP']

#: Status of one joint's sample.
ACCEPTED = 0
FIRST = 1  # first sample of the joint: initialises its estimator
GAP_RESET = 2  # gap longer than max_gap: reset, initialise from this sample
BACKWARDS_RESET = 3  # stamp went backwards (replayed/restarted bag): reset
NOT_ADVANCING = 4  # same stamp as the previous sample: rejected
ZERO_STAMP = 5  # zero stamp: accepted with the nominal step
ABSENT = 6  # no finite sample of this joint in the message
STALE_SKIPPED = 7  # repeats the previous position (skip_stale): not used
STATUS_NAMES = ('accepted', 'first', 'gap_reset', 'backwards_reset',
                'not_advancing', 'zero_stamp', 'absent', 'stale_skipped')


class ClockState(NamedTuple):
    """Per-joint state of :func:`sample_steps`, (J,) arrays it updates in place.

    Attributes:
        last_ns: Stamp of each joint's last sample received (gaps and
            non-advancing stamps count from it).
        has_last: ``last_ns`` is valid.
        used_ns: Stamp of each joint's last sample used (steps count from it).
        last_value: Previous position of each joint.
        stale_count: Stale samples (used or skipped) of each joint.
    """

    last_ns: IntArray
    has_last: BoolArray
    used_ns: IntArray
    last_value: FloatArray
    stale_count: IntArray

    @classmethod
    def start(cls, n_joints: int) -> ClockState:
        """Return the state of ``n_joints`` joints that have no sample yet."""
        return cls(np.zeros(n_joints, dtype=np.int64), np.zeros(n_joints, dtype=bool),
                   np.zeros(n_joints, dtype=np.int64), np.full(n_joints, np.nan),
                   np.zeros(n_joints, dtype=np.int64))


class StepRules(NamedTuple):
    """Settings of :func:`sample_steps`.

    Attributes:
        nominal_step: Step (s) for zero stamps.
        max_gap_ns: Longest gap that does not reset.
        skip_stale: Skip stale samples shorter than ``max_gap_ns`` after the last used one.
    """

    nominal_step: float
    max_gap_ns: int
    skip_stale: bool


@jit
def sample_steps(stamps_ns: IntArray, values: FloatArray, present: BoolArray,
                 clock: ClockState, rules: StepRules, steps: FloatArray, reset: BoolArray,
                 status: Int8Array) -> None:
    """Classify every joint sample and compute its step (s).

    Args:
        stamps_ns: (T,) int64 header stamps.
        values: (T, J) positions, compared with the joint's previous one.
        present: (T, J) bool, the joint has a finite sample in that message.
        clock: The joints' timing state, updated.
        rules: The nominal step, the longest gap and whether stale samples are skipped.
        steps: (T, J) float output, the step of accepted samples.
        reset: (T, J) bool output, the estimator re-initialises there.
        status: (T, J) int8 output, one of the status constants.
    """
    last_ns, has_last, used_ns = clock.last_ns, clock.has_last, clock.used_ns
    last_value, stale_count = clock.last_value, clock.stale_count
    nominal_step, max_gap_ns, skip_stale = rules.nominal_step, rules.max_gap_ns, rules.skip_stale
    n_samples, n_joints = present.shape
    for k in range(n_samples):
        stamp = stamps_ns[k]
        for j in range(n_joints):
            steps[k, j] = nominal_step
            reset[k, j] = False
            if not present[k, j]:
                status[k, j] = ABSENT
                continue
            if stamp == 0:
                status[k, j] = ZERO_STAMP
                continue
            if not has_last[j]:
                status[k, j] = FIRST
            else:
                gap = stamp - last_ns[j]
                if gap == 0:
                    status[k, j] = NOT_ADVANCING
                    continue
                if gap < 0:
                    status[k, j] = BACKWARDS_RESET
                    reset[k, j] = True
                elif gap > max_gap_ns:
                    status[k, j] = GAP_RESET
                    reset[k, j] = True
                else:
                    if values[k, j] == last_value[j]:
                        stale_count[j] += 1
                        if skip_stale and stamp - used_ns[j] < max_gap_ns:
                            status[k, j] = STALE_SKIPPED
                            last_ns[j] = stamp
                            continue
                    status[k, j] = ACCEPTED
                    steps[k, j] = (stamp - used_ns[j]) * 1e-9
            last_ns[j] = stamp
            used_ns[j] = stamp
            last_value[j] = values[k, j]
            has_last[j] = True


class SampleClock:
    """Streaming state and settings of :func:`sample_steps` for J joints."""

    def __init__(self, n_joints: int, nominal_step: float, max_gap: float,
                 skip_stale: bool = False) -> None:
        self.state = ClockState.start(n_joints)
        self.configure(nominal_step, max_gap, skip_stale)

    def configure(self, nominal_step: float, max_gap: float, skip_stale: bool) -> None:
        """Apply new settings from the next sample (the state is kept)."""
        self.nominal_step = float(nominal_step)
        self.max_gap = float(max_gap)
        self.skip_stale = bool(skip_stale)
        self.rules = StepRules(self.nominal_step, int(round(self.max_gap * 1e9)),
                               self.skip_stale)

    @property
    def stale_count(self) -> IntArray:
        """Stale samples (position repeated while the stamp advanced), per joint."""
        return self.state.stale_count
