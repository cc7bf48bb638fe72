"""Message-to-joint mapping and stamp timing shared by the node and the replay."""

from __future__ import annotations

import numpy as np
import pytest

from sihd_ros.estimation import Cascade, timing
from sihd_ros.estimation.kalman import batch_kalman, KalmanFilter, KalmanParams
from sihd_ros.estimator import map_joints, Restart, WinchEstimator
from sihd_ros.settings import EstimatorConfig, ESTIMATORS

INDEX = {'a': 0, 'b': 1, 'c': 2}


def test_map_joints_reorders_ignores_unknown_and_rejects_malformed() -> None:
    row = map_joints(INDEX, ['c', 'x', 'a'], [3.0, 9.0, 1.0])
    np.testing.assert_array_equal(row.motor_angles, [1.0, np.nan, 3.0])
    assert (row.rejected, row.unknown, row.non_finite) == (None, 1, 0)
    assert map_joints(INDEX, [], []).rejected == 'empty'
    assert map_joints(INDEX, ['a', 'b'], [1.0]).rejected == 'position_shorter_than_name'
    assert map_joints(INDEX, ['a'], [1.0, 2.0]).rejected == 'position_longer_than_name'
    assert map_joints(INDEX, ['a', 'a'], [1.0, 2.0]).rejected == 'duplicate_names'
    assert map_joints(INDEX, ['x'], [1.0]).rejected == 'no_configured_joint'
    row = map_joints(INDEX, ['a', 'b'], [np.inf, np.nan])
    assert row.non_finite == 2 and np.isnan(row.motor_angles).all()


def test_steps_resets_and_rejections_per_joint() -> None:
    clock = timing.SampleClock(2, nominal_step=0.001, max_gap=0.05)
    ms = 1_000_000
    stamps = np.array([1000, 1001, 1001, 1003, 1100, 1050, 0]) * ms
    present = np.array([[1, 1], [1, 0], [1, 1], [1, 1], [1, 1], [1, 1], [1, 1]], dtype=bool)
    steps = np.empty(present.shape)
    reset = np.empty(present.shape, dtype=bool)
    status = np.empty(present.shape, dtype=np.int8)
    values = np.arange(present.size, dtype=float).reshape(present.shape)
    timing.sample_steps(stamps, values, present, clock.state, clock.rules, steps, reset, status)
    s = timing
    assert status[:, 0].tolist() == [s.FIRST, s.ACCEPTED, s.NOT_ADVANCING, s.ACCEPTED,
                                     s.GAP_RESET, s.BACKWARDS_RESET, s.ZERO_STAMP]
    assert status[:, 1].tolist() == [s.FIRST, s.ABSENT, s.ACCEPTED, s.ACCEPTED, s.GAP_RESET,
                                     s.BACKWARDS_RESET, s.ZERO_STAMP]
    np.testing.assert_allclose(steps[1, 0], 0.001)
    np.testing.assert_allclose(steps[2, 1], 0.001)  # since joint 1's own last sample
    np.testing.assert_allclose(steps[3], [0.002, 0.002])
    assert reset[4].all() and reset[5].all() and not reset[:4].any()
    np.testing.assert_allclose(steps[6], 0.001)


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
    assert isinstance(estimator.filter, Cascade) and estimator.filter.initialised.all()
    assert estimator.filter.params.velocity.theta_a == 0.5
    assert estimator.reconfigure(EstimatorConfig.from_values(
        {'joint_names': ['a', 'b'], 'gear_ratio': 2.0})) == Restart.ALL
    assert not estimator.filter.initialised.any()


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
    assert isinstance(node.filter, KalmanFilter) and node.inside_count is None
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


def test_a_switch_carries_every_joint_and_keeps_the_counters() -> None:
    stamps, angles = restless()
    config = EstimatorConfig.from_values({'joint_names': ['a', 'b']})
    node = WinchEstimator(config)
    node.process(stamps[:200], angles[:200])
    counts, stale = node.status_count.copy(), node.stale_count.copy()
    carried = node.filter.motion()
    kalman_config = EstimatorConfig.from_values({'joint_names': ['a', 'b'],
                                                 'estimator': 'kalman'})
    assert node.reconfigure(kalman_config) == Restart.SWITCH
    assert isinstance(node.filter, KalmanFilter) and node.filter.initialised.all()
    np.testing.assert_array_equal(node.status_count, counts)  # counters kept
    np.testing.assert_array_equal(node.stale_count, stale)
    taken = node.filter.motion()
    for name in ('angle', 'velocity', 'acceleration', 'known'):
        np.testing.assert_array_equal(getattr(taken, name), getattr(carried, name))
    after = node.process(stamps[200:], angles[200:])
    # No joint starts again: their next samples are accepted steps, not first ones.
    first = [int(np.flatnonzero(np.isfinite(angles[200:, j]))[0]) for j in range(2)]
    assert [after.status[k, j] for j, k in enumerate(first)] == [timing.ACCEPTED] * 2
    assert node.reconfigure(kalman_config) == Restart.NONE  # the same: nothing to do
    noisier = EstimatorConfig.from_values({'joint_names': ['a', 'b'], 'estimator': 'kalman',
                                           'kalman.angle_variance': 1e-6})
    assert node.reconfigure(noisier) == Restart.SWITCH
    assert node.filter.initialised.all() and node.filter.params.angle_variance == 1e-6
    assert node.reconfigure(config) == Restart.SWITCH
    assert isinstance(node.filter, Cascade) and node.filter.initialised.all()
    assert node.inside_count is not None and not node.inside_count.any()


def test_a_joint_without_a_state_still_waits_for_its_first_sample_after_a_switch() -> None:
    config = EstimatorConfig.from_values({'joint_names': ['a', 'b']})
    node = WinchEstimator(config)
    node.process(np.array([1, 2]) * 10 ** 6, np.array([[1.0, np.nan], [1.1, np.nan]]))
    node.reconfigure(EstimatorConfig.from_values({'joint_names': ['a', 'b'],
                                                  'estimator': 'kalman'}))
    assert node.filter.initialised.tolist() == [True, False]
    result = node.process(np.array([3]) * 10 ** 6, np.array([[1.2, 5.0]]))
    assert result.status[0].tolist() == [timing.ACCEPTED, timing.FIRST]
    assert result.estimate.position[0, 1] == 5.0 / config.gear_ratio
