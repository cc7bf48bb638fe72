"""Rate-aware windows: Diop's window as a time span, Table 1's σ window.

The paper's windows are given for CRAFT at 1 kHz over a run of more than a
minute: Diop over 2000 samples (2 s), Table 1's σ over 29–31 s. Other robots
sample at other rates and record shorter runs, so the Diop window is a time
span and the σ window moves into the recording when it does not cover the
paper's. Table 1's σ are the noise only where the joints rest:
:func:`window_motion` says when the window is motion.
"""

from __future__ import annotations

from typing import Optional, Sequence

import numpy as np

from sihd_ros.analysis.rest import at_rest, REST_SPEED
from sihd_ros.reports.report_warnings import (ReportWarning, SIGMA_WINDOW_IN_MOTION,
                                              SIGMA_WINDOW_MOVED, window_where)

__all__ = ['diop_window', 'PAPER_WINDOW', 'QUIET_GRID', 'sigma_window', 'window_motion']

#: Table 1's window (s from the first stamp).
PAPER_WINDOW = (29.0, 31.0)
#: Candidate starts of the quietest span, per window length.
QUIET_GRID = 20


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
        'summed standard deviation of the joint angles); --window sets it'),
        window_where(window))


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


def window_motion(window: tuple[float, float], names: Sequence[str], velocity: np.ndarray
                  ) -> Optional[ReportWarning]:
    """Return a ``sigma_window_in_motion`` warning when a joint moves in Table 1's σ window.

    A joint moves there unless its reference velocity stays at rest throughout
    (:func:`~sihd_ros.analysis.rest.at_rest`). The reference is Diop et al.'s
    centred velocity: the smoothest the replay has (a drive's own velocity is
    too noisy at rest: ±0.34 rad/s on a still DFKI pendulum). A joint without a
    finite reference value there is not judged (``diop_not_covered`` says so).

    Args:
        window: The σ window (s).
        names: The joints, in column order.
        velocity: (W, J) the reference velocity at the window's rows.
    """
    moving = []
    for j, name in enumerate(names):
        speed = np.abs(velocity[:, j])
        speed = speed[np.isfinite(speed)]
        if speed.size and not at_rest(speed):
            moving.append(f'{name} {float(speed.max()):.3g} rad/s '
                          f'({(speed >= REST_SPEED).mean():.0%} of the window)')
    if not moving:
        return None
    return ReportWarning(SIGMA_WINDOW_IN_MOTION, (
        f"Table 1's σ window {window[0]:.3f}–{window[1]:.3f} s is not at rest: Diop's velocity "
        f'there reaches {", ".join(moving)} (at rest: below {REST_SPEED:g} rad/s throughout); '
        "σ there measures the motion as well as the noise, and does not compare methods' "
        'noise; --window START END sets a window where the robot rests'),
        window_where(window))
