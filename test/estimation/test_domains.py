"""Tests of the first-projector-domain shares."""

from __future__ import annotations

import numpy as np

from sihd_ros.estimation import Cascade, CascadeParams
from sihd_ros.estimation.domains import inside_shares, MIN_INSIDE_SHARE


def _shares(params: CascadeParams) -> np.ndarray:
    rng = np.random.default_rng(0)
    t = np.arange(5000) * 1e-3
    y = np.sin(t)[:, None] + 1e-4 * rng.standard_normal((t.size, 1))
    estimator = Cascade(params, 1, 1e-3)
    estimator.run(y)
    return inside_shares(estimator.inside_count, np.array([t.size - 1]))


def test_paper_parameters_work_inside_the_first_domain() -> None:
    """Eq. 32 keeps both stages inside their first domain (docs/architecture.md §6)."""
    assert (_shares(CascadeParams.paper()) > 0.99).all()


def test_small_theta_is_flagged_as_degenerate() -> None:
    """θ1 = 0.5 with λ1 = 210 needs |e| < 3e-8: stage 1 is almost never inside."""
    assert _shares(CascadeParams.paper(theta_1=0.5))[0, 0] < MIN_INSIDE_SHARE


def test_a_joint_that_never_stepped_has_no_share() -> None:
    """No steps gives NaN, not a division error or a zero that reads as degenerate."""
    shares = inside_shares(np.zeros((2, 2), np.int64), np.array([0, 10]))
    assert np.isnan(shares[0]).all() and (shares[1] == 0).all()
