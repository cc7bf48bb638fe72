"""Diop et al. observer as FIR filters, against per-window least squares."""

from __future__ import annotations

from bench.reference import diop_reference
import numpy as np
import pytest

from sihd_ros.estimation import diop_taps, diop_uniform
from sihd_ros.estimation.diop import diop_resampled

H = 1e-3


@pytest.mark.parametrize('at', ['center', 'end'])
@pytest.mark.parametrize('degree', [2, 3, 4])
def test_exact_on_polynomials_with_offset(at: str, degree: int) -> None:
    t = np.arange(8001) * H
    coef = [500.0, 1.3, -0.7, 0.25, -0.04][:degree + 1]
    poly = np.polynomial.Polynomial(coef)
    est = diop_uniform(poly(t), H, window=2000, degree=degree, at=at)
    lag = 2000 if at == 'end' else 1000
    valid = slice(lag, t.size - 2000 + lag)
    assert np.isnan(est.velocity[:lag]).all()
    assert np.isnan(est.velocity[valid.stop:]).all()
    np.testing.assert_allclose(est.position[valid], poly(t[valid]), rtol=0, atol=1e-9)
    np.testing.assert_allclose(est.velocity[valid], poly.deriv(1)(t[valid]),
                               rtol=0, atol=1e-8)
    np.testing.assert_allclose(est.acceleration[valid], poly.deriv(2)(t[valid]),
                               rtol=0, atol=1e-7)


@pytest.mark.parametrize('at', ['center', 'end'])
def test_equals_per_window_least_squares(at: str) -> None:
    rng = np.random.default_rng(5)
    n = 9000
    t = np.arange(n) * H
    y = np.stack([300 + np.sin(2 * t) + 1e-3 * rng.standard_normal(n),
                  -120 + np.cumsum(rng.standard_normal(n)) * 1e-3], axis=1)
    est = diop_uniform(y, H, window=2000, degree=4, at=at)
    lag = 2000 if at == 'end' else 1000
    for index in rng.integers(lag, n - 2000 + lag, 12):
        for j in range(2):
            want = diop_reference(y[:, j], H, int(index), 2000, 4, at)
            got = [est.position[index, j], est.velocity[index, j],
                   est.acceleration[index, j]]
            np.testing.assert_allclose(got, want, rtol=1e-7, atol=1e-9)


def test_taps_sum_to_one_and_zero_where_savgol_coeffs_fails() -> None:
    for at in ('center', 'end'):
        taps = diop_taps(2000, 4, H, at)
        assert taps[0].sum() == pytest.approx(1.0, abs=1e-12)
        assert taps[1].sum() == pytest.approx(0.0, abs=1e-9)
        assert taps[2].sum() == pytest.approx(0.0, abs=1e-9)


def test_short_signal_is_all_nan_and_bad_arguments_are_refused() -> None:
    assert np.isnan(diop_uniform(np.zeros(100), H).velocity).all()
    with pytest.raises(ValueError, match='at'):
        diop_uniform(np.zeros(5000), H, at='middle')
    with pytest.raises(ValueError, match='degree'):
        diop_uniform(np.zeros(5000), H, window=10, degree=11)
    with pytest.raises(ValueError, match='window'):
        diop_uniform(np.zeros(5000), H, window=0)
    with pytest.raises(ValueError, match='h'):
        diop_uniform(np.zeros(5000), -H)


def uneven_times(kind: str) -> np.ndarray:
    """About 20 s at ~91 Hz: alternating 10/12 ms steps, or 11 ms ± 30 % jitter."""
    rng = np.random.default_rng(3)
    if kind == 'alternating':
        steps = np.tile([0.010, 0.012], 900)
    else:
        steps = 0.011 * (1 + rng.uniform(-0.3, 0.3, 1800))
    return 1.7 + np.r_[0.0, np.cumsum(steps)]


@pytest.mark.parametrize('kind', ['alternating', 'jittered'])
def test_uneven_steps_keep_the_velocity_gain(kind: str) -> None:
    """Issue 9 #3: a quartic with known derivatives, velocity gain within 0.1 %."""
    t = uneven_times(kind)
    poly = np.polynomial.Polynomial([300.0, 0.8, -0.3, 0.04, -0.0015])
    y = np.stack([poly(t), -poly(t)], axis=1)
    step = float(np.median(np.diff(t)))
    window = int(round(2.0 / step))
    est = diop_resampled(t, y, step, window, 4)
    valid = np.isfinite(est.velocity[:, 0])
    assert valid.sum() > 0.8 * t.size
    want = poly.deriv(1)(t[valid])
    gain = est.velocity[valid, 0] @ want / (want @ want)
    assert abs(gain - 1) < 1e-3
    np.testing.assert_allclose(est.velocity[valid, 1], -est.velocity[valid, 0])
    np.testing.assert_allclose(est.velocity[valid, 0], want, rtol=0, atol=2e-3 * np.abs(
        want).max())
    np.testing.assert_allclose(est.acceleration[valid, 0], poly.deriv(2)(t[valid]), rtol=0,
                               atol=2e-2 * np.abs(poly.deriv(2)(t)).max())


def test_resampled_equals_the_uniform_filter_on_uniform_samples() -> None:
    rng = np.random.default_rng(2)
    t = np.arange(5000) * H
    y = 50 + np.sin(3 * t) + 1e-3 * rng.standard_normal(t.size)
    uniform = diop_uniform(y, H, 1000, 4)
    resampled = diop_resampled(t, y, H, 1000, 4)
    np.testing.assert_allclose(resampled.velocity, uniform.velocity, rtol=1e-9, atol=1e-9)
    assert np.isnan(diop_resampled(t[:10], y[:10], H, 1000, 4).velocity).all()
