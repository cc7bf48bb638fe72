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

import numpy as np

from sihd_ros.estimation.compiled import jit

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


@jit
def sample_steps(stamps_ns, values, present, last_ns, has_last, used_ns, last_value,
                 stale_count, nominal_step, max_gap_ns, skip_stale, steps, reset, status):
    """Classify every joint sample and compute its step (s).

    Args:
        stamps_ns: (T,) int64 header stamps.
        values: (T, J) positions, compared with the joint's previous one.
        present: (T, J) bool, the joint has a finite sample in that message.
        last_ns: (J,) int64 stamp of each joint's last sample received (gaps
            and non-advancing stamps count from it); updated.
        has_last: (J,) bool, ``last_ns`` is valid; updated.
        used_ns: (J,) int64 stamp of each joint's last sample used (steps
            count from it); updated.
        last_value: (J,) previous position of each joint; updated.
        stale_count: (J,) int64 count of stale samples (used or skipped); updated.
        nominal_step: Step (s) for zero stamps.
        max_gap_ns: Longest gap that does not reset.
        skip_stale: Skip stale samples shorter than ``max_gap_ns`` after the last used one.
        steps: (T, J) float output, the step of accepted samples.
        reset: (T, J) bool output, the estimator re-initialises there.
        status: (T, J) int8 output, one of the status constants.
    """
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
        self.nominal_step = float(nominal_step)
        self.max_gap = float(max_gap)
        self.skip_stale = bool(skip_stale)
        self.last_ns = np.zeros(n_joints, dtype=np.int64)
        self.has_last = np.zeros(n_joints, dtype=bool)
        self.used_ns = np.zeros(n_joints, dtype=np.int64)
        self.last_value = np.full(n_joints, np.nan)
        #: Stale samples (position repeated while the stamp advanced), per joint.
        self.stale_count = np.zeros(n_joints, dtype=np.int64)

    def state(self) -> tuple[np.ndarray, ...]:
        """(last_ns, has_last, used_ns, last_value, stale_count), updated in place."""
        return self.last_ns, self.has_last, self.used_ns, self.last_value, self.stale_count
