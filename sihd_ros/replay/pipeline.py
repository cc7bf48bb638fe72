"""Block-wise replay: the node's estimator, Diop et al., backward difference (and Kalman).

The input angles stay in memory (a one-hour 8-joint bag is ~0.3 GB); every
estimate is computed, written and summarised one block at a time, so memory
does not grow with three methods × three outputs. :func:`replay` composes
the parts: an estimate source (:mod:`~sihd_ros.replay.sources`), the
accumulators (:mod:`~sihd_ros.replay.gathered`) and the output sinks
(:mod:`~sihd_ros.replay.sinks`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Optional, Sequence

import numpy as np

from sihd_ros.analysis.diop_settings import DIOP_AT, DIOP_DEGREE, DIOP_SPAN
from sihd_ros.analysis.sampling import row_times_ns, Sampling
from sihd_ros.analysis.windows import diop_window, sigma_window
from sihd_ros.bags.reader import GroundTruth, JointStates
from sihd_ros.estimation.diop import EVALUATION_POINTS, window_offset
from sihd_ros.estimator.settings import EstimatorConfig
from sihd_ros.replay.gathered import (AgreementSums, Block, DECIMATED_ROWS, DriveComparison, Plan,
                                      SigmaSamples, Timeline, Trace, TraceBuilder, TruthComparison,
                                      WindowSamples)
from sihd_ros.replay.methods import METHODS, REQUIRED
from sihd_ros.replay.sinks import Sink
from sihd_ros.replay.sources import EstimateSource, EstimatorCounts
from sihd_ros.reports.report_warnings import ReportWarning

__all__ = ['plan_replay', 'replay', 'Replayed', 'ReplayOptions']


@dataclass(frozen=True)
class ReplayOptions:
    """What the replay computes besides the node's estimates.

    Attributes:
        window: σ window (s from the first stamp); None: the paper's 29–31 s
            when covered, else the quietest span (:func:`sigma_window`).
        diop_window: Diop's w in samples; None: ``diop_span`` at the median step.
        diop_degree: Diop's N.
        diop_at: Evaluation point, ``'center'`` or ``'end'``.
        diop_span: Diop's window in seconds (the paper's 2000 samples at 1 kHz).
        methods: Methods of the report (:data:`METHODS`; :data:`REQUIRED` and the
            node's estimator always run).
    """

    window: Optional[tuple[float, float]] = None
    diop_window: Optional[int] = None
    diop_degree: int = DIOP_DEGREE
    diop_at: str = DIOP_AT
    diop_span: float = DIOP_SPAN
    methods: tuple[str, ...] = METHODS

    def __post_init__(self) -> None:
        """Refuse options that cannot be replayed, naming the command line's option.

        Raises:
            ValueError: An option out of range, or an unknown method.
        """
        if self.window is not None and not self.window[0] < self.window[1]:
            raise ValueError(f'--window {self.window[0]:g} {self.window[1]:g}: start must be '
                             'before end')
        if not self.diop_span > 0:
            raise ValueError(f'--diop-span {self.diop_span:g} must be > 0')
        if self.diop_window is not None and self.diop_window < 1:
            raise ValueError(f'--diop-window {self.diop_window} must be >= 1')
        widest = self.diop_degree if self.diop_window is None else self.diop_window
        if not 1 <= self.diop_degree <= widest:
            raise ValueError(f'--diop-degree {self.diop_degree} must be in [1, --diop-window]')
        if self.diop_at not in EVALUATION_POINTS:
            raise ValueError(f'--diop-at {self.diop_at}: choose from '
                             f'{", ".join(EVALUATION_POINTS)}')
        unknown = sorted(set(self.methods) - set(METHODS))
        if unknown:
            raise ValueError(f'--methods {",".join(self.methods)}: unknown method(s) '
                             f'{unknown}; choose from {", ".join(METHODS)}')


@dataclass(frozen=True)
class Replayed:
    """What a replay gathered, for its report and figures.

    Attributes:
        plan: What it computed.
        sigma: Table 1's σ.
        agreement: SIHD-2 minus Diop sums, per quantity.
        truth_rmse: RMSE against the ground truth per quantity and method, (J,)
            each; None without ground truth.
        trace: The decimated series.
        counts: What the node's estimator counted.
        warnings: Warnings found while planning (the σ window moved).
        drive: Each method against the drive's measured velocity; None when
            the JointState has no velocity.
    """

    plan: Plan
    sigma: SigmaSamples
    agreement: AgreementSums
    truth_rmse: Optional[dict[str, dict[str, np.ndarray]]]
    trace: Trace
    counts: EstimatorCounts
    warnings: tuple[ReportWarning, ...]
    drive: Optional[DriveComparison] = None


def plan_replay(states: JointStates, config: EstimatorConfig, options: ReplayOptions,
                truth_samples: int = 0) -> tuple[Plan, Timeline, tuple[ReportWarning, ...]]:
    """Settle the time axis, the windows, the methods and the decimation of a replay.

    Args:
        states: The input recording.
        config: Estimator configuration (as the node's parameters).
        options: Window and Diop settings.
        truth_samples: Ground-truth samples matched to rows of the recording.

    Returns:
        The plan, the time axis, and a ``sigma_window_moved`` warning if the σ window moved.

    Raises:
        ValueError: The σ window holds no sample.
    """
    n_rows = states.motor_angles.shape[0]
    times = row_times_ns(states.stamps_ns, config.sample_period)  # no zero stamps
    sampling = Sampling.of(times, config.sample_period)
    diop_step = sampling.median
    window = diop_window(options.diop_span, diop_step, options.diop_degree,
                         options.diop_window)
    seconds = (times - times[0]) * 1e-9 if n_rows else np.zeros(0)
    steps = np.diff(times) * 1e-9
    # Backward difference on row stamps (Matlab diff); non-advancing stamps give NaN.
    timeline = Timeline(seconds, np.r_[diop_step, np.where(steps > 0, steps, np.nan)])
    before = window_offset(window, options.diop_at) * diop_step
    sigma, moved = sigma_window(seconds, states.motor_angles, options.window,
                                (before, window * diop_step - before))
    node = config.estimator
    methods = tuple(m for m in METHODS if m in options.methods or m in REQUIRED or m == node)
    plan = Plan(config.joint_names, methods, node, sampling, diop_step, window, sigma, n_rows,
                every=max(1, -(-n_rows // DECIMATED_ROWS)),
                truth_every=max(1, -(-truth_samples // DECIMATED_ROWS)))
    return plan, timeline, (moved,) if moved else ()


def _truth_rows(states: JointStates, truth: Optional[GroundTruth]) -> np.ndarray:
    """Row index in ``states`` of each ground-truth stamp (-1: no such row)."""
    if truth is None:
        return np.zeros(0, dtype=np.int64)
    order = np.argsort(states.stamps_ns, kind='stable')
    sorted_stamps = states.stamps_ns[order]
    position = np.clip(np.searchsorted(sorted_stamps, truth.stamps_ns), 0,
                       max(sorted_stamps.size - 1, 0))
    found = sorted_stamps[position] == truth.stamps_ns
    return np.where(found, order[position], -1)


def replay(states: JointStates, truth: Optional[GroundTruth], config: EstimatorConfig,
           options: ReplayOptions, sinks: Sequence[Sink] = (),
           progress: Optional[Callable[[int], None]] = None) -> Replayed:
    """Run the methods over the recording, block by block.

    The node's estimator (``config.estimator``) gives the node's topics; the
    other estimators of the report run on the samples, steps and resets it
    took, as the node would have run them.

    Args:
        states: The input recording.
        truth: Ground truth, if the bag has it.
        config: Estimator configuration (as the node's parameters).
        options: Window and Diop settings.
        sinks: Where the estimates go (the estimates bag, ``estimates.csv``).
        progress: Called with the number of rows done, per block.
    """
    truth_rows = _truth_rows(states, truth)
    plan, timeline, warnings = plan_replay(states, config, options, truth_rows.size)
    measured = states.motor_velocities
    drive_velocity = None if measured is None else measured / config.gear_ratio
    trace = TraceBuilder(plan, timeline.seconds, drive_velocity)
    window = WindowSamples(plan, timeline.seconds)
    agreement = AgreementSums.of(plan)
    compared = None if truth is None else TruthComparison(plan, truth, truth_rows,
                                                          timeline.seconds, trace)
    drive = None if drive_velocity is None else DriveComparison(plan, drive_velocity)
    takers: list[Callable[[Block], None]] = [window.add, agreement.add, trace.add]
    takers += [] if compared is None else [compared.add]
    takers += [] if drive is None else [drive.add]
    takers += [sink.write for sink in sinks]
    with EstimateSource(states, config, plan, timeline, options.diop_degree,
                        options.diop_at) as source:
        for block in source.blocks():
            for take in takers:
                take(block)
            if progress is not None:
                progress(block.stop - block.start)
    for sink in sinks:
        sink.finish()
    return Replayed(plan, window.finish(), agreement, None if compared is None
                    else compared.rmse(), trace.finish(), source.counts(), warnings, drive)
