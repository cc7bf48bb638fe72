"""A zero-lag reference fitted to the recording: an RTS smoother with maximum-likelihood noise.

The model is the Kalman baseline's (constant acceleration, white jerk of
density ``q`` rad²/s⁵, white angle noise of variance ``r`` rad²), run forward
and then backward (Rauch–Tung–Striebel), so that each sample's velocity and
acceleration use the whole recording. Per joint, ``q`` and ``r`` are the ones
that make the recorded angles most likely (the forward filter's innovations),
so the smoothing follows the motion and the noise of that recording at any
rate, uniform or uneven: no window span to choose. The smoother also gives
the posterior standard deviation of its velocity and acceleration, the
reference's own estimated error, which the tuner reports beside every figure
scored on it.

Numerics: the state is scaled to ``(angle, velocity·h₀, acceleration·h₀²)``
with h₀ the median step, so that its covariance has entries of one magnitude
at 30 Hz as at 1 kHz. In these units the model is the constant-acceleration
one with step ``s = h/h₀`` and jerk density ``ρ = q·h₀⁵/r`` relative to
``r = 1``; ``r`` then factors out of the likelihood in closed form
(r̂ = mean of ν²/S), leaving one variable, ``log ρ``, to search.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Optional

import numpy as np

from sihd_ros.estimation.compiled import jit

__all__ = ['NoiseFit', 'Smoothed', 'fit_noise', 'smooth']

#: Prior variance of the scaled velocity and acceleration at a segment's first
#: sample, in units of r: uninformative (10 rad/s at 30 Hz is ~1e7 r for r = 1e-8 rad²).
PRIOR = 1e10
#: Innovations of a segment's first samples left out of the likelihood (the
#: state is still being pinned down by the uninformative prior).
BURN_IN = 3
#: Search interval of log10 ρ: from a straight line to white noise on the velocity.
LOG_RHO_RANGE = (-24.0, 4.0)


@jit
def _predict(x0: float, x1: float, x2: float, p00: float, p01: float, p02: float, p11: float,
             p12: float, p22: float, s: float, rho: float
             ) -> tuple[float, float, float, float, float, float, float, float, float]:
    """One step of the scaled model: x ← F x, P ← F P Fᵀ + ρ Q(s) (upper triangle of P)."""
    half = 0.5 * s * s
    s3 = s * s * s
    a0 = p00 + s * p01 + half * p02
    a1 = p01 + s * p11 + half * p12
    a2 = p02 + s * p12 + half * p22
    b1 = p11 + s * p12
    b2 = p12 + s * p22
    return (x0 + s * x1 + half * x2, x1 + s * x2, x2,
            a0 + s * a1 + half * a2 + rho * s3 * s * s / 20.0,
            a1 + s * a2 + rho * s3 * s / 8.0,
            a2 + rho * s3 / 6.0,
            b1 + s * b2 + rho * s3 / 3.0,
            b2 + rho * half,
            p22 + rho * s)


@jit
def forward(y: np.ndarray, s: np.ndarray, start: np.ndarray, rho: float, xf: np.ndarray,
            pf: np.ndarray) -> tuple[float, float, int]:
    """Filter one joint in scaled units (r = 1); returns (Σ log S, Σ ν²/S, count).

    A non-finite ``y`` is skipped (``s`` of the next sample spans it); a segment
    starts at ``start`` (or at the first finite sample after it) from
    ``x = (y, 0, 0)``, ``P = diag(1, PRIOR, PRIOR)``. The filtered states are
    stored in ``xf`` (T, 3) and the covariances in ``pf`` (T, 6: p00 p01 p02
    p11 p12 p22) when these have T rows; give 0 rows to only score.
    """
    store = xf.shape[0] == y.shape[0]
    log_sum = 0.0
    norm_sum = 0.0
    count = 0
    pending = True
    since = 0
    x0 = x1 = x2 = 0.0
    p00 = p01 = p02 = p11 = p12 = p22 = 0.0
    for k in range(y.shape[0]):
        pending = pending or start[k]
        if not math.isfinite(y[k]):
            continue
        if pending:
            pending = False
            since = 0
            x0, x1, x2 = y[k], 0.0, 0.0
            p00, p01, p02, p11, p12, p22 = 1.0, 0.0, 0.0, PRIOR, 0.0, PRIOR
        else:
            x0, x1, x2, p00, p01, p02, p11, p12, p22 = _predict(
                x0, x1, x2, p00, p01, p02, p11, p12, p22, s[k], rho)
            innovation = y[k] - x0
            total = p00 + 1.0
            g0, g1, g2 = p00 / total, p01 / total, p02 / total
            x0, x1, x2 = x0 + g0 * innovation, x1 + g1 * innovation, x2 + g2 * innovation
            p11, p12, p22 = p11 - g1 * p01, p12 - g1 * p02, p22 - g2 * p02
            p00, p01, p02 = p00 - g0 * p00, p01 - g0 * p01, p02 - g0 * p02
            since += 1
            if since > BURN_IN:
                log_sum += math.log(total)
                norm_sum += innovation * innovation / total
                count += 1
        if store:
            xf[k, 0], xf[k, 1], xf[k, 2] = x0, x1, x2
            pf[k, 0], pf[k, 1], pf[k, 2] = p00, p01, p02
            pf[k, 3], pf[k, 4], pf[k, 5] = p11, p12, p22
    return log_sum, norm_sum, count


@jit
def _fill_symmetric(matrix: np.ndarray, p0: float, p1: float, p2: float, p3: float, p4: float,
                    p5: float) -> None:
    """Write the symmetric 3×3 matrix of an upper triangle (p00 p01 p02 p11 p12 p22)."""
    matrix[0, 0], matrix[0, 1], matrix[0, 2] = p0, p1, p2
    matrix[1, 0], matrix[1, 1], matrix[1, 2] = p1, p3, p4
    matrix[2, 0], matrix[2, 1], matrix[2, 2] = p2, p4, p5


@jit
def backward(y: np.ndarray, s: np.ndarray, start: np.ndarray, rho: float, xf: np.ndarray,
             pf: np.ndarray, xs: np.ndarray, variance: np.ndarray) -> np.ndarray:
    """Rauch–Tung–Striebel pass over one joint's filtered states, in scaled units.

    Writes the smoothed state ``xs`` (T, 3) and the diagonal of its covariance
    ``variance`` (T, 3); rows of non-finite ``y`` are NaN. Segments (see
    :func:`forward`) are smoothed apart: no information crosses a reset.
    With G = P Fᵀ P₊⁻¹ (P₊ the prediction to the next row)::

        xₛ = x + G (xₛ' − x₊),  Pₛ = P + G (Pₛ' − P₊) Gᵀ
    """
    xs[:] = np.nan
    variance[:] = np.nan
    following = -1  # the next finite row of the same segment, or -1
    smoothed = np.zeros((3, 3))  # Pₛ of ``following``
    filtered, gain, change = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
    shift = np.empty(3)
    for k in range(y.shape[0] - 1, -1, -1):
        if not math.isfinite(y[k]):
            continue
        p = pf[k]
        _fill_symmetric(filtered, p[0], p[1], p[2], p[3], p[4], p[5])
        if following < 0:
            xs[k] = xf[k]
            smoothed[:] = filtered
        else:
            step = s[following]
            half = 0.5 * step * step
            x0, x1, x2, q00, q01, q02, q11, q12, q22 = _predict(
                xf[k, 0], xf[k, 1], xf[k, 2], p[0], p[1], p[2], p[3], p[4], p[5], step, rho)
            # LDLᵀ of the prediction's covariance (3×3, positive definite): stable
            # where a cofactor inverse loses the velocity-angle correlation.
            l10, l20 = q01 / q00, q02 / q00
            d1 = q11 - l10 * q01
            l21 = (q12 - l20 * q01) / d1
            d2 = q22 - l20 * q02 - l21 * l21 * d1
            for i in range(3):  # row i of P Fᵀ, solved against the prediction's covariance
                b0 = filtered[i, 0] + step * filtered[i, 1] + half * filtered[i, 2]
                b1 = filtered[i, 1] + step * filtered[i, 2] - l10 * b0
                b2 = filtered[i, 2] - l20 * b0 - l21 * b1
                gain[i, 2] = b2 / d2
                gain[i, 1] = b1 / d1 - l21 * gain[i, 2]
                gain[i, 0] = b0 / q00 - l10 * gain[i, 1] - l20 * gain[i, 2]
            shift[0], shift[1], shift[2] = (xs[following, 0] - x0, xs[following, 1] - x1,
                                            xs[following, 2] - x2)
            _fill_symmetric(change, smoothed[0, 0] - q00, smoothed[0, 1] - q01,
                            smoothed[0, 2] - q02, smoothed[1, 1] - q11, smoothed[1, 2] - q12,
                            smoothed[2, 2] - q22)
            for i in range(3):
                xs[k, i] = xf[k, i] + gain[i, 0] * shift[0] + gain[i, 1] * shift[1] \
                    + gain[i, 2] * shift[2]
            for i in range(3):
                for j in range(3):
                    total = filtered[i, j]
                    for m in range(3):
                        total += gain[i, m] * (change[m, 0] * gain[j, 0]
                                               + change[m, 1] * gain[j, 1]
                                               + change[m, 2] * gain[j, 2])
                    smoothed[i, j] = total
        for i in range(3):
            variance[k, i] = smoothed[i, i]
        following = -1 if _segment_start(y, start, k) else k
    return xs


@jit
def _segment_start(y: np.ndarray, start: np.ndarray, k: int) -> bool:
    """Whether finite row ``k`` starts a segment (as :func:`forward` decides)."""
    for i in range(k, -1, -1):
        if i < k and math.isfinite(y[i]):
            return False
        if start[i]:
            return True
    return True


@dataclass(frozen=True)
class NoiseFit:
    """The maximum-likelihood noise of one joint.

    Attributes:
        jerk_density: q (rad²/s⁵).
        angle_variance: r (rad²).
        samples: Innovations the likelihood used.
        at_bound: The fit stopped at an end of :data:`LOG_RHO_RANGE` (the model
            does not describe the joint: at rest it is a straight line).
    """

    jerk_density: float
    angle_variance: float
    samples: int
    at_bound: bool


@dataclass(frozen=True)
class Smoothed:
    """The smoother's output, (T, J) arrays (NaN where the angle is).

    Attributes:
        position, velocity, acceleration: Smoothed estimates (rad, rad/s, rad/s²).
        velocity_std, acceleration_std: Their posterior standard deviations.
        fits: The noise of each joint.
    """

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    velocity_std: np.ndarray
    acceleration_std: np.ndarray
    fits: tuple[NoiseFit, ...]


def _scaled_steps(steps: np.ndarray, unit: float) -> np.ndarray:
    return np.ascontiguousarray(np.where(np.isfinite(steps) & (steps > 0), steps, unit) / unit)


def _profile(y: np.ndarray, s: np.ndarray, start: np.ndarray, log_rho: float
             ) -> tuple[float, float, int]:
    """(negative log-likelihood per innovation, r̂, count) at ρ = 10**log_rho."""
    empty = np.empty((0, 3)), np.empty((0, 6))
    log_sum, norm_sum, count = forward(y, s, start, 10.0 ** log_rho, *empty)
    if count == 0 or norm_sum <= 0:
        return math.inf, math.nan, count
    r = norm_sum / count
    return 0.5 * (log_sum / count + math.log(r) + 1.0), r, count


def fit_noise(y: np.ndarray, steps: np.ndarray, start: np.ndarray, unit: float
              ) -> tuple[float, NoiseFit]:
    """Fit ρ (and r) of one joint by maximum likelihood; returns (ρ, the fit).

    A grid of one point a decade finds the basin, then a golden-section search
    refines it to 0.01 decade.

    Args:
        y: (T,) angles (rad); non-finite ones are skipped.
        steps: (T,) steps since the previous used sample (s).
        start: (T,) bool, segment starts.
        unit: h₀, the median step (s).
    """
    s = _scaled_steps(steps, unit)
    low, high = LOG_RHO_RANGE
    grid = np.arange(low, high + 0.5, 1.0)
    costs = [_profile(y, s, start, g)[0] for g in grid]
    best = int(np.argmin(costs))
    a, b = grid[max(best - 1, 0)], grid[min(best + 1, grid.size - 1)]
    ratio = (math.sqrt(5.0) - 1.0) / 2.0
    c, d = b - ratio * (b - a), a + ratio * (b - a)
    fc, fd = _profile(y, s, start, c)[0], _profile(y, s, start, d)[0]
    while b - a > 0.01:
        if fc < fd:
            b, d, fd = d, c, fc
            c = b - ratio * (b - a)
            fc = _profile(y, s, start, c)[0]
        else:
            a, c, fc = c, d, fd
            d = a + ratio * (b - a)
            fd = _profile(y, s, start, d)[0]
    log_rho = 0.5 * (a + b)
    _, r, count = _profile(y, s, start, log_rho)
    rho = 10.0 ** log_rho
    at_bound = log_rho < low + 0.5 or log_rho > high - 0.5
    return rho, NoiseFit(rho * r / unit ** 5, r, count, at_bound)


def smooth(angles: np.ndarray, steps: np.ndarray, reset: Optional[np.ndarray] = None,
           unit: Optional[float] = None) -> Smoothed:
    """Smooth (T, J) angles with each joint's maximum-likelihood noise.

    Args:
        angles: (T, J) angles (rad); NaN samples are skipped.
        steps: (T, J) steps since each joint's previous used sample (s), as the
            estimators take them.
        reset: Optional (T, J) bool, where a joint starts again (a gap): the
            smoother does not bridge it.
        unit: h₀ (s); default the median of the finite positive steps.

    Returns:
        The smoothed estimates and their standard deviations.
    """
    angles = np.asarray(angles, dtype=np.float64)
    steps = np.broadcast_to(np.asarray(steps, dtype=np.float64), angles.shape)
    if unit is None:
        usable = steps[np.isfinite(steps) & (steps > 0)]
        unit = float(np.median(usable)) if usable.size else 1.0
    starts = (np.zeros(angles.shape, dtype=bool) if reset is None
              else np.asarray(reset, dtype=bool))
    out = np.full((5,) + angles.shape, np.nan)
    fits = []
    for j in range(angles.shape[1]):
        y = np.ascontiguousarray(angles[:, j])
        start = np.ascontiguousarray(starts[:, j])
        rho, fit = fit_noise(y, steps[:, j], start, unit)
        fits.append(fit)
        s = _scaled_steps(steps[:, j], unit)
        xf, pf = np.zeros((y.size, 3)), np.zeros((y.size, 6))
        forward(y, s, start, rho, xf, pf)
        xs, variance = np.empty((y.size, 3)), np.empty((y.size, 3))
        backward(y, s, start, rho, xf, pf, xs, variance)
        scale = np.array([1.0, unit, unit * unit])
        out[0:3, :, j] = (xs / scale).T
        with np.errstate(invalid='ignore'):
            out[3, :, j] = np.sqrt(variance[:, 1] * fit.angle_variance) / unit
            out[4, :, j] = np.sqrt(variance[:, 2] * fit.angle_variance) / unit ** 2
    return Smoothed(out[0], out[1], out[2], out[3], out[4], tuple(fits))
