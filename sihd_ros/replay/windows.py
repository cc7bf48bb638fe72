"""Rate-aware windows of the replay: how the input is sampled, the Diop and σ windows.

The paper's windows are given for CRAFT at 1 kHz over a run of more than a
minute: Diop over 2000 samples (2 s), Table 1's σ over 29–31 s. Other robots
sample at other rates and record shorter runs, so the replay takes the Diop
window as a time span and moves the σ window into the recording when it does
not cover the paper's.

Zero header stamps: the estimator accepts them with the nominal step
(``ZERO_STAMP``). On the replay's time axis a zero-stamped row gets the time
interpolated, in row order, between the non-zero stamps around it (before the
first or after the last one: extrapolated with their median step), so that
one zero stamp does not move the time axis, the windows, the duration or the
rate (:func:`row_times_ns`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from sihd_ros.report_warnings import ReportWarning, SIGMA_WINDOW_MOVED

#: Table 1's window (s from the first stamp).
PAPER_WINDOW = (29.0, 31.0)
#: Stamps further than this share of the median step from a uniform grid make
#: the sampling uneven (Diop then works on the real time axis).
UNIFORM_TOLERANCE = 0.01
#: Candidate starts of the quietest span, per window length.
QUIET_GRID = 20


@dataclass(frozen=True)
class Sampling:
    """Steps between consecutive stamps of a recording (s).

    Attributes:
        median: Median positive step (the nominal period when there is none).
        mean: Duration over the number of steps.
        low, high: Smallest and largest positive step.
        uniform: Every stamp lies within ``UNIFORM_TOLERANCE`` median steps of
            ``first + k * median``.
    """

    median: float
    mean: float
    low: float
    high: float
    uniform: bool

    @classmethod
    def of(cls, stamps_ns: np.ndarray, nominal: float) -> Sampling:
        """Describe the steps of ``stamps_ns`` (zero stamps: :func:`row_times_ns`).

        ``nominal`` when there are no steps.
        """
        stamps = row_times_ns(stamps_ns, nominal)
        steps = np.diff(stamps) * 1e-9
        positive = steps[steps > 0]
        if not positive.size:
            return cls(nominal, nominal, nominal, nominal, True)
        median = float(np.median(positive))
        seconds = (stamps - stamps[0]) * 1e-9
        deviation = np.abs(seconds - np.arange(stamps.size) * median).max()
        return cls(median, float(seconds[-1] / (stamps.size - 1)), float(positive.min()),
                   float(positive.max()), bool(deviation <= UNIFORM_TOLERANCE * median))


def row_times_ns(stamps_ns: np.ndarray, nominal: float) -> np.ndarray:
    """Return the stamps with a time for each zero-stamped row (see the module's docstring).

    Args:
        stamps_ns: (T,) header stamps.
        nominal: Step (s) between rows when fewer than two stamps are non-zero.
    """
    stamps = np.asarray(stamps_ns, dtype=np.int64)
    zero = stamps == 0
    if not zero.any():
        return stamps
    rows = np.flatnonzero(~zero)
    everywhere = np.arange(stamps.size)
    if not rows.size:
        return everywhere * int(round(nominal * 1e9))
    base = stamps[rows[0]]
    offsets = (stamps[rows] - base).astype(np.float64)  # exact: well under 2**53 ns
    per_row = np.diff(offsets) / np.diff(rows)
    per_row = per_row[per_row > 0]
    step = float(np.median(per_row)) if per_row.size else nominal * 1e9
    times = np.interp(everywhere, rows, offsets)
    times[:rows[0]] = (everywhere[:rows[0]] - rows[0]) * step
    times[rows[-1] + 1:] = offsets[-1] + (everywhere[rows[-1] + 1:] - rows[-1]) * step
    return base + np.rint(times).astype(np.int64)


def stamp_span(stamps_ns: np.ndarray) -> tuple[float, int]:
    """Duration (s) covered by the non-zero stamps, and the rows between the first and last.

    Zero stamps carry no time; the rows they hold between non-zero ones still
    count as samples of that span.
    """
    rows = np.flatnonzero(np.asarray(stamps_ns) != 0)
    if not rows.size:
        return 0.0, 0
    measured = stamps_ns[rows]
    return float(measured.max() - measured.min()) * 1e-9, int(rows[-1] - rows[0])


def advancing_clock(seconds: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return the running maximum of the row times and the rows that advance it (the first does).

    Diop on uneven stamps uses the advancing rows only: after a stamp going
    back, none until the stamps pass the earlier ones.
    """
    clock = np.maximum.accumulate(seconds)
    return clock, np.r_[True, clock[1:] > clock[:-1]] if seconds.size else np.zeros(0, bool)


def diop_window(span: float, step: float, degree: int, override: Optional[int] = None) -> int:
    """Diop's w in samples: ``override``, else ``span`` at ``step`` (at least the degree)."""
    if override is not None:
        return override
    return max(degree, int(round(span / step)))


def sigma_window(seconds: np.ndarray, angles: np.ndarray,
                 requested: Optional[tuple[float, float]] = None,
                 margin: tuple[float, float] = (0.0, 0.0)
                 ) -> tuple[tuple[float, float], Optional[ReportWarning]]:
    """Choose Table 1's σ window.

    A requested window is kept as it is. By default the paper's 29–31 s is
    used when the recording covers it; otherwise the *quietest* span of the
    same length: among spans starting every 1/20 of that length (inside
    ``margin`` from the ends when the recording is long enough, so that Diop
    covers it), the one with the least sum over joints of the standard
    deviation of the angle. The recording itself when it is shorter.

    Args:
        seconds: (T,) sample times from the first stamp.
        angles: (T, J) angles, NaN where absent.
        requested: The user's window, or None.
        margin: Time to leave at the start and end (Diop's half windows).

    Returns:
        The window and, when it was moved, a ``sigma_window_moved`` warning.

    Raises:
        ValueError: The window holds no sample.
    """
    end = float(seconds[-1]) if seconds.size else 0.0
    if requested is not None:
        window = (float(requested[0]), float(requested[1]))
    elif end >= PAPER_WINDOW[1]:
        window = PAPER_WINDOW
    else:
        window = _quietest(seconds, angles, PAPER_WINDOW[1] - PAPER_WINDOW[0], margin)
    if not ((seconds >= window[0]) & (seconds <= window[1])).any():
        raise ValueError(f'σ window {window[0]:g}–{window[1]:g} s holds no sample: the '
                         f'recording spans 0–{end:.6g} s')
    if requested is not None or window == PAPER_WINDOW:
        return window, None
    return window, ReportWarning(SIGMA_WINDOW_MOVED, (
        f"the recording ({end:.3g} s) does not cover the paper's "
        f'{PAPER_WINDOW[0]:g}–{PAPER_WINDOW[1]:g} s: σ is taken over '
        f'{window[0]:.3f}–{window[1]:.3f} s, its quietest span of that length (least '
        'summed standard deviation of the joint angles); --window sets it'))


def _quietest(seconds: np.ndarray, angles: np.ndarray, length: float,
              margin: tuple[float, float]) -> tuple[float, float]:
    end = float(seconds[-1])
    if end <= length:
        return 0.0, end
    first, last = 0.0, end - length
    if margin[0] + margin[1] < last:
        first, last = margin[0], last - margin[1]
    starts = np.arange(first, last + 1e-12, length / QUIET_GRID)
    lows = np.searchsorted(seconds, starts, 'left')
    highs = np.searchsorted(seconds, starts + length, 'right')
    scores = np.full(starts.size, np.inf)
    for i, (low, high) in enumerate(zip(lows, highs)):
        span = angles[low:high]
        finite = np.isfinite(span)
        if finite.sum(axis=0).min() > 1:
            scores[i] = np.nanstd(span, axis=0).sum()
    best = float(starts[int(np.argmin(scores))])
    return round(best, 9), round(best + length, 9)
