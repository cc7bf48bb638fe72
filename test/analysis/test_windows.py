"""Rate-aware windows: sampling description, Diop window from a span, the σ window."""

from __future__ import annotations

import numpy as np
import pytest

from sihd_ros.analysis.sampling import Sampling
from sihd_ros.analysis.windows import diop_window, PAPER_WINDOW, sigma_window

START = 1_700_000_000_000_000_000


def test_sampling_tells_uniform_from_uneven_stamps() -> None:
    uniform = Sampling.of(START + np.arange(100) * 2_500_000, 0.001)
    assert uniform.uniform and uniform.median == pytest.approx(0.0025)
    steps = np.tile([10_000_000, 12_000_000], 50)
    uneven = Sampling.of(START + np.r_[0, np.cumsum(steps)], 0.001)
    assert not uneven.uniform
    assert (uneven.low, uneven.high, uneven.mean) == pytest.approx((0.010, 0.012, 0.011))
    dropped = Sampling.of(START + np.r_[np.arange(50), np.arange(51, 100)] * 1_000_000, 0.001)
    assert not dropped.uniform  # one missing message shifts every later stamp by a step
    assert Sampling.of(np.array([START]), 0.004).median == 0.004


def test_diop_window_is_a_time_span_unless_given_in_samples() -> None:
    assert diop_window(2.0, 0.001, 4) == 2000
    assert diop_window(2.0, 1 / 30, 4) == 60
    assert diop_window(2.0, 0.0025, 4, override=123) == 123
    assert diop_window(0.01, 0.01, 4) == 4  # never below the degree


def test_sigma_window_paper_quietest_or_refused() -> None:
    seconds = np.arange(0, 40, 0.01)
    angles = np.column_stack([np.sin(seconds), np.cos(seconds)])
    assert sigma_window(seconds, angles) == (PAPER_WINDOW, None)
    short = seconds < 12
    still = (seconds[short] > 6.0) & (seconds[short] < 9.0)
    moving = np.where(still[:, None], 0.3, angles[short])
    window, warning = sigma_window(seconds[short], moving, margin=(1.0, 1.0))
    assert 6.0 <= window[0] and window[1] <= 9.0 and window[1] - window[0] == pytest.approx(2)
    assert warning.code == 'sigma_window_moved' and f'{window[0]:.3f}' in warning.message
    assert sigma_window(seconds[:50], angles[:50])[0] == (0.0, pytest.approx(0.49))
    assert sigma_window(seconds, angles, (3.0, 4.0)) == ((3.0, 4.0), None)
    with pytest.raises(ValueError, match='holds no sample: the recording spans 0–39.99 s'):
        sigma_window(seconds, angles, (50.0, 52.0))
