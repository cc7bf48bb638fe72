"""Backward difference of the samples the estimator takes: the replay's and the tuner's rule."""

from __future__ import annotations

import numpy as np

from sihd_ros.analysis.backward import TakenBackwardDifference
from sihd_ros.estimation import backward_difference
from sihd_ros.estimator.settings import load_config
from sihd_ros.estimator.winch import WinchEstimator


def test_without_skips_it_is_matlab_diff_bit_for_bit() -> None:
    rng = np.random.default_rng(0)
    angles = np.cumsum(rng.normal(size=(50, 3)), axis=0)
    steps = rng.uniform(0.5e-3, 1.5e-3, size=(50, 3))
    ours = TakenBackwardDifference(3).run(angles, steps, np.zeros((50, 3), bool))
    plain = backward_difference(angles, steps)
    for key in ('position', 'velocity', 'acceleration'):
        np.testing.assert_array_equal(getattr(ours, key), getattr(plain, key))


def test_skipped_samples_are_stepped_over_and_resets_start_afresh() -> None:
    y = np.array([[0.0], [1.0], [np.nan], [np.nan], [4.0], [6.0], [7.0], [9.0]])
    h = np.array([[1.0], [1.0], [1.0], [1.0], [3.0], [1.0], [1.0], [2.0]])
    reset = np.zeros((8, 1), bool)
    reset[6] = True
    bd = TakenBackwardDifference(1).run(y, h, reset)
    # 4 − 1 over the 3 s the estimator stepped; nothing at the skipped rows.
    np.testing.assert_array_equal(bd.velocity[:, 0],
                                  [np.nan, 1.0, np.nan, np.nan, 1.0, 2.0, np.nan, 1.0])
    np.testing.assert_array_equal(bd.acceleration[:, 0],
                                  [np.nan, np.nan, np.nan, np.nan, 0.0, 1.0, np.nan, np.nan])


def test_blocks_give_the_whole_recording_s_difference() -> None:
    """The replay runs it a block at a time, the tuner over the whole recording: the same."""
    rng = np.random.default_rng(1)
    stamps = 10 ** 18 + np.cumsum(rng.integers(800_000, 1_200_000, 3000))
    angles = np.cumsum(rng.normal(scale=1e-3, size=(3000, 2)), axis=0)
    angles[rng.random((3000, 2)) < 0.3] = np.nan  # missing samples
    angles[1000:1400, 1] = angles[999, 1]  # a stale stretch (skipped with skip_stale)
    config = load_config(None, [('joint_names', ['a', 'b']), ('gear_ratio', 1.0),
                                ('skip_stale', True)])[0]
    taken = WinchEstimator(config).process(stamps, angles)
    whole = TakenBackwardDifference(2).run(taken.angles, taken.steps, taken.reset)
    blocks = TakenBackwardDifference(2)
    parts = [blocks.run(taken.angles[a:a + 700], taken.steps[a:a + 700],
                        taken.reset[a:a + 700]) for a in range(0, 3000, 700)]
    for key in ('velocity', 'acceleration'):
        np.testing.assert_array_equal(np.concatenate([getattr(p, key) for p in parts]),
                                      getattr(whole, key))
    skipped = ~np.isfinite(taken.angles)
    assert skipped[1000:1400, 1].sum() > 300  # the stale stretch, but every max_gap
    assert np.isnan(whole.velocity[skipped]).all()
    assert np.isfinite(whole.velocity[2:][~skipped[2:]]).mean() > 0.9
