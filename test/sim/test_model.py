"""Simulator model: quintics, rotations, cable lengths and ground-truth consistency."""

from __future__ import annotations

import numpy as np
import pytest

from sihd_ros.sim.measurement import Measurement
from sihd_ros.sim.model import cable_lengths, Craft, rotation_with_derivatives
from sihd_ros.sim.recording import simulate
from sihd_ros.sim.scenarios import SCENARIOS
from sihd_ros.sim.trajectory import Knot, quintic_coefficients


def test_quintic_meets_its_boundary_conditions() -> None:
    rng = np.random.default_rng(0)
    a = Knot(*rng.normal(size=(3, 6)))
    b = Knot(*rng.normal(size=(3, 6)))
    duration = 1.7
    c = quintic_coefficients(a, b, duration)
    poly = [np.polynomial.Polynomial(c[:, i]) for i in range(6)]
    for i, p in enumerate(poly):
        assert p(0) == pytest.approx(a.pose[i]) and p(duration) == pytest.approx(b.pose[i])
        assert p.deriv()(0) == pytest.approx(a.velocity[i])
        assert p.deriv()(duration) == pytest.approx(b.velocity[i])
        assert p.deriv(2)(0) == pytest.approx(a.acceleration[i])
        assert p.deriv(2)(duration) == pytest.approx(b.acceleration[i])


def test_rotation_derivatives_match_finite_differences() -> None:
    t = np.array([0.3])
    delta = 1e-5

    def angles(s):
        return np.array([[0.2 * np.sin(s), -0.3 * s ** 2, 0.5 * s]])

    rates = np.array([[0.2 * np.cos(t[0]), -0.6 * t[0], 0.5]])
    accs = np.array([[-0.2 * np.sin(t[0]), -0.6, 0.0]])
    rotation, first, second = rotation_with_derivatives(angles(t[0]), rates, accs)
    ahead = rotation_with_derivatives(angles(t[0] + delta), rates, accs)[0]
    behind = rotation_with_derivatives(angles(t[0] - delta), rates, accs)[0]
    np.testing.assert_allclose(first, (ahead - behind) / (2 * delta), atol=1e-8)
    np.testing.assert_allclose(second, (ahead - 2 * rotation + behind) / delta ** 2, atol=1e-4)
    np.testing.assert_allclose(rotation[0] @ rotation[0].T, np.eye(3), atol=1e-14)


@pytest.mark.parametrize('scenario', sorted(SCENARIOS))
def test_ground_truth_is_self_consistent(scenario: str) -> None:
    exact = Measurement(counts_per_turn=0, noise_std=0.0, sample_period=1e-4)
    trajectory = SCENARIOS[scenario]()
    rec = simulate(trajectory, exact, seed=0)
    t = (rec.stamps_ns - rec.stamps_ns[0]) * 1e-9
    # Central differences, away from segment boundaries (where the jerk, or at
    # an abrupt stop the velocity, jumps).
    near = np.abs(t[1:-1, None] - trajectory.starts[None, :]).min(axis=1) < 2.5e-4
    inner = ~near
    velocity_fd = (rec.position[2:] - rec.position[:-2]) / (t[2:] - t[:-2])[:, None]
    acceleration_fd = (rec.velocity[2:] - rec.velocity[:-2]) / (t[2:] - t[:-2])[:, None]
    # Central differences are O(h²): compare relative to the largest value.
    np.testing.assert_allclose(velocity_fd[inner], rec.velocity[1:-1][inner],
                               atol=1e-5 * np.abs(rec.velocity).max())
    np.testing.assert_allclose(acceleration_fd[inner], rec.acceleration[1:-1][inner],
                               atol=1e-4 * np.abs(rec.acceleration).max())
    np.testing.assert_array_equal(rec.encoder, 8.0 * rec.position)
    assert rec.max_cable_speed <= 5.9


def test_encoder_model_bounds_the_measurement_error() -> None:
    model = Measurement()
    rec = simulate(SCENARIOS['paper'](), model, seed=2)
    count = 2 * np.pi / model.counts_per_turn
    error = rec.encoder / 8.0 - rec.position
    assert np.abs(error).max() <= (count / 2 + 6 * model.noise_std) / 8
    np.testing.assert_allclose(np.std(error), np.hypot(model.noise_std, count / np.sqrt(12))
                               / 8, rtol=0.05)


def test_abrupt_stop_at_60_s_in_the_paper_scenario() -> None:
    pose, velocity, _ = SCENARIOS['paper']().evaluate(np.array([59.999, 60.0, 60.001]))
    assert np.abs(velocity[0]).max() > 0.05
    np.testing.assert_array_equal(velocity[1:], 0.0)
    np.testing.assert_allclose(pose[0], pose[1], atol=1e-3)


def test_cable_lengths_at_home_are_plausible() -> None:
    craft = Craft()
    zeros = np.zeros((1, 6))
    home = np.array([[0.0, 0.0, 1.2, 0.0, 0.0, 0.0]])
    length, rate, acc = cable_lengths(craft, home, zeros, zeros)
    assert np.all((length > 1.0) & (length < 4.0))
    np.testing.assert_array_equal(rate, 0.0)
    np.testing.assert_array_equal(acc, 0.0)


def test_measurement_faults_and_bad_values() -> None:
    rng = np.random.default_rng(0)
    model = Measurement(jitter_std=1e-4, drop_rate=0.1, nan_rate=0.01)
    times = model.sample_times(10.0, rng)
    assert np.all(np.diff(times) > 0) and 8000 < times.size < 9500
    reported = model.encode(np.zeros((1000, 8)), rng)
    assert 0 < np.isnan(reported).sum() < 200
    with pytest.raises(ValueError, match='drop_rate'):
        Measurement(drop_rate=1.5)
