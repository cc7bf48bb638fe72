"""The analysis layer's shared rules: Diop on even and uneven stamps, error sums, rest."""

from __future__ import annotations

import numpy as np
import pytest

from sihd_ros.analysis.diop_reference import fit_diop
from sihd_ros.analysis.errors import ErrorSums, finite_std
from sihd_ros.analysis.gaps import fill_gaps
from sihd_ros.analysis.rest import at_rest, REST_SPEED
from sihd_ros.analysis.sampling import advancing_clock


def test_even_stamps_take_the_fir_path_and_uneven_ones_the_real_time_axis() -> None:
    """A quartic's velocity: exact on the FIR path, and on stamps of alternating 10/12 ms."""
    step = 0.01
    even = np.arange(600) * step
    uneven = np.r_[0.0, np.cumsum(np.resize([0.010, 0.012], 599))]
    for seconds, advancing in ((even, None), (uneven, advancing_clock(uneven)[1])):
        angles = (0.3 * seconds ** 4 - seconds ** 2)[:, None]
        fit = fit_diop(seconds, angles, step, 100, 4, 'center', advancing)
        inside = np.isfinite(fit.velocity[:, 0])
        assert inside.sum() > 300
        exact = 1.2 * seconds ** 3 - 2 * seconds
        # Resampling onto the grid is linear interpolation: close, not exact.
        tolerance = 1e-8 if advancing is None else 2e-3
        np.testing.assert_allclose(fit.velocity[inside, 0], exact[inside], atol=tolerance,
                                   rtol=tolerance)


def test_rows_whose_stamp_does_not_advance_get_no_diop_estimate() -> None:
    seconds = np.r_[np.arange(300) * 0.01, 1.0, np.arange(300, 600) * 0.01]  # one goes back
    clock, advancing = advancing_clock(seconds)
    assert not advancing[300] and advancing.sum() == 600
    angles = np.sin(seconds)[:, None]
    fit = fit_diop(seconds, angles, 0.01, 50, 4, 'center', advancing)
    assert np.isnan(fit.velocity[300, 0]) and np.isfinite(fit.velocity[250, 0])
    # Too few advancing rows: NaN everywhere, no error.
    few = fit_diop(seconds[:2], angles[:2], 0.01, 50, 4, 'center', np.array([True, False]))
    assert np.isnan(few.velocity).all()


def test_error_sums_skip_missing_values_per_joint() -> None:
    sums = ErrorSums.zeros(2)
    sums.add(np.array([[3.0, np.nan], [-4.0, np.nan]]))
    sums.add(np.array([[0.0, np.nan]]))
    assert sums.count.tolist() == [3, 0]
    assert sums.largest.tolist() == [4.0, 0.0]
    rmse = sums.rmse()
    assert rmse[0] == pytest.approx(np.sqrt(25 / 3)) and np.isnan(rmse[1])
    assert finite_std(np.array([1.0, np.nan, 3.0])) == pytest.approx(1.0)
    assert finite_std(np.array([1.0, np.nan])) is None


def test_rest_needs_a_finite_sample_under_the_rest_speed() -> None:
    assert at_rest(np.array([0.5, -0.9, np.nan]) * REST_SPEED)
    assert not at_rest(np.array([0.5, 1.1]) * REST_SPEED)
    assert not at_rest(np.array([np.nan, np.nan]))


def test_gaps_are_filled_linearly_per_joint_and_held_at_the_ends() -> None:
    angles = np.array([[0.0, np.nan, np.nan], [np.nan, np.nan, np.nan], [2.0, 5.0, np.nan]])
    filled = fill_gaps(angles)
    assert filled[1, 0] == 1.0
    assert filled[:, 1].tolist() == [5.0, 5.0, 5.0]  # before the first sample: held
    assert np.isnan(filled[:, 2]).all()  # a joint without samples stays empty
    assert np.isnan(angles[1, 0])  # the input is left alone
