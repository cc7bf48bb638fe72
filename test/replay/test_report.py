"""The replay report's figures: lag estimates on gappy and uneven series."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sihd_ros.analysis.lag import estimate_lag, lag_correlation
from sihd_ros.bags.reader import JointStates
from sihd_ros.estimator.settings import load_config
from sihd_ros.replay.methods import REQUIRED
from sihd_ros.replay.pipeline import replay, ReplayOptions
from sihd_ros.replay.report import build_report


def test_lag_keeps_the_time_axis_through_nan_gaps() -> None:
    """--skip-stale leaves SIHD-2 NaN at 3 of 4 samples: the lag is still the true one."""
    t = np.arange(20000) * 1e-3
    reference = np.sin(2 * t) + np.sin(0.7 * t)
    delayed = np.sin(2 * (t - 0.100)) + np.sin(0.7 * (t - 0.100))
    delayed[np.arange(t.size) % 4 != 0] = np.nan
    assert estimate_lag(delayed, reference, 1e-3) == pytest.approx(0.100, abs=1e-3)
    # The gaps in the reference instead, and random rather than regular.
    gappy = reference.copy()
    gappy[np.random.default_rng(4).random(t.size) < 0.75] = np.nan
    exact = np.sin(2 * (t - 0.100)) + np.sin(0.7 * (t - 0.100))
    assert estimate_lag(exact, gappy, 1e-3) == pytest.approx(0.100, abs=1e-3)


def direct_correlation(estimate: np.ndarray, reference: np.ndarray, limit: int) -> np.ndarray:
    """Overlap-normalised correlation at each shift, by direct sums over the overlap."""
    n = estimate.size
    values = np.full(2 * limit + 1, -np.inf)
    for k, lag in enumerate(range(-limit, limit + 1)):
        a = estimate[max(lag, 0):n + min(lag, 0)]
        b = reference[max(-lag, 0):n - max(lag, 0)]
        both = np.isfinite(a) & np.isfinite(b)
        if both.sum() >= 16:
            values[k] = (a[both] * b[both]).sum() / np.sqrt(
                (a[both] ** 2).sum() * (b[both] ** 2).sum())
    return values


@pytest.mark.parametrize('gaps', [False, True])
def test_lag_correlation_equals_direct_sums(gaps: bool) -> None:
    """FFT sums (gap-free: running sums; short FFT sizes) equal the direct sums."""
    rng = np.random.default_rng(7)
    for _ in range(20):
        n, limit = int(rng.integers(200, 1500)), int(rng.integers(5, 150))
        t = np.arange(n) * 1e-2
        # A growing amplitude: each shift's normalisation differs.
        reference = (np.exp(4 * t / t[-1]) * np.sin(rng.uniform(0.5, 5) * t)
                     + 0.3 * rng.standard_normal(n))
        shift = int(rng.integers(-limit + 2, limit - 1))
        estimate = np.roll(reference, shift) + 0.3 * rng.standard_normal(n)
        if gaps:
            estimate[rng.random(n) < 0.3] = np.nan
            reference[rng.random(n) < 0.1] = np.nan
        expected = direct_correlation(estimate, reference, limit)
        np.testing.assert_allclose(lag_correlation(estimate, reference, limit), expected,
                                   rtol=1e-9, atol=1e-12)
        # The parabola moves the peak by less than a sample.
        lag = estimate_lag(estimate, reference, 1e-2, max_lag=limit * 1e-2)
        assert lag / 1e-2 == pytest.approx(np.argmax(expected) - limit, abs=0.5)


def replayed_rows(stamps_ns: np.ndarray, angles: np.ndarray):
    """Replay (T, J) motor angles at the given stamps; return the states, data, config."""
    names = tuple(f'j{k + 1}' for k in range(angles.shape[1]))
    config, _ = load_config(None, [('joint_names', list(names)), ('gear_ratio', 1.0)])
    stamps = np.asarray(stamps_ns, dtype=np.int64)
    states = JointStates(names, stamps, stamps.copy(), np.asarray(angles, float), stamps.size)
    options = ReplayOptions(methods=REQUIRED)
    return states, replay(states, None, config, options), config, options


def test_lag_step_is_the_mean_step_on_uneven_stamps() -> None:
    """Steps of 10, 10, 12 ms (median 10, mean 10.67): a known 0.1 s shift reads 0.1 s."""
    steps = np.resize([10_000_000, 10_000_000, 12_000_000], 3000)
    stamps = 1_700_000_000_000_000_000 + np.r_[0, np.cumsum(steps)]
    t = (stamps - stamps[0]) * 1e-9
    states, data, config, options = replayed_rows(stamps, np.sin(t)[:, None])
    # Give the report's lag a known answer: SIHD-2 exactly 0.1 s behind Diop in time.
    trace = data.trace
    seconds = trace.seconds
    methods = {**trace.methods,
               'diop': dataclasses.replace(trace.methods['diop'],
                                           velocity=np.cos(seconds)[:, None]),
               'sihd2': dataclasses.replace(trace.methods['sihd2'],
                                            velocity=np.cos(seconds - 0.1)[:, None])}
    data = dataclasses.replace(data, trace=dataclasses.replace(trace, methods=methods))
    report = build_report(states, data, config, options, 'uneven')
    lag = report.joints['j1'].sihd2_vs_diop['velocity'].lag_s
    assert lag == pytest.approx(0.1, abs=2e-3)
    assert report.lag_resolution_s == pytest.approx(32e-3 / 3, rel=1e-3)
