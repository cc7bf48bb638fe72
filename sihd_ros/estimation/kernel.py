"""The SIHD-2 cascade kernel (docs/architecture.md §2–§3), shared by batch and streaming use.

State layout per joint: ``(z1, z2)`` of stage 1 then ``(z1, z2)`` of stage 2.
Parameter layout: see :meth:`CascadeParams.as_array`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from sihd_ros.estimation.arrays import BoolArray, Fields, FloatArray, IntArray
from sihd_ros.estimation.compiled import jit

__all__ = ['CascadeState', 'run_cascade', 'sihd2_step', 'skip_sample']


class CascadeState(NamedTuple):
    """The cascade's parameters and state for J joints, updated in place by :func:`run_cascade`.

    Attributes:
        coefficients: Packed parameters (10,), see :meth:`CascadeParams.as_array
            <sihd_ros.estimation.params.CascadeParams.as_array>`.
        state: (J, 4) stage-1 z1, z2, stage-2 z1, z2.
        pending: (J,) bool, joints waiting for their first input.
        inside_count: (J, 2) counts of E = 1 per stage.
        last_input: (J,) the last input stage 1 took (NaN: none since the
            joint's last reset), which a change of gains re-anchors to.
    """

    coefficients: FloatArray
    state: FloatArray
    pending: BoolArray
    inside_count: IntArray
    last_input: FloatArray


@jit
def sihd2_step(y: float, z1: float, z2: float, h: float, alpha: float, mu: float,
               lambda_a: float, lambda_b: float, theta_a: float, theta_b: float
               ) -> tuple[float, float, bool]:
    """Advance one SIHD-2 differentiator by one sample (paper eq. 27).

    Args:
        y: Input sample.
        z1: Estimate of the input before the sample.
        z2: Estimate of its derivative before the sample.
        h: Step since the previous sample, > 0.
        alpha: Homogeneity exponent in [0.5, 1).
        mu: Scaling gain.
        lambda_a: Gain of the z1 correction.
        lambda_b: Gain of the z2 correction.
        theta_a: Noise parameter of projector N1.
        theta_b: Noise parameter of projector N2.

    Returns:
        ``(z1, z2, inside)``: the new state and whether the error was inside
        the first projector's domain (E = 1).
    """
    e = y - z1
    abs_e = abs(e)
    root = abs_e ** (1.0 - alpha)  # |e|^(1-α), the one power evaluated
    inside = (1.0 - theta_a) * root < lambda_a * mu * h
    if inside:
        # h·λa·μ·|e|^α·N1 with N1 = (1-θa)[e]^(1-α)/(λa·μ·h) is exactly (1-θa)·e.
        z1_correction = (1.0 - theta_a) * e
        if (1.0 - theta_b) * root * root < lambda_b * mu * mu * h * h:
            # Likewise h·λb·μ²·|e|^(2α-1)·N2 is exactly (1-θb)·e/h.
            z2_correction = (1.0 - theta_b) * e / h
        else:
            # Outside SD', |e| > 0, so |e|^(2α-1) = |e| / |e|^(2(1-α)) is safe.
            z2_correction = h * lambda_b * mu * mu * math.copysign(abs_e / (root * root), e)
    else:
        # Outside SD, |e|^(1-α) > λa·μ·h/(1-θa) > 0, so the division is safe.
        z1_correction = h * lambda_a * mu * math.copysign(abs_e / root, e)
        z2_correction = 0.0
    z2_new = z2 + z2_correction
    return z1 + h * z2_new + z1_correction, z2_new, inside


@jit
def skip_sample(position: FloatArray, velocity: FloatArray, acceleration: FloatArray, k: int,
                j: int) -> None:
    """Mark sample k of joint j skipped: NaN outputs (its state is kept)."""
    position[k, j] = np.nan
    velocity[k, j] = np.nan
    acceleration[k, j] = np.nan


@jit
def run_cascade(y: FloatArray, h: FloatArray, reset: BoolArray, filter_state: Fields,
                position: FloatArray, velocity: FloatArray, acceleration: FloatArray) -> None:
    """Run the cascade over ``T`` samples of ``J`` joints, updating the state in place.

    A non-finite input skips that joint's sample: its state is kept and its
    outputs are NaN. A joint whose ``pending`` flag is set (or whose ``reset``
    is set at sample k) is initialised from its next finite input: stage 1
    ``z1 = y``, stage 2 ``z1`` = the stage-1 ``z2`` seed; the sample's output
    is that initial state, and its step ``h`` is not used. A ``reset`` also
    zeroes the velocity and acceleration seeds.

    Args:
        y: Inputs, shape (T, J).
        h: Steps, shape (T, J) (may be a broadcast view).
        reset: Re-initialise at that sample, shape (T, J) bool (may be a view).
        filter_state: The fields of a :class:`CascadeState` (see
            :data:`~sihd_ros.estimation.arrays.Fields`), updated.
        position: Output (T, J), stage-1 z1.
        velocity: Output (T, J), stage-1 z2.
        acceleration: Output (T, J), stage-2 z2.
    """
    named = CascadeState(*filter_state)
    coefficients, state, pending = named.coefficients, named.state, named.pending
    inside_count, last_input = named.inside_count, named.last_input
    alpha = coefficients[0]
    mu = coefficients[1]
    n_samples, n_joints = y.shape
    # Joints are independent: one joint at a time keeps its state in registers.
    for j in range(n_joints):
        z1a, z2a, z1b, z2b = state[j, 0], state[j, 1], state[j, 2], state[j, 3]
        waiting = pending[j]
        last = last_input[j]
        inside_a = 0
        inside_b = 0
        for k in range(n_samples):
            sample = y[k, j]
            if not math.isfinite(sample):
                skip_sample(position, velocity, acceleration, k, j)
                continue
            if reset[k, j]:
                z2a = 0.0
                z2b = 0.0
                waiting = True
            if waiting:
                waiting = False
                z1a = sample
                z1b = z2a
            else:
                step = h[k, j]
                z1a, z2a, inside = sihd2_step(
                    sample, z1a, z2a, step, alpha, mu, coefficients[2],
                    coefficients[3], coefficients[4], coefficients[5])
                inside_a += inside
                z1b, z2b, inside = sihd2_step(
                    z2a, z1b, z2b, step, alpha, mu, coefficients[6],
                    coefficients[7], coefficients[8], coefficients[9])
                inside_b += inside
            last = sample
            position[k, j] = z1a
            velocity[k, j] = z2a
            acceleration[k, j] = z2b
        state[j, 0], state[j, 1], state[j, 2], state[j, 3] = z1a, z2a, z1b, z2b
        pending[j] = waiting
        last_input[j] = last
        inside_count[j, 0] += inside_a
        inside_count[j, 1] += inside_b
