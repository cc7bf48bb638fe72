"""Diop et al. sliding polynomial observer (paper §5.3) as FIR filters.

With uniform sampling the least-squares polynomial over a sliding window is
linear in the samples, so each derivative at the evaluation point is a fixed
FIR filter (the Savitzky–Golay idea). The taps are built on a scaled abscissa
with a QR solve, since ``scipy.signal.savgol_coeffs`` loses accuracy at
window 2000 / degree 4 (docs/architecture.md §4). The filters run by FFT overlap-save
with numpy (importing ``scipy.signal`` alone costs a second of start-up).

Uneven sampling (:func:`diop_resampled`): the samples are interpolated
linearly onto a uniform grid of the real time axis, filtered there, and the
outputs interpolated back at the real stamps. Linear interpolation of a
smooth signal errs by h²·q''/8 at most, which the window's fit averages to a
relative velocity error of order (h/W)², far below the step-ratio error of
taking every step as the median.
"""

from __future__ import annotations

import math

import numpy as np
from sihd_ros.estimation.inputs import ArrayLike, Estimate

EVALUATION_POINTS = ('center', 'end')


def window_offset(window: int, at: str) -> int:
    """Index, inside a window of ``window + 1`` samples, of the evaluation point."""
    if at not in EVALUATION_POINTS:
        raise ValueError(f'at = {at!r} must be one of {EVALUATION_POINTS}')
    return window if at == 'end' else window // 2


def diop_taps(window: int, degree: int, h: float, at: str = 'center') -> np.ndarray:
    """Return the (3, window + 1) taps giving value, velocity and acceleration.

    Row ``d`` applied to samples ``y[start : start + window + 1]`` (as a dot
    product) gives the d-th derivative of the least-squares polynomial at the
    evaluation point.

    Args:
        window: w, the window spans w + 1 samples.
        degree: N, the polynomial degree (1 <= N <= w).
        h: Sampling period (s).
        at: ``'center'`` (zero lag, offline) or ``'end'`` (causal).
    """
    if not (isinstance(window, (int, np.integer)) and window >= 1):
        raise ValueError(f'window = {window!r} must be an integer >= 1')
    if not (isinstance(degree, (int, np.integer)) and 1 <= degree <= window):
        raise ValueError(f'degree = {degree!r} must be an integer in [1, window]')
    if not (math.isfinite(h) and h > 0):
        raise ValueError(f'h = {h!r} must be positive and finite')
    position = window_offset(window, at)
    # Abscissa in window lengths about the evaluation point: well conditioned.
    x = (np.arange(window + 1) - position) / window
    q, r = np.linalg.qr(np.vander(x, degree + 1, increasing=True))
    pseudo_inverse = np.linalg.solve(r, q.T)  # row n: coefficient of x^n
    span = window * h
    taps = np.zeros((3, window + 1))
    for d in range(min(degree, 2) + 1):
        taps[d] = math.factorial(d) * pseudo_inverse[d] / span ** d
    return taps


def diop_uniform(y: ArrayLike, h: float, window: int = 2000, degree: int = 4,
                 at: str = 'center') -> Estimate:
    """Estimate angle, velocity and acceleration with the Diop et al. observer.

    Args:
        y: Samples, (T,) or (T, J), uniformly spaced by ``h``; finite.
        h: Sampling period (s).
        window: w (the paper's W = 2000; the fit uses w + 1 samples).
        degree: N (the paper's 4).
        at: ``'end'``: output i fits samples i-w … i (causal, lags);
            ``'center'``: output i fits i-w/2 … i+w/2 (offline, zero lag).

    Returns:
        Estimate shaped like ``y``, NaN where the window is incomplete.
    """
    samples = np.asarray(y, dtype=np.float64)
    taps = diop_taps(window, degree, float(h), at)
    position = window_offset(window, at)
    n = samples.shape[0]
    out = [np.full(samples.shape, np.nan) for _ in range(3)]
    if n <= window:
        return Estimate(*out)
    # Encoder angles can be hundreds of radians: filter the deviation from the
    # first sample (the value taps sum to 1, the derivative taps to 0).
    offset = samples[:1]
    deviation = samples - offset
    valid = slice(position, n - window + position)
    filtered = correlate_valid(deviation.reshape(n, -1), taps)
    for d in range(3):
        out[d][valid] = filtered[d].reshape(out[d][valid].shape)
    out[0][valid] += offset
    return Estimate(*out)


def correlate_valid(samples: np.ndarray, taps: np.ndarray) -> np.ndarray:
    """Apply FIR taps along the rows of ``samples`` where they fit whole (FFT overlap-save).

    Args:
        samples: (T, J) samples.
        taps: (D, M) filters; output ``d, i`` is ``taps[d] @ samples[i:i + M]``.

    Returns:
        (D, T - M + 1, J) filtered values.
    """
    filters, size = taps.shape
    count = samples.shape[0] - size + 1
    fft_size = 1 << (8 * size).bit_length()
    step = fft_size - size + 1
    spectra = np.fft.rfft(taps[:, ::-1], fft_size, axis=1)[:, :, None]
    out = np.empty((filters, count, samples.shape[1]))
    for start in range(0, count, step):
        stop = min(count, start + step)
        segment = np.fft.rfft(samples[start:stop + size - 1], fft_size, axis=0)
        whole = np.fft.irfft(segment[None] * spectra, fft_size, axis=1)
        out[:, start:stop] = whole[:, size - 1:size - 1 + stop - start]
    return out


def diop_resampled(seconds: np.ndarray, y: ArrayLike, step: float, window: int = 2000,
                   degree: int = 4, at: str = 'center') -> Estimate:
    """Diop et al. on unevenly spaced samples, evaluated at their own times.

    The grid is ``m * step`` for whole m (so calls on overlapping pieces of
    one recording share it); ``window`` counts grid steps. With ``at='end'``
    an output may use the input up to one grid step after its sample.

    Args:
        seconds: (T,) increasing sample times (s).
        y: Samples (T,) or (T, J), finite.
        step: Grid step (s).
        window: w in grid steps.
        degree: N.
        at: ``'center'`` or ``'end'``.

    Returns:
        Estimate shaped like ``y`` at ``seconds``, NaN where the window is incomplete.
    """
    times = np.asarray(seconds, dtype=np.float64)
    samples = np.asarray(y, dtype=np.float64)
    columns = samples.reshape(samples.shape[0], -1)
    grid = np.arange(math.ceil(times[0] / step), math.floor(times[-1] / step) + 1) * step
    if grid.size <= window:
        return Estimate(
            *(np.full(samples.shape, np.nan) for _ in range(3)))
    resampled = np.column_stack([np.interp(grid, times, c) for c in columns.T])
    on_grid = diop_uniform(resampled, step, window, degree, at)
    out = []
    for values in (on_grid.position, on_grid.velocity, on_grid.acceleration):
        back = np.column_stack([np.interp(times, grid, v, left=np.nan, right=np.nan)
                                for v in values.T])
        out.append(back.reshape(samples.shape))
    return Estimate(*out)
