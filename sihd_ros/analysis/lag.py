"""Lag of an estimate behind a reference, by cross-correlation over gaps."""

from __future__ import annotations

from typing import Optional

import numpy as np

from sihd_ros.analysis.rest import REST_SPEED

__all__ = ['CAUSAL_LEAD', 'estimate_lag', 'fft_length', 'lag_caveat', 'lag_correlation',
           'lag_limit', 'MIN_OVERLAP']

#: Fewest samples both series have, overall and at a shift, for a lag to be scored.
MIN_OVERLAP = 16
#: A causal estimate ahead of a measured reference by more than this (s, or that many
#: steps when longer) is an alias: on a periodic motion the correlation also peaks a
#: period away. A drive's own filtering may delay its velocity a little, hence the margin.
CAUSAL_LEAD = (0.1, 10)


def fft_length(n: int) -> int:
    """Smallest 5-smooth integer (2^i 3^j 5^k) >= ``n``: a fast FFT size."""
    best = 1 << max(0, int(n - 1).bit_length())
    fives = 1
    while fives < best:
        threes = fives
        while threes < best:
            twos = threes
            while twos < n:
                twos *= 2
            best = min(best, twos)
            threes *= 3
        fives *= 5
    return best


def lag_limit(size: int, step: float, max_lag: float) -> int:
    """Largest shift (samples) the lag search tries: ``max_lag`` s, within the series."""
    return max(1, min(size - 1, int(round(max_lag / step))))


def estimate_lag(estimate: np.ndarray, reference: np.ndarray, step: float,
                 max_lag: float = 1.0) -> Optional[float]:
    """Delay (s) of ``estimate`` behind ``reference``, by cross-correlation.

    Both are sampled every ``step`` s; the peak of :func:`lag_correlation` is
    refined by a parabola through its neighbours. Positive: ``estimate`` lags.
    """
    limit = lag_limit(estimate.size, step, max_lag)
    values = lag_correlation(estimate, reference, limit)
    if values is None:
        return None
    peak = int(np.argmax(values))
    if not np.isfinite(values[peak]):
        return None
    shift = float(peak - limit)
    if 0 < peak < values.size - 1:
        left, right = values[peak - 1], values[peak + 1]
        curvature = left - 2 * values[peak] + right
        if np.isfinite(curvature) and curvature < 0:
            shift += 0.5 * (left - right) / curvature
    return shift * step


def lag_correlation(estimate: np.ndarray, reference: np.ndarray,
                    limit: int) -> Optional[np.ndarray]:
    """Correlation of ``estimate[t + lag]`` with ``reference[t]``, lag = -limit … limit.

    NaN samples are missing ones: the series keep their time axis (a NaN counts
    as zero) and each shift is normalised over the samples both series have at
    that shift, so gaps (``--skip-stale`` leaves SIHD-2 NaN at skipped samples)
    do not shorten the time between the others. Pearson without removing means:
    a shifted copy scores exactly 1 at its shift, whatever the record length and
    the gaps. -inf where a shift has fewer than ``MIN_OVERLAP`` common samples or
    no energy; None when the series have no common non-zero samples.
    """
    estimate, reference = (np.asarray(x, dtype=float) for x in (estimate, reference))
    has_a, has_b = np.isfinite(estimate), np.isfinite(reference)
    both = has_a & has_b
    if both.sum() < MIN_OVERLAP or not (estimate[both].any() and reference[both].any()):
        return None
    a, b = np.where(has_a, estimate, 0.0), np.where(has_b, reference, 0.0)
    n = a.size
    lags = np.arange(-limit, limit + 1)
    # n + limit points: the circular correlation equals the linear one at every lag here.
    size = fft_length(n + limit)
    series = {'a': a, 'b': b}
    spectra: dict[str, np.ndarray] = {}

    def at_lags(x: str, y: str) -> np.ndarray:
        """``sum_t x[t + lag] y[t]`` at each lag."""
        for name in (x, y):
            if name not in spectra:
                spectra[name] = np.fft.rfft(series[name], size)
        c = np.fft.irfft(spectra[x] * np.conj(spectra[y]), size)
        at: np.ndarray = np.r_[c[-limit:], c[:limit + 1]]
        return at

    correlation = at_lags('a', 'b')
    if both.all():  # no gap: the sums over each overlap are differences of running sums
        running_a, running_b = (np.r_[0.0, np.cumsum(x * x)] for x in (a, b))
        ahead = np.maximum(lags, 0)  # estimate[ahead:n - behind] meets reference[behind:…]
        behind = np.maximum(-lags, 0)
        energy_a = running_a[n - behind] - running_a[ahead]
        energy_b = running_b[n - ahead] - running_b[behind]
        overlap = n - np.abs(lags)
    else:
        series.update(aa=a * a, bb=b * b, ma=has_a.astype(float), mb=has_b.astype(float))
        energy_a, energy_b = at_lags('aa', 'mb'), at_lags('ma', 'bb')
        overlap = np.rint(at_lags('ma', 'mb'))
    # Round-off leaves ~1e-16 of the total where the overlap holds no energy.
    scored = ((overlap >= MIN_OVERLAP) & (energy_a > 1e-9 * energy_a.max())
              & (energy_b > 1e-9 * energy_b.max()))
    values = np.full(lags.size, -np.inf)
    values[scored] = correlation[scored] / np.sqrt(energy_a[scored] * energy_b[scored])
    return values


def lag_caveat(estimate: np.ndarray, reference: np.ndarray, lag: Optional[float],
               step: float, at_rest: bool, max_lag: float = 1.0, *, causal: bool = False
               ) -> Optional[str]:
    """Why ``lag`` (from :func:`estimate_lag`) means nothing, or None when it holds.

    ``causal``: the estimate uses no future sample and the reference is a
    measurement, so a lead beyond :data:`CAUSAL_LEAD` is an alias.
    """
    if at_rest:
        return f'at rest (|Diop velocity| < {REST_SPEED:g} rad/s throughout)'
    if lag is None:
        return 'too few overlapping samples, or a zero signal'
    limit = lag_limit(estimate.size, step, max_lag) * step
    if abs(lag) >= limit - 1e-9 * step:
        return f'the correlation peaks at the search limit (±{limit:g} s)'
    lead = max(CAUSAL_LEAD[0], CAUSAL_LEAD[1] * step)
    if causal and lag < -lead:
        return (f'a causal estimate {-lag:.3g} s ahead of the measurement: the correlation '
                'peaks at an alias (a periodic motion)')
    return None
