"""One message through stamp timing and the cascade in a single compiled call.

The live node's per-message path: the same :func:`~sihd_ros.estimation.timing.sample_steps`
and :func:`~sihd_ros.estimation.kernel.run_cascade` as the block path (hence the same
numbers), without a dozen small numpy calls around them.
"""

from __future__ import annotations

import math

import numpy as np

from sihd_ros.estimation._jit import jit
from sihd_ros.estimation.kernel import run_cascade
from sihd_ros.estimation.timing import NOT_ADVANCING, sample_steps


@jit
def estimate_sample(stamp_ns, motor_angles, gear_ratio, last_ns, has_last, nominal_step,
                    max_gap_ns, coefficients, state, pending, inside_count, status_count,
                    stamps, present, steps, reset, status, angles, accepted, out):
    """Classify one message's samples, then step the cascade; returns rejected samples.

    Buffers (each with a leading dimension of 1 where the block kernels take T):
    ``stamps`` (1,), ``present``, ``steps``, ``reset``, ``status``, ``angles``,
    ``accepted`` (1, J) and ``out`` (3, 1, J): position, velocity, acceleration.
    """
    n_joints = motor_angles.shape[0]
    stamps[0] = stamp_ns
    for j in range(n_joints):
        present[0, j] = math.isfinite(motor_angles[j])
    sample_steps(stamps, present, last_ns, has_last, nominal_step, max_gap_ns, steps, reset,
                 status)
    rejected = 0
    for j in range(n_joints):
        code = status[0, j]
        status_count[j, code] += 1
        accepted[0, j] = present[0, j] and code != NOT_ADVANCING
        angles[0, j] = motor_angles[j] / gear_ratio if accepted[0, j] else np.nan
        rejected += code == NOT_ADVANCING
    run_cascade(angles, steps, reset, coefficients, state, pending, out[0], out[1], out[2],
                inside_count)
    return rejected
