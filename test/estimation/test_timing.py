"""Per-joint steps from stamps: statuses, gaps, stale samples, settings changed in place."""

from __future__ import annotations

import numpy as np

from sihd_ros.estimation import timing

MS = 1_000_000


def classify(clock: timing.SampleClock, stamps_ms: list[int], values: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Run :func:`timing.sample_steps` over a block; return (steps, reset, status)."""
    values = np.asarray(values, dtype=float)
    present = np.isfinite(values)
    steps = np.empty(values.shape)
    reset = np.empty(values.shape, dtype=bool)
    status = np.empty(values.shape, dtype=np.int8)
    timing.sample_steps(np.asarray(stamps_ms, dtype=np.int64) * MS, values, present,
                        clock.state, clock.rules, steps, reset, status)
    return steps, reset, status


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


def test_a_repeat_is_stale_and_skip_stale_steps_over_it() -> None:
    stamps = [1000, 1001, 1002, 1003]
    values = np.array([[0.0], [1.0], [1.0], [2.0]])
    steps, _, status = classify(timing.SampleClock(1, 0.001, 0.05), stamps, values)
    assert status[:, 0].tolist() == [timing.FIRST] + [timing.ACCEPTED] * 3
    np.testing.assert_allclose(steps[1:, 0], 0.001)
    skipping = timing.SampleClock(1, 0.001, 0.05, skip_stale=True)
    steps, _, status = classify(skipping, stamps, values)
    assert status[:, 0].tolist() == [timing.FIRST, timing.ACCEPTED, timing.STALE_SKIPPED,
                                     timing.ACCEPTED]
    np.testing.assert_allclose(steps[3, 0], 0.002)  # since the last sample used
    assert skipping.stale_count.tolist() == [1]


def test_a_repeat_as_long_as_max_gap_is_rest_not_a_gap() -> None:
    clock = timing.SampleClock(1, 0.001, 0.005, skip_stale=True)
    stamps = list(range(1000, 1010))
    steps, reset, status = classify(clock, stamps, np.zeros((10, 1)))
    assert not reset.any()
    used = np.flatnonzero(status[:, 0] == timing.ACCEPTED)
    assert used.size and (np.diff(np.r_[0, used]) <= 6).all()  # one used every max_gap
    np.testing.assert_allclose(steps[used, 0], 0.005)


def test_configure_keeps_the_state_and_changes_the_rules_from_the_next_sample() -> None:
    clock = timing.SampleClock(1, 0.001, 0.05)
    classify(clock, [1000, 1001], np.array([[0.0], [1.0]]))
    clock.configure(0.002, 0.001, False)
    assert clock.rules == timing.StepRules(0.002, 1_000_000, False)
    steps, reset, status = classify(clock, [1003, 0], np.array([[2.0], [3.0]]))
    assert status[:, 0].tolist() == [timing.GAP_RESET, timing.ZERO_STAMP]  # 2 ms > 1 ms
    assert reset[0, 0] and steps[1, 0] == 0.002  # zero stamp: the new nominal step
