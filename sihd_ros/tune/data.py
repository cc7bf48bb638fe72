"""Recordings decoded once for the tuner: the estimators' inputs and the reference.

Every trial reuses these arrays: the angles, steps and resets the node would
feed its cascade (same timing kernel, so a trial equals
:meth:`~sihd_ros.estimator.WinchEstimator.process`), and the reference the
estimates are scored against.

The scoring rules (all documented in the README's Tuning section):

* **Start-up**: the first :data:`TRANSIENT` s of a recording are left out.
* **Steps**: a step is a reference sample where any moving joint's reference
  velocity changed by more than :data:`STEP_FRACTION` of that joint's peak
  speed since the previous reference sample and by more than
  :data:`~sihd_ros.analysis.transients.CONTRAST` times the median change
  within :data:`STEP_CONTEXT` s around it (an abrupt stop). A joint at rest
  (:mod:`sihd_ros.tune.usability`) is left out: its reference is noise. The "steady" error leaves
  out the samples from the one before the step to :data:`STEP_WINDOW` s after.
  The smoothing references (``smoother``, ``diop``) smear a step: few are found.
* **Held out**: :data:`HOLDOUT_SHARE` of each recording's time, in blocks (the
  third of every four blocks of about :data:`HOLDOUT_BLOCK` s, so that motion
  and rest both fall in it), is left out of the search and scores the chosen
  sets on data that did not shape them.
* **Rest**: a joint is at rest where its reference speed, averaged over
  :data:`ROUGHNESS_WINDOW` s (a drive's noisy velocity), is below
  :data:`REST_FRACTION` of its peak speed; noise is measured only after
  :data:`REST_SETTLE` s of rest (the estimators' stopping transients count
  as error, not noise) and up to :data:`REST_LEAD` s before the motion
  resumes (a slow start still looks like rest), outside step windows. The
  noise is the σ of the estimate minus the reference's moving average
  there: Table 1's σ, without the creep the reference may still show.
* **Roughness**: when some joint has less than :data:`MIN_REST` s of settled
  rest, noise is instead the RMS, over the scored samples, of the estimate
  minus its centred moving average over :data:`ROUGHNESS_WINDOW` s (its part
  above about 1 / ROUGHNESS_WINDOW Hz), less the same part of the motion
  itself (the truth, else the smoother's fit): a fast motion's own curvature
  is not noise.
* **Usability**: the joints that cannot be scored (no motion, too short, …;
  :mod:`sihd_ros.tune.usability`) are left out of the objective, of the steps
  and of the noise kind.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
import functools
import math
from pathlib import Path
import sys
from typing import Callable, NamedTuple, Optional

import numpy as np
from scipy.ndimage import uniform_filter1d

from sihd_ros.analysis import diop_settings
from sihd_ros.analysis.diop_reference import fit_diop
from sihd_ros.analysis.gaps import fill_gaps
from sihd_ros.analysis.quantities import QUANTITIES
from sihd_ros.analysis.sampling import advancing_clock, row_times_ns, Sampling
from sihd_ros.analysis.smoother import smooth
from sihd_ros.analysis.transients import find_steps
from sihd_ros.analysis.windows import diop_window
from sihd_ros.bags.reader import BagError, GroundTruth, JointStates
from sihd_ros.bags.selection import read_joint_states
from sihd_ros.estimation import backward_difference, Estimate
from sihd_ros.estimation.compiled import jit
from sihd_ros.estimation.noise import angle_noise, AngleNoise, without_repeats
from sihd_ros.estimator import WinchEstimator
from sihd_ros.messages.names import GROUND_TRUTH
from sihd_ros.report_warnings import JOINT_ABSENT
from sihd_ros.settings import EstimatorConfig
from sihd_ros.tune.choices import DIOP_SPAN, HOLDOUT_SHARE
from sihd_ros.tune.usability import JointInput, motion_checks, steady_checks, Usability

#: Per quantity, (R, J) values.
Curves = dict[str, np.ndarray]

#: Seconds after the first sample left out of every figure.
TRANSIENT = 1.0
#: A jump of the reference velocity larger than this share of the peak speed is a step.
STEP_FRACTION = 0.05
#: Seconds either side of a jump whose median change it must far exceed to be a step.
STEP_CONTEXT = 0.1
#: Seconds after a step left out of the steady error.
STEP_WINDOW = 1.0
#: Speed below this share of the joint's peak speed is rest.
REST_FRACTION = 0.001
#: Seconds of rest before noise is measured.
REST_SETTLE = 2.0
#: Seconds before the end of a rest left out of the noise (the motion may have begun).
REST_LEAD = 0.5
#: Seconds of settled rest each joint needs for a σ at rest; else roughness.
MIN_REST = 1.0
#: Moving-average window (s) of the roughness measure.
ROUGHNESS_WINDOW = 0.05
#: Target length (s) of a held-out block; blocks come in fours, the third held out.
HOLDOUT_BLOCK = 5.0
#: Diop et al. reference: the replay's degree (the paper's; the span: ``DIOP_SPAN``).
DIOP_DEGREE = diop_settings.DIOP_DEGREE


@dataclass(frozen=True)
class Reference:
    """What the estimates are compared with, on some rows of a recording.

    Attributes:
        kind: ``truth``, ``measured``, ``smoother`` or ``diop``.
        rows: (R,) recording rows that have a reference value.
        values: Reference velocity and, unless ``measured``, acceleration, (R, J) each.
        scored: (R, J) bool, rows of each joint in the error (after the
            start-up transient, finite reference).
        steady: (R, J) bool, ``scored`` without the step windows.
        rest: (R, J) bool, settled rest (see the module docstring).
        step_rows: (S,) rows (indexes of ``rows``) just after each step.
        step_jumps: (S, J) velocity change of each joint at each step (NaN:
            that joint did not jump).
        noise_kind: ``rest`` (σ at rest) or ``roughness``.
        level: Per quantity, (R, J) reference averaged over :data:`ROUGHNESS_WINDOW` s
            (zero for a quantity the reference does not have).
        own_error: Per quantity, (R, J) the reference's own estimated standard
            error (zero for the truth, the smoother's posterior σ); absent where
            unknown (a drive's velocity, Diop).
        motion_detail: Gives per quantity, (R, J), the motion's own content above
            1 / :data:`ROUGHNESS_WINDOW` Hz (from the truth, else the smoother),
            which the roughness measure subtracts from an estimate's (computed
            on first use: only that measure needs it).
        held_out: (R,) bool, rows held out of the search.
        seconds: (R,) times of the rows (s from the first sample).
    """

    kind: str
    rows: np.ndarray
    values: dict[str, np.ndarray]
    scored: np.ndarray
    steady: np.ndarray
    rest: np.ndarray
    step_rows: np.ndarray
    step_jumps: np.ndarray
    noise_kind: str
    level: dict[str, np.ndarray]
    own_error: dict[str, np.ndarray]
    motion_detail: Callable[[], Curves]
    held_out: np.ndarray
    seconds: np.ndarray

    @property
    def step_seconds(self) -> np.ndarray:
        """Times of the steps (s from the first sample): the last row before each."""
        times: np.ndarray = self.seconds[self.step_rows - 1]
        return times


@dataclass(frozen=True)
class Recording:
    """One bag, ready for many trials.

    Attributes:
        bag: The bag's path.
        joint_names: Joints, in column order.
        seconds: (T,) stamps, seconds from the first.
        angles: (T, J) output-shaft angles the cascade takes (NaN: skipped sample).
        steps: (T, J) steps (s).
        reset: (T, J) bool resets.
        stepped: (J,) samples each joint's estimator steps over (inside-share denominator).
        reference: The reference.
        reference_step: Median spacing of the reference rows (s).
        sample_step: Median step of the samples (s), the estimates' spacing.
        baseline_noise: Backward difference's noise, per quantity, (J,) each.
        angle_noise: The encoder noise of each joint (the Kalman baseline's r).
        usability: Which joints are scored (see :mod:`sihd_ros.tune.usability`).
    """

    bag: Path
    joint_names: tuple[str, ...]
    seconds: np.ndarray
    angles: np.ndarray
    steps: np.ndarray
    reset: np.ndarray
    stepped: np.ndarray
    reference: Reference
    reference_step: float
    sample_step: float
    baseline_noise: dict[str, np.ndarray]
    angle_noise: AngleNoise
    usability: Usability


def choose_reference(asked: str, path: Path, states: JointStates,
                     truth: Optional[GroundTruth]) -> str:
    """Resolve ``auto`` and check the asked reference exists; BagError names the bag."""
    if asked == 'truth' and truth is None:
        raise BagError(f'{path}: --reference truth, but the bag has no {GROUND_TRUTH} '
                       'with every joint')
    if asked == 'measured' and states.motor_velocities is None:
        raise BagError(f'{path}: --reference measured, but no JointState message has '
                       'a velocity field (the driver does not fill it)')
    if asked != 'auto':
        return asked
    if truth is not None:
        return 'truth'
    return 'measured' if states.motor_velocities is not None else 'smoother'


class _Values(NamedTuple):
    """What a reference kind gives: rows, values, own error, and the motion curve.

    ``motion`` gives a smooth curve of the same motion (the truth itself, else
    the smoother's fit): its content above 1 / :data:`ROUGHNESS_WINDOW` Hz is
    the motion's, not noise, and the roughness measure leaves it out. Only that
    measure calls it: a ``measured`` or ``diop`` reference fits the smoother
    only for a recording without enough rest.
    """

    rows: np.ndarray
    values: Curves
    own_error: Curves
    motion: Callable[[], Curves]


def _reference_values(kind: str, states: JointStates, truth: Optional[GroundTruth],
                      angles: np.ndarray, seconds: np.ndarray, steps: np.ndarray,
                      reset: np.ndarray, config: EstimatorConfig, diop_span: float
                      ) -> _Values:
    """Rows, values, own standard error (where known) and motion curve of the reference.

    The smoother takes the samples as the estimators do (angles, steps,
    resets). Diop is fit as the replay fits it: over ``diop_span`` s at the
    median step, on the real time axis when the sampling is uneven (then NaN
    on rows whose stamp does not pass every earlier one).
    """
    rows = np.arange(angles.shape[0])
    if kind == 'truth':
        assert truth is not None  # choose_reference made sure
        common, rows, wanted = np.intersect1d(states.stamps_ns, truth.stamps_ns,
                                              return_indices=True)
        exact = {'velocity': truth.velocity[wanted], 'acceleration': truth.acceleration[wanted]}
        zero = np.zeros((rows.size, angles.shape[1]))
        return _Values(rows, exact, {key: zero for key in QUANTITIES}, lambda: exact)
    fit = functools.cache(lambda: smooth(angles, steps, reset))

    @functools.cache
    def smoothed() -> Curves:
        # Samples the estimators skip (--skip-stale) have no smoothed state: the
        # curve between the taken ones stands in, as Diop fills them.
        return {'velocity': _between(seconds, fit().velocity),
                'acceleration': _between(seconds, fit().acceleration)}

    if kind == 'smoother':
        return _Values(rows, smoothed(), {
            'velocity': _between(seconds, fit().velocity_std),
            'acceleration': _between(seconds, fit().acceleration_std)}, smoothed)
    if kind == 'measured':
        assert states.motor_velocities is not None  # choose_reference made sure
        return _Values(rows, {'velocity': states.motor_velocities / config.gear_ratio}, {},
                       smoothed)
    sampling = Sampling.of(states.stamps_ns, config.sample_period)  # zero stamps: row times
    window = diop_window(diop_span, sampling.median, DIOP_DEGREE)
    advancing = None if sampling.uniform else advancing_clock(seconds)[1]
    if advancing is not None:
        rows = np.flatnonzero(advancing)
    centred = fit_diop(seconds, fill_gaps(angles), sampling.median, window, DIOP_DEGREE,
                       'center', advancing).rows(rows)
    return _Values(rows, {'velocity': centred.velocity, 'acceleration': centred.acceleration},
                   {}, lambda: {key: value[rows] for key, value in smoothed().items()})


def _between(seconds: np.ndarray, values: np.ndarray) -> np.ndarray:
    """(T, J) ``values`` with NaN rows between finite ones interpolated linearly in time."""
    out = values.copy()
    for j in range(values.shape[1]):
        known = np.flatnonzero(np.isfinite(values[:, j]))
        if known.size > 1 and np.all(np.diff(seconds[known]) > 0):  # not across a rewind
            inside = slice(known[0], known[-1] + 1)
            out[inside, j] = np.interp(seconds[inside], seconds[known], values[known, j])
    return out


def _within(t: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """(R,) bool, rows whose time lies in any of the intervals [low, high] (one pass).

    ``t`` need not be sorted (stamps may go backwards): the rows of an interval
    are a run of the sorted times.
    """
    order = np.argsort(t, kind='stable')
    ordered = t[order]
    first = np.searchsorted(ordered, low, 'left')
    after = np.searchsorted(ordered, high, 'right')
    keep = first < after
    edges = np.zeros(t.size + 1, np.int64)
    np.add.at(edges, first[keep], 1)
    np.add.at(edges, after[keep], -1)
    inside = np.empty(t.size, bool)
    inside[order] = np.cumsum(edges[:-1]) > 0
    return inside


def _median_step(seconds: np.ndarray, otherwise: float) -> float:
    """Median of the positive steps of ``seconds``, ``otherwise`` when there is none."""
    steps = np.diff(seconds)
    steps = steps[steps > 0]
    return float(np.median(steps)) if steps.size else otherwise


def _settled(rest: np.ndarray, settle_rows: int, lead_rows: int) -> np.ndarray:
    """Rest rows with ``settle_rows`` of rest before and ``lead_rows`` after, per column."""
    n = rest.shape[0]
    index = np.arange(n)[:, None]
    last_moving = np.maximum.accumulate(np.where(rest, -1, index), axis=0)
    next_moving = np.minimum.accumulate(np.where(rest, n, index)[::-1], axis=0)[::-1]
    return rest & (index - last_moving > settle_rows) & (next_moving - index > lead_rows)


def held_out_rows(seconds: np.ndarray, share: float = HOLDOUT_SHARE) -> np.ndarray:
    """(R,) bool: the held-out rows of a recording (see the module docstring).

    The span is cut into ``n`` equal cycles of about four :data:`HOLDOUT_BLOCK`
    s blocks; each cycle holds out ``share`` of its length from its middle on:
    the third of its four blocks at the default 1/4.
    """
    if share <= 0 or seconds.size == 0:
        return np.zeros(seconds.size, dtype=bool)
    span = float(seconds[-1] - seconds[0])
    cycles = max(1, int(round(span / (4 * HOLDOUT_BLOCK))))
    phase = ((seconds - seconds[0]) / span * cycles) % 1.0 if span > 0 else seconds * 0.0
    return (phase >= 0.5) & (phase < 0.5 + share)


def build_reference(kind: str, states: JointStates, truth: Optional[GroundTruth],
                    angles: np.ndarray, seconds: np.ndarray, steps: np.ndarray,
                    reset: np.ndarray, config: EstimatorConfig, step: float,
                    stepping: Optional[np.ndarray] = None, diop_span: float = DIOP_SPAN,
                    holdout: float = HOLDOUT_SHARE) -> tuple[Reference, float]:
    """Return the reference of one recording and its row spacing (s).

    Args:
        kind: ``truth``, ``measured``, ``smoother`` or ``diop``.
        states: The JointState samples.
        truth: The ground truth, if any.
        angles: (T, J) angles the cascade takes.
        seconds: (T,) stamps, seconds from the first.
        steps: (T, J) steps the cascade takes (s).
        reset: (T, J) bool resets the cascade takes.
        config: Estimator configuration.
        step: Median sample step (s), the spacing of a reference with one row.
        stepping: (J,) bool, the joints whose jumps are steps (default all),
            which also decide the noise kind (see :func:`reference_rules`).
        diop_span: Window span (s) of a ``diop`` reference.
        holdout: Share of the time held out of the search (:func:`held_out_rows`).
    """
    found = _reference_values(kind, states, truth, angles, seconds, steps, reset, config,
                              diop_span)
    return reference_rules(kind, found, seconds, step, stepping, holdout)


def reference_rules(kind: str, found: _Values, seconds: np.ndarray, step: float,
                    stepping: Optional[np.ndarray] = None, holdout: float = HOLDOUT_SHARE
                    ) -> tuple[Reference, float]:
    """Apply the scoring rules (module docstring) to reference values; returns its spacing too.

    Only the ``stepping`` (J,) joints' jumps are steps, and only their rest
    decides the noise kind (default: every joint): the reference of a joint
    at rest is its noise, whose peak would make every jump a step.
    """
    rows, values = found.rows, found.values
    t = seconds[rows]
    spacing = _median_step(t, step)
    velocity = values['velocity']
    chosen = np.ones(velocity.shape[1], bool) if stepping is None else stepping
    finite = np.isfinite(velocity)
    for other in values.values():
        finite &= np.isfinite(other)
    scored = finite & (t >= TRANSIENT)[:, None]
    step_rows, step_jumps = find_steps(np.where(finite & chosen, velocity, np.nan),
                                       STEP_FRACTION, max(2, int(round(STEP_CONTEXT / spacing))))
    steady = scored & ~_within(t, t[step_rows - 1], t[step_rows] + STEP_WINDOW)[:, None]
    level = {key: moving_average(values.get(key, np.zeros_like(velocity)), spacing)
             for key in QUANTITIES}
    peak = np.max(np.where(finite, np.abs(velocity), 0.0), axis=0, initial=0.0)
    speed = np.abs(np.where(finite, level['velocity'], np.inf))
    still = finite & (speed < REST_FRACTION * np.maximum(peak, 1e-300))
    rest = _settled(still, int(round(REST_SETTLE / spacing)),
                    int(round(REST_LEAD / spacing))) & steady
    motion_detail = functools.cache(lambda: {
        key: curve - moving_average(curve, spacing) for key, curve in found.motion().items()})
    return Reference(kind, rows, values, scored, steady, rest, step_rows, step_jumps,
                     noise_kind_of(rest[:, chosen], spacing), level, found.own_error,
                     motion_detail, held_out_rows(t, holdout), t), spacing


def noise_kind_of(rest: np.ndarray, spacing: float) -> str:
    """``rest`` when every column has :data:`MIN_REST` s of settled rest, else ``roughness``."""
    return 'rest' if (rest.sum(axis=0) * spacing >= MIN_REST).all() else 'roughness'


@jit
def error_sums(estimate: np.ndarray, rows: np.ndarray, reference: np.ndarray,
               scored: np.ndarray, steady: np.ndarray, squares: np.ndarray,
               counts: np.ndarray) -> None:
    """Add squared errors of the finite (scored, steady) samples per joint, in place.

    Args:
        estimate: (T, J) full-rate estimate.
        rows: (R,) its rows that have a reference.
        reference: (R, J) reference values.
        scored: (R, J) bool.
        steady: (R, J) bool, a subset of ``scored``.
        squares: (2, J) float sums (scored, steady), updated.
        counts: (2, J) int counts, updated.
    """
    n_rows, n_joints = reference.shape
    for i in range(n_rows):
        k = rows[i]
        for j in range(n_joints):
            if not scored[i, j]:
                continue
            error = estimate[k, j] - reference[i, j]
            if not math.isfinite(error):
                continue
            squares[0, j] += error * error
            counts[0, j] += 1
            if steady[i, j]:
                squares[1, j] += error * error
                counts[1, j] += 1


@jit
def deviation_sums(estimate: np.ndarray, rows: np.ndarray, level: np.ndarray,
                   chosen: np.ndarray, sums: np.ndarray) -> None:
    """Add count, sum and sum of squares of ``estimate - level`` where chosen, per joint.

    Args:
        estimate: (T, J) full-rate estimate.
        rows: (R,) its rows that have a reference.
        level: (R, J) value subtracted.
        chosen: (R, J) bool.
        sums: (3, J) float, updated.
    """
    n_rows, n_joints = level.shape
    for i in range(n_rows):
        k = rows[i]
        for j in range(n_joints):
            if chosen[i, j]:
                deviation = estimate[k, j] - level[i, j]
                if math.isfinite(deviation):
                    sums[0, j] += 1.0
                    sums[1, j] += deviation
                    sums[2, j] += deviation * deviation


def noise_of(values: np.ndarray, key: str, reference: Reference, step: float
             ) -> np.ndarray:
    """(J,) noise of full-rate estimates of one quantity (σ at rest, or roughness).

    ``step`` is the median sample step of ``values`` (s), which sizes the
    roughness window (the reference rows may be sparser).
    """
    if reference.noise_kind == 'rest':
        sums = np.zeros((3, values.shape[1]))
        deviation_sums(values, reference.rows, reference.level[key], reference.rest, sums)
        with np.errstate(invalid='ignore', divide='ignore'):
            mean = sums[1] / sums[0]
            deviation: np.ndarray = np.sqrt(np.maximum(sums[2] / sums[0] - mean * mean, 0.0))
        return deviation
    detail = ((values - moving_average(values, step))[reference.rows]
              - reference.motion_detail()[key])
    keep = reference.scored & np.isfinite(detail)
    with np.errstate(invalid='ignore'):
        roughness: np.ndarray = np.sqrt((np.where(keep, detail, 0.0) ** 2).sum(axis=0)
                                        / keep.sum(axis=0))
    return roughness


def moving_average(values: np.ndarray, spacing: float) -> np.ndarray:
    """Centred moving average over :data:`ROUGHNESS_WINDOW` s along axis 0.

    NaN samples are left out of the windows; a window with none finite is NaN.
    """
    width = max(3, int(round(ROUGHNESS_WINDOW / spacing)) | 1)
    finite = np.isfinite(values)
    total = uniform_filter1d(np.where(finite, values, 0.0), width, axis=0, mode='nearest')
    share = uniform_filter1d(finite.astype(np.float64), width, axis=0, mode='nearest')
    with np.errstate(invalid='ignore', divide='ignore'):
        return np.where(share > 0.5 / width, total / share, np.nan)


def stepped_backward_difference(angles: np.ndarray, steps: np.ndarray) -> Estimate:
    """Backward difference of each joint's finite samples, in order (NaN elsewhere).

    Skipped samples (``skip_stale``) are NaN in ``angles``; a taken sample's
    step already spans the interval since the previous taken one, so each
    difference is to that sample, as the estimator sees it.
    """
    if np.isfinite(angles).all():  # nothing skipped: every difference is to the row before
        return backward_difference(angles, steps)
    out = [np.full(angles.shape, np.nan) for _ in range(3)]
    for j in range(angles.shape[1]):
        taken = np.flatnonzero(np.isfinite(angles[:, j]))
        column = backward_difference(angles[taken, j], steps[taken, j])
        for whole, part in zip(out, (column.position, column.velocity, column.acceleration)):
            whole[taken, j] = part
    return Estimate(*out)


def prepare(path: Path, topic: str, config: EstimatorConfig, reference: str,
            progress: Optional[Callable[[int], None]] = None,
            joints: Optional[str | tuple[str, ...]] = None, diop_span: float = DIOP_SPAN,
            holdout: float = HOLDOUT_SHARE) -> Recording:
    """Decode a bag once and build everything a trial needs.

    Args:
        path: The bag.
        topic: JointState topic.
        config: Estimator configuration (``--joints`` and ``--gear-ratio`` applied).
        reference: One of :data:`~sihd_ros.tune.choices.REFERENCES`.
        progress: Called with the number of messages read.
        joints: ``--joints`` (``auto``: every joint of the topic when it has
            none of the configured ones), as :func:`read_joint_states` takes it.
        diop_span: Window span (s) of a ``diop`` reference.
        holdout: Share of the time held out of the search (:func:`held_out_rows`).

    Raises:
        BagError: No JointState topic, joints missing (a tuned set must cover
            every joint it names), or no such reference (each message names
            the bag). Whether its joints can be scored is in the recording's
            ``usability`` (:func:`~sihd_ros.tune.usability.require_scorable`).
    """
    selection = read_joint_states(path, topic, config, joints, GROUND_TRUTH, progress)
    for warning in selection.warnings:
        if warning.code == JOINT_ABSENT:
            raise BagError(f'{path}: {warning.message}; name the joints to tune with --joints')
        print(f'sihd_tune: warning: {path}: {warning}', file=sys.stderr)
    for note in selection.notes:
        print(f'sihd_tune: {note}', file=sys.stderr)
    states, truth, config = selection.states, selection.truth, selection.config
    kind = choose_reference(reference, path, states, truth)
    return build_recording(Path(path), states, truth, config, kind, diop_span, holdout)


def build_recording(path: Path, states: JointStates, truth: Optional[GroundTruth],
                    config: EstimatorConfig, kind: str, diop_span: float = DIOP_SPAN,
                    holdout: float = HOLDOUT_SHARE) -> Recording:
    """Build a recording from decoded samples, with its reference and usability checks.

    The joints' motion is checked first (on the scored rows, which steps do
    not change); when some joint does not move, the steps and the noise kind
    are found again on the joints that do (:func:`reference_rules`); the
    steady rows they leave are checked last.

    Args:
        path: The bag (named in the warnings).
        states: Its JointState samples, in ``config``'s joints.
        truth: Its ground truth, if any.
        config: Estimator configuration.
        kind: The reference (``truth``, ``measured``, ``smoother`` or ``diop``; it
            must exist).
        diop_span: Window span (s) of a ``diop`` reference.
        holdout: Share of the time held out of the search (:func:`held_out_rows`).
    """
    # The node's own classification of the samples (steps, resets, skipped ones).
    estimator = WinchEstimator(config)
    result = estimator.process(states.stamps_ns, states.motor_angles)
    angles, steps, reset = result.angles, result.steps, result.reset
    # The replay's time axis: zero stamps get times between their neighbours'.
    times = row_times_ns(states.stamps_ns, config.sample_period)
    seconds = (times - times[0]) * 1e-9
    step = _median_step(seconds, config.sample_period)
    found = _reference_values(kind, states, truth, angles, seconds, steps, reset, config,
                              diop_span)
    ref, spacing = reference_rules(kind, found, seconds, step, holdout=holdout)
    checks = JointInput(
        path, tuple(config.joint_names), seconds, angles, kind, found.rows,
        found.values['velocity'], ref.level['velocity'], ref.scored, spacing,
        angle_noise(without_repeats(angles)), estimator.stale_count.copy(),
        np.isfinite(states.motor_angles).sum(axis=0), config.skip_stale)
    moving = motion_checks(checks)  # reads no step: the first rules' steps may be noise's
    if not moving.scored.all():
        ref, _ = reference_rules(kind, found, seconds, step, moving.scored, holdout)
    noise = angle_noise(angles)
    usability = steady_checks(checks, moving, ref.steady, ref.step_seconds.size, noise)
    if not np.array_equal(usability.scored, moving.scored):
        ref, _ = reference_rules(kind, found, seconds, step, usability.scored, holdout)
    bd = stepped_backward_difference(angles, steps)
    baseline = {key: noise_of(getattr(bd, key), key, ref, step) for key in QUANTITIES}
    return Recording(path, tuple(config.joint_names), seconds, angles, steps, reset,
                     estimator.stepped_count, ref, spacing, step, baseline, noise, usability)


def part(recording: Recording, held_out: bool) -> Recording:
    """Return the recording scored on its search rows only, or on its held-out rows only.

    The estimators still run over every sample (their state crosses the
    blocks as it would live); only the rows that count change, and the noise
    (and backward difference's, the smoothing ratio's unit) is measured on them.
    """
    reference = recording.reference
    keep = (reference.held_out == held_out)[:, None]
    rest = reference.rest & keep
    scored = recording.usability.scored
    restricted = dataclasses.replace(
        reference, scored=reference.scored & keep, steady=reference.steady & keep, rest=rest,
        noise_kind=noise_kind_of(rest[:, scored], recording.reference_step))
    bd = stepped_backward_difference(recording.angles, recording.steps)
    baseline = {key: noise_of(getattr(bd, key), key, restricted, recording.sample_step)
                for key in QUANTITIES}
    return dataclasses.replace(recording, reference=restricted, baseline_noise=baseline)
