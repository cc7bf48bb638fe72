"""The fade from the old filter's estimates to a new one's after a switch."""

from __future__ import annotations

import numpy as np

from sihd_ros.estimation.fade import Fade
from sihd_ros.estimation.motion import JointMotion


def motion(velocity: list[float], known: list[bool]) -> JointMotion:
    n = len(velocity)
    return JointMotion(np.zeros(n), np.array(velocity), np.zeros(n), np.array(known))


def test_no_fade_when_the_filters_agree_or_the_span_is_zero() -> None:
    assert Fade.between(motion([1.0, 2.0], [True, True]), motion([1.0, 2.0], [True, True]),
                        0.2) is None
    assert Fade.between(motion([1.0], [True]), motion([3.0], [True]), 0.0) is None
    # A joint without a state on either side has no lead.
    assert Fade.between(motion([1.0, 5.0], [True, False]), motion([1.0, 0.0], [True, True]),
                        0.2) is None


def test_the_lead_shrinks_linearly_over_each_joint_s_steps() -> None:
    fade = Fade.between(motion([3.0, 1.0], [True, True]), motion([1.0, 0.0], [True, True]), 0.05)
    assert fade is not None
    steps = np.full((6, 2), 0.01)
    accepted = np.ones((6, 2), bool)
    accepted[1, 1] = False  # joint 1 skips a sample: its fade does not advance there
    velocity = np.zeros((6, 2))
    velocity[1, 1] = np.nan
    still = fade.apply(steps, accepted, np.zeros((6, 2), bool),
                       (np.zeros((6, 2)), velocity, np.zeros((6, 2))))
    np.testing.assert_allclose(velocity[:, 0], 2.0 * np.array([0.8, 0.6, 0.4, 0.2, 0.0, 0.0]),
                               atol=1e-12)
    assert np.isnan(velocity[1, 1])
    np.testing.assert_allclose(velocity[[0, 2, 3, 4, 5], 1], [0.8, 0.6, 0.4, 0.2, 0.0],
                               atol=1e-12)
    assert not still


def test_a_reset_ends_that_joint_s_fade() -> None:
    fade = Fade.between(motion([1.0, 1.0], [True, True]), motion([0.0, 0.0], [True, True]), 1.0)
    assert fade is not None
    reset = np.zeros((4, 2), bool)
    reset[1, 0] = True
    velocity = np.zeros((4, 2))
    assert fade.apply(np.full((4, 2), 0.1), np.ones((4, 2), bool), reset,
                      (np.zeros((4, 2)), velocity, np.zeros((4, 2))))
    np.testing.assert_allclose(velocity[:, 0], [0.9, 0.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(velocity[:, 1], [0.9, 0.8, 0.7, 0.6], atol=1e-12)
    np.testing.assert_allclose(fade.lead()[1], [0.0, 0.6], atol=1e-12)


def test_a_block_and_its_rows_one_by_one_agree() -> None:
    rng = np.random.default_rng(3)
    steps = rng.uniform(0.001, 0.003, (200, 3))
    accepted = rng.random((200, 3)) > 0.1
    reset = np.zeros((200, 3), bool)
    reset[150, 2] = True
    old = JointMotion(rng.normal(size=3), rng.normal(size=3), rng.normal(size=3),
                      np.ones(3, bool))
    new = JointMotion(np.zeros(3), np.zeros(3), np.zeros(3), np.ones(3, bool))
    block, rows = Fade.between(old, new, 0.3), Fade.between(old, new, 0.3)
    assert block is not None and rows is not None
    whole = tuple(rng.normal(size=(200, 3)) for _ in range(3))
    single = tuple(e.copy() for e in whole)
    block.apply(steps, accepted, reset, whole)
    for k in range(200):
        rows.apply(steps[k:k + 1], accepted[k:k + 1], reset[k:k + 1],
                   tuple(e[k:k + 1] for e in single))
    for a, b in zip(whole, single):
        np.testing.assert_array_equal(a, b)
