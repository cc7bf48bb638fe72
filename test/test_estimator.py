"""The joints' estimator of the node and the replay: one-message and block paths, switches."""

from __future__ import annotations

import numpy as np
import pytest

from sihd_ros.estimation import Cascade, timing
from sihd_ros.estimation.kalman import batch_kalman, KalmanFilter, KalmanParams
from sihd_ros.estimator import Restart, WinchEstimator
from sihd_ros.settings import EstimatorConfig, ESTIMATORS


@pytest.mark.parametrize('estimator', ESTIMATORS)
def test_one_message_path_equals_the_block_path(estimator: str) -> None:
    rng = np.random.default_rng(0)
    stamps = (10 ** 12 + np.cumsum(rng.integers(1, 3, 500)) * 10 ** 6).astype(np.int64)
    stamps[200] = stamps[199]
    stamps[300:] -= 10 ** 9  # a restarted source
    angles = 8 * np.cumsum(rng.normal(size=(500, 3)) * 1e-3, axis=0)
    angles[rng.random((500, 3)) < 0.05] = np.nan
    config = EstimatorConfig.from_values({'joint_names': ['a', 'b', 'c'],
                                          'estimator': estimator})
    block_estimator = WinchEstimator(config)
    block = block_estimator.process(stamps, angles)
    one = WinchEstimator(config)
    rows = [one.process_one(int(s), a) for s, a in zip(stamps, angles)]
    for name in ('position', 'velocity', 'acceleration'):
        np.testing.assert_array_equal(
            np.concatenate([getattr(r.estimate, name) for r in rows]),
            getattr(block.estimate, name))
    np.testing.assert_array_equal(np.concatenate([r.accepted for r in rows]), block.accepted)
    assert one.resets() == block_estimator.resets() == 3
    np.testing.assert_array_equal(one.status_count, block_estimator.status_count)
    assert one.rejected == block_estimator.rejected


def test_reconfigure_keeps_state_for_gains_and_restarts_for_joints() -> None:
    config = EstimatorConfig.from_values({'joint_names': ['a', 'b']})
    estimator = WinchEstimator(config)
    estimator.process(np.array([1, 2]) * 10 ** 6, np.ones((2, 2)))
    assert estimator.reconfigure(EstimatorConfig.from_values(
        {'joint_names': ['a', 'b'], 'theta_1': 0.5})) == Restart.NONE
    assert estimator.cascade.initialised.all()
    assert estimator.cascade.params.velocity.theta_a == 0.5
    assert estimator.reconfigure(EstimatorConfig.from_values(
        {'joint_names': ['a', 'b'], 'gear_ratio': 2.0})) == Restart.ALL
    assert not estimator.cascade.initialised.any()


def test_stale_samples_are_counted_and_skipped_over_their_real_interval() -> None:
    """A 400 Hz driver over a 100 Hz encoder: three repeats in four messages."""
    ms = 1_000_000
    stamps = (10 ** 12 + np.arange(80) * 2.5 * ms).astype(np.int64)
    angles = np.repeat(np.arange(20.0), 4)[:, None] * np.array([[1.0, -2.0]])
    angles[20:, 1] = angles[20, 1]  # joint b stops: repeats from then on
    for skip in (False, True):
        config = EstimatorConfig.from_values({'joint_names': ['a', 'b'], 'skip_stale': skip,
                                              'gear_ratio': 1.0})
        estimator = WinchEstimator(config)
        result = estimator.process(stamps, angles)
        assert estimator.stale_count.tolist() == [60, 74]
        assert estimator.resets() == 0
        if not skip:
            assert result.accepted.all()
            continue
        used = np.flatnonzero(result.accepted[:, 0])
        assert used.tolist() == list(range(0, 80, 4))
        # Joint b at rest: repeats are skipped until max_gap (50 ms) after the last used one.
        used_b = np.flatnonzero(result.accepted[:, 1])
        assert used_b.tolist() == [0, 4, 8, 12, 16, 20, 40, 60]
        counts = estimator.status_count[:, timing.STALE_SKIPPED].tolist()
        assert counts == [60, 72]


def test_skipping_steps_over_the_repeats() -> None:
    """The step of the next real update spans the repeats: 10 ms, as the encoder's."""
    ms = 1_000_000
    stamps = (10 ** 12 + np.arange(12) * 2.5 * ms).astype(np.int64)
    values = np.repeat(np.arange(3.0), 4)[:, None]
    present = np.ones((12, 1), bool)
    clock = timing.SampleClock(1, 0.001, 0.05, skip_stale=True)
    steps = np.empty((12, 1))
    reset = np.empty((12, 1), bool)
    status = np.empty((12, 1), np.int8)
    rules = timing.StepRules(0.001, 50 * ms, True)
    timing.sample_steps(stamps, values, present, clock.state, rules, steps, reset, status)
    assert status[:, 0].tolist() == [timing.FIRST] + [timing.STALE_SKIPPED] * 3 + (
        [timing.ACCEPTED] + [timing.STALE_SKIPPED] * 3) * 2
    np.testing.assert_allclose(steps[[4, 8], 0], [0.010, 0.010], rtol=1e-12)


def test_result_gives_the_steps_and_resets_other_filters_need() -> None:
    """The cascade's steps and resets, so that the Kalman baseline need not re-classify."""
    rng = np.random.default_rng(1)
    stamps = (10 ** 12 + np.cumsum(rng.integers(1, 3, 400)) * 10 ** 6).astype(np.int64)
    stamps[100] = stamps[99]
    stamps[150] += 10 ** 8  # a gap
    stamps[250:] -= 10 ** 9  # a restarted source
    angles = 8 * np.cumsum(rng.normal(size=(400, 2)) * 1e-3, axis=0)
    angles[rng.random((400, 2)) < 0.05] = np.nan
    config = EstimatorConfig.from_values({'joint_names': ['a', 'b']})
    estimator = WinchEstimator(config)
    clock = timing.SampleClock(2, config.sample_period, config.max_gap, config.skip_stale)
    for rows in (slice(0, 170), slice(170, None)):  # continued across blocks
        result = estimator.process(stamps[rows], angles[rows])
        # The timing kernel alone, with its own clock: the classification the cascade got.
        shape = angles[rows].shape
        present = np.isfinite(angles[rows])
        steps, reset = np.empty(shape), np.empty(shape, dtype=bool)
        status = np.empty(shape, dtype=np.int8)
        timing.sample_steps(stamps[rows], angles[rows], present, clock.state, clock.rules, steps,
                            reset, status)
        np.testing.assert_array_equal(result.steps, steps)
        np.testing.assert_array_equal(result.reset, reset)
        used = present & (status != timing.NOT_ADVANCING) & (status != timing.STALE_SKIPPED)
        np.testing.assert_array_equal(result.angles,
                                      np.where(used, angles[rows] / config.gear_ratio, np.nan))
    assert result.reset.any()
    one = estimator.process_one(int(stamps[-1]) + 10 ** 6, angles[-1])
    assert one.steps.shape == one.reset.shape == (1, 2)
    np.testing.assert_allclose(one.steps, 1e-3)


def restless(n: int = 600, joints: int = 2, seed: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Stamps with a repeat, a gap and a restart; angles with NaN."""
    rng = np.random.default_rng(seed)
    stamps = (10 ** 12 + np.cumsum(rng.integers(1, 3, n)) * 10 ** 6).astype(np.int64)
    stamps[100] = stamps[99]
    stamps[250] += 10 ** 8
    stamps[400:] -= 10 ** 9
    angles = 8 * np.cumsum(rng.normal(size=(n, joints)) * 1e-3, axis=0)
    angles[rng.random((n, joints)) < 0.03] = np.nan
    return stamps, angles


def test_kalman_estimator_is_the_batch_filter_over_the_node_samples() -> None:
    """The node's compiled path (kalman_samples) equals batch_kalman() on the samples it took."""
    stamps, angles = restless()
    params = KalmanParams(jerk_density=40.0, angle_variance=3e-8)
    node = WinchEstimator(EstimatorConfig.from_values({
        'joint_names': ['a', 'b'], 'estimator': 'kalman', 'kalman.jerk_density': 40.0,
        'kalman.angle_variance': 3e-8}))
    assert isinstance(node.filter, KalmanFilter) and node.cascade is None
    got = node.process(stamps[:333], angles[:333]).estimate
    rest = node.process(stamps[333:], angles[333:]).estimate
    # The samples, steps and resets as the SIHD-2 estimator classifies them.
    sihd2 = WinchEstimator(EstimatorConfig.from_values({'joint_names': ['a', 'b']}))
    seen = sihd2.process(stamps, angles)
    want = batch_kalman(seen.angles, seen.steps, params, seen.reset)
    for name in ('position', 'velocity', 'acceleration'):
        np.testing.assert_array_equal(np.r_[getattr(got, name), getattr(rest, name)],
                                      getattr(want, name))
    # Gap (then backwards from it) and restart, for both joints; the same counting.
    assert node.resets() == sihd2.resets() == 6
    np.testing.assert_array_equal(node.status_count, sihd2.status_count)
    assert node.rejected == sihd2.rejected


def test_switching_estimator_re_initialises_every_joint_and_keeps_the_counters() -> None:
    stamps, angles = restless()
    config = EstimatorConfig.from_values({'joint_names': ['a', 'b']})
    node = WinchEstimator(config)
    node.process(stamps[:200], angles[:200])
    counts, stale = node.status_count.copy(), node.stale_count.copy()
    kalman_config = EstimatorConfig.from_values({'joint_names': ['a', 'b'],
                                                 'estimator': 'kalman'})
    assert node.reconfigure(kalman_config) == Restart.FILTER
    assert isinstance(node.filter, KalmanFilter) and not node.filter.initialised.any()
    np.testing.assert_array_equal(node.status_count, counts)  # counters kept
    np.testing.assert_array_equal(node.stale_count, stale)
    after = node.process(stamps[200:], angles[200:])
    # Each joint starts from its next sample, as from a first one: a fresh estimator's output.
    fresh = WinchEstimator(kalman_config).process(stamps[200:], angles[200:])
    np.testing.assert_array_equal(after.estimate.velocity, fresh.estimate.velocity)
    first = [int(np.flatnonzero(np.isfinite(angles[200:, j]))[0]) for j in range(2)]
    assert [after.status[k, j] for j, k in enumerate(first)] == [timing.FIRST] * 2
    assert node.reconfigure(kalman_config) == Restart.NONE  # the same: nothing to do
    assert node.filter.initialised.all()
    noisier = EstimatorConfig.from_values({'joint_names': ['a', 'b'], 'estimator': 'kalman',
                                           'kalman.angle_variance': 1e-6})
    assert node.reconfigure(noisier) == Restart.FILTER
    assert not node.filter.initialised.any() and node.filter.params.angle_variance == 1e-6
    assert node.reconfigure(config) == Restart.FILTER
    assert isinstance(node.filter, Cascade) and node.cascade is node.filter
    assert not node.cascade.initialised.any()
