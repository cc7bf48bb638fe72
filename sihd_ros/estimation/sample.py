"""Messages through stamp timing and a streaming filter in one compiled call.

The path of :class:`~sihd_ros.estimator.WinchEstimator` for a whole bag and
for the node's single messages alike: :func:`classify_samples` classifies the
samples (:func:`~sihd_ros.estimation.timing.sample_steps`), then the filter
steps over them, with no numpy calls in between. One entry point per filter,
each taking the filter's ``kernel_state()`` last: :func:`cascade_samples`
(SIHD-2, :func:`~sihd_ros.estimation.kernel.run_cascade`) and
:func:`kalman_samples` (:func:`~sihd_ros.estimation.kalman.run_kalman`), the
kernels the batch functions run.
"""

from __future__ import annotations

import math

import numpy as np

from sihd_ros.estimation.compiled import jit
from sihd_ros.estimation.kalman import run_kalman
from sihd_ros.estimation.kernel import run_cascade
from sihd_ros.estimation.timing import NOT_ADVANCING, sample_steps, STALE_SKIPPED

#: The (T, J) arrays of ``work``, in order: the filter's inputs (``work[:3]``), the
#: classification, the filter's outputs (``work[6:]``); their dtypes: :data:`WORK_TYPES`.
WORK = ('angles', 'steps', 'reset', 'present', 'status', 'accepted', 'position', 'velocity',
        'acceleration')
WORK_TYPES = (np.float64, np.float64, bool, bool, np.int8, bool, np.float64, np.float64,
              np.float64)


def work_arrays(shape: tuple[int, int]) -> tuple[np.ndarray, ...]:
    """Return the ``work`` arrays of ``shape`` (uninitialised)."""
    return tuple(np.empty(shape, dtype) for dtype in WORK_TYPES)


@jit
def classify_samples(stamps_ns, motor_angles, gear_ratio, clock, timing, status_count, work):
    """Classify T messages' samples and give the filter its inputs; returns rejected samples.

    Args:
        stamps_ns: (T,) int64 header stamps.
        motor_angles: (T, J) motor-shaft angles, NaN where absent.
        gear_ratio: Divides the motor angles.
        clock: Timing state (last_ns, has_last, used_ns, last_value, stale_count), see
            :func:`sample_steps` (:meth:`SampleClock.state
            <sihd_ros.estimation.timing.SampleClock.state>`), updated.
        timing: (nominal step (s) for zero stamps, longest gap (ns) that does not reset,
            skip stale samples), see :func:`sample_steps`.
        status_count: (J, n_status) counts, updated.
        work: (T, J) arrays, :data:`WORK` names them: ``angles`` (output-shaft, NaN
            where unused), ``steps`` and ``reset`` are the filter's inputs; ``present``
            is scratch; ``status`` the timing status and ``accepted`` whether the sample
            was used; the filter writes ``position``, ``velocity`` and ``acceleration``.
    """
    angles, steps, reset, present, status, accepted = work[:6]
    n_samples, n_joints = motor_angles.shape
    for k in range(n_samples):
        for j in range(n_joints):
            present[k, j] = math.isfinite(motor_angles[k, j])
    sample_steps(stamps_ns, motor_angles, present, *clock, *timing, steps, reset, status)
    rejected = 0
    for k in range(n_samples):
        for j in range(n_joints):
            code = status[k, j]
            status_count[j, code] += 1
            accepted[k, j] = present[k, j] and code != NOT_ADVANCING and code != STALE_SKIPPED
            angles[k, j] = motor_angles[k, j] / gear_ratio if accepted[k, j] else np.nan
            rejected += code == NOT_ADVANCING
    return rejected


@jit
def cascade_samples(stamps_ns, motor_angles, gear_ratio, clock, timing, status_count, work,
                    coefficients, state, pending, inside_count):
    """:func:`classify_samples`, then the SIHD-2 cascade; returns rejected samples.

    The filter state last: :meth:`Cascade.kernel_state
    <sihd_ros.estimation.cascade.Cascade.kernel_state>` (see :func:`run_cascade`).
    """
    rejected = classify_samples(stamps_ns, motor_angles, gear_ratio, clock, timing,
                                status_count, work)
    run_cascade(*work[:3], coefficients, state, pending, *work[6:], inside_count)
    return rejected


@jit
def kalman_samples(stamps_ns, motor_angles, gear_ratio, clock, timing, status_count, work,
                   coefficients, state, pending):
    """:func:`classify_samples`, then the Kalman filter; returns rejected samples.

    The filter state last: :meth:`KalmanFilter.kernel_state
    <sihd_ros.estimation.kalman.KalmanFilter.kernel_state>` (see :func:`run_kalman`).
    """
    rejected = classify_samples(stamps_ns, motor_angles, gear_ratio, clock, timing,
                                status_count, work)
    run_kalman(*work[:3], coefficients, state, pending, *work[6:])
    return rejected
