"""The constant-acceleration Kalman filter against the textbook matrix equations."""

from __future__ import annotations

import numpy as np
import pytest

from sihd_ros.estimation.kalman import batch_kalman, KalmanFilter, KalmanParams

H = 1e-3


def textbook(y: np.ndarray, h: np.ndarray, params: KalmanParams) -> np.ndarray:
    """Plain numpy Kalman filter, one joint: returns (T, 3) states after each update."""
    q, r = params.jerk_density, params.angle_variance
    x = np.array([y[0], 0.0, 0.0])
    p = np.diag([r, params.velocity_std ** 2, params.acceleration_std ** 2])
    observe = np.array([[1.0, 0.0, 0.0]])
    out = [x.copy()]
    for k in range(1, len(y)):
        dt = h[k]
        transition = np.array([[1, dt, dt ** 2 / 2], [0, 1, dt], [0, 0, 1]])
        noise = q * np.array([[dt ** 5 / 20, dt ** 4 / 8, dt ** 3 / 6],
                              [dt ** 4 / 8, dt ** 3 / 3, dt ** 2 / 2],
                              [dt ** 3 / 6, dt ** 2 / 2, dt]])
        x = transition @ x
        p = transition @ p @ transition.T + noise
        gain = p @ observe.T / (observe @ p @ observe.T + r)
        x = x + (gain * (y[k] - observe @ x)).ravel()
        p = (np.eye(3) - gain @ observe) @ p
        out.append(x.copy())
    return np.array(out)


def motion(rng: np.random.Generator, n: int = 4000) -> np.ndarray:
    """Smooth motion with an offset of hundreds of radians and white noise."""
    t = np.arange(n) * H
    return 300.0 + 1.5 * np.sin(2.0 * t) + 0.3 * t ** 2 + 2e-4 * rng.standard_normal(n)


@pytest.mark.parametrize('seed', range(4))
def test_matches_textbook_equations(seed: int) -> None:
    rng = np.random.default_rng(seed)
    params = KalmanParams(jerk_density=10 ** rng.uniform(-2, 6),
                          angle_variance=10 ** rng.uniform(-9, -6))
    y = motion(rng)
    h = H * (1 + 0.3 * rng.uniform(-1, 1, y.size)) if seed % 2 else np.full(y.size, H)
    fast = batch_kalman(y, h, params)
    want = textbook(y, h, params)
    for d, got in enumerate((fast.position, fast.velocity, fast.acceleration)):
        scale = np.max(np.abs(want[:, d]))
        assert np.max(np.abs(got - want[:, d])) <= 1e-7 * scale


def test_streaming_equals_batch_bit_for_bit() -> None:
    rng = np.random.default_rng(5)
    y = np.stack([motion(rng, 1500) for _ in range(3)], axis=1)
    y[200, 1] = np.nan
    params = KalmanParams(jerk_density=1e3, angle_variance=4e-8)
    batch = batch_kalman(y, H, params)
    stream = KalmanFilter(params, 3, H)
    rows = [stream.step(row) for row in y]
    for name in ('position', 'velocity', 'acceleration'):
        np.testing.assert_array_equal(np.array([getattr(r, name) for r in rows]),
                                      getattr(batch, name))
    assert np.isnan(batch.velocity[200, 1]) and np.isfinite(batch.velocity[201, 1])


def test_tracks_a_ramp_exactly_once_converged() -> None:
    t = np.arange(20_000) * H
    estimate = batch_kalman(5.0 + 0.7 * t, H, KalmanParams(jerk_density=1e2, angle_variance=1e-8))
    np.testing.assert_allclose(estimate.velocity[-100:], 0.7, rtol=1e-6)
    np.testing.assert_allclose(estimate.acceleration[-100:], 0.0, atol=1e-4)


def test_reset_restarts_from_the_sample() -> None:
    y = np.r_[np.linspace(0, 1, 500), np.full(500, 7.0)]
    reset = np.zeros((y.size, 1), dtype=bool)
    reset[500] = True
    estimate = batch_kalman(y[:, None], H, KalmanParams(), reset)
    assert estimate.position[500, 0] == 7.0 and estimate.velocity[500, 0] == 0.0


def test_refuses_bad_noise_model() -> None:
    with pytest.raises(ValueError, match='angle_variance'):
        KalmanParams(angle_variance=0.0)


@pytest.mark.parametrize('seed', range(3))
def test_stream_in_random_blocks_equals_the_batch_function(seed: int) -> None:
    """Like lfilter with zi: any split into blocks continues exactly (NaN, resets, uneven h)."""
    rng = np.random.default_rng(10 + seed)
    n = 3000
    y = np.stack([motion(rng, n) for _ in range(4)], axis=1)
    y[rng.random(y.shape) < 0.02] = np.nan
    h = H * (1 + 0.4 * rng.uniform(-1, 1, (n, 4)))
    reset = rng.random((n, 4)) < 0.002
    params = KalmanParams(jerk_density=10 ** rng.uniform(-1, 4),
                          angle_variance=10 ** rng.uniform(-9, -7))
    batch = batch_kalman(y, h, params, reset)
    cuts = np.sort(rng.choice(np.arange(1, n), size=rng.integers(5, 40), replace=False))
    stream = KalmanFilter(params, 4)
    blocks = [stream.run(y[a:b], h[a:b], reset[a:b])
              for a, b in zip(np.r_[0, cuts], np.r_[cuts, n])]
    for name in ('position', 'velocity', 'acceleration'):
        np.testing.assert_array_equal(np.concatenate([getattr(b, name) for b in blocks]),
                                      getattr(batch, name))
    whole = KalmanFilter(params, 4)
    whole.run(y, h, reset)
    np.testing.assert_array_equal(stream.state, whole.state)
    assert stream.initialised.all()
