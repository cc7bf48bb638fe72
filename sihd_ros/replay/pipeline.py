"""Block-wise replay: the node's estimator, Diop et al., backward difference (and Kalman).

The input angles stay in memory (a one-hour 8-joint bag is ~0.3 GB); every
estimate is computed, written and summarised one block at a time, so memory
does not grow with three methods × three outputs.
"""

from __future__ import annotations

from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from io import StringIO
from typing import Callable, Optional, TextIO

import numpy as np

from sihd_ros.bags.mcap_writer import MessageBlock
from sihd_ros.bags.reader import GroundTruth, JointStates
from sihd_ros.bags.writer import write_interleaved
from sihd_ros.estimation import backward_difference, diop_uniform, Estimate
from sihd_ros.estimation.diop import diop_resampled, window_offset
from sihd_ros.estimator import Filter, FILTER_METHODS, WinchEstimator
from sihd_ros.messages.cdr import estimate_layouts
from sihd_ros.messages.names import BACKWARD_DIFFERENCE_ESTIMATES as BD_ESTIMATES
from sihd_ros.messages.names import DIOP_ESTIMATES, NODE_ESTIMATES, NODE_STATES
from sihd_ros.messages.typestore import TYPESTORE
from sihd_ros.replay.methods import METHODS, QUANTITIES, REQUIRED
from sihd_ros.replay.windows import (advancing_clock, diop_window, row_times_ns, Sampling,
                                     sigma_window)
from sihd_ros.report_warnings import ReportWarning
from sihd_ros.settings import EstimatorConfig

#: Rows a block: the estimates and output records of three blocks are in memory at once.
BLOCK_ROWS = 30_000
#: Bytes of output messages encoded at a time (fits in a core's L2 cache).
ENCODE_BYTES = 1 << 18
#: Rows kept for plots and the lag estimate, at most, per joint.
DECIMATED_ROWS = 200_000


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
    diop_degree: int = 4
    diop_at: str = 'center'
    diop_span: float = 2.0
    methods: tuple[str, ...] = METHODS


@dataclass
class _Sums:
    """Running sums of a difference: squares, count, max |·|."""

    squares: np.ndarray
    count: np.ndarray
    largest: np.ndarray

    @classmethod
    def zeros(cls, n: int) -> _Sums:
        return cls(np.zeros(n), np.zeros(n, dtype=np.int64), np.zeros(n))

    def add(self, difference: np.ndarray) -> None:
        finite = np.isfinite(difference)
        values = np.where(finite, difference, 0.0)
        self.squares += (values ** 2).sum(axis=0)
        self.count += finite.sum(axis=0)
        self.largest = np.maximum(self.largest, np.abs(values).max(axis=0, initial=0.0))

    def rmse(self) -> np.ndarray:
        with np.errstate(invalid='ignore', divide='ignore'):
            return np.where(self.count > 0, np.sqrt(self.squares / self.count), np.nan)


@dataclass
class ReplayData:
    """Everything the report and the figures need, gathered block by block.

    ``node_method`` is the estimator whose estimates the node's topics carry
    (the ``estimator`` setting); ``filters`` are the streaming filters of the
    estimators that ran, by method (the node's one is ``estimator.filter``).
    """

    joint_names: tuple[str, ...]
    stamps_ns: np.ndarray
    start_ns: int
    diop_step: float
    sampling: Sampling
    window: tuple[float, float]
    diop_window: int
    warnings: list[ReportWarning] = field(default_factory=list)
    window_values: dict[tuple[str, str], list[np.ndarray]] = field(default_factory=dict)
    agreement: dict[str, _Sums] = field(default_factory=dict)
    truth_error: dict[tuple[str, str], _Sums] = field(default_factory=dict)
    decimated: dict[str, list[np.ndarray]] = field(default_factory=dict)
    every: int = 1
    truth_every: int = 1
    estimator: Optional[WinchEstimator] = None
    messages_written: int = 0
    methods: tuple[str, ...] = REQUIRED
    node_method: str = 'sihd2'
    filters: dict[str, Filter] = field(default_factory=dict)

    def keep(self, name: str, values: np.ndarray) -> None:
        """Keep decimated rows of a series: (T, J) ones in float32, to halve the memory.

        Seven significant digits are plenty for the figures and the lag; times
        (1-D) stay float64.
        """
        if values.ndim == 2 and values.dtype == np.float64:
            values = values.astype(np.float32)
        self.decimated.setdefault(name, []).append(values)

    def series(self, name: str) -> np.ndarray:
        """Return a decimated series over the whole bag."""
        return np.concatenate(self.decimated[name]) if name in self.decimated else None


def fill_gaps(angles: np.ndarray) -> np.ndarray:
    """Linearly interpolate NaN samples per joint (for the FIR references)."""
    filled = angles.copy()
    rows = np.arange(angles.shape[0])
    for j in range(angles.shape[1]):
        missing = ~np.isfinite(filled[:, j])
        if missing.any() and not missing.all():
            filled[missing, j] = np.interp(rows[missing], rows[~missing], filled[~missing, j])
    return filled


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
           options: ReplayOptions, writer=None, csv: Optional[TextIO] = None,
           progress: Optional[Callable[[int], None]] = None) -> ReplayData:
    """Run the methods over the recording, block by block.

    The node's estimator (``config.estimator``) gives the node's topics; the
    other estimators of the report run on the samples, steps and resets it
    took, as the node would have run them.

    Args:
        states: The input recording.
        truth: Ground truth, if the bag has it.
        config: Estimator configuration (as the node's parameters).
        options: Window and Diop settings.
        writer: Open rosbag2 writer for the estimates bag, or None.
        csv: Open text file for ``estimates.csv``, or None.
        progress: Called with the number of rows done, per block.
    """
    names = config.joint_names
    n_rows, n_joints = states.motor_angles.shape
    stamps = states.stamps_ns
    times = row_times_ns(stamps, config.sample_period)  # the time axis: no zero stamps
    steps = np.diff(times) * 1e-9
    sampling = Sampling.of(times, config.sample_period)
    diop_step = sampling.median
    window = diop_window(options.diop_span, diop_step, options.diop_degree,
                         options.diop_window)
    seconds = (times - times[0]) * 1e-9 if n_rows else np.zeros(0)
    del times
    before = window_offset(window, options.diop_at) * diop_step
    sigma, moved = sigma_window(seconds, states.motor_angles, options.window,
                                (before, window * diop_step - before))
    estimator = WinchEstimator(config)
    node_method = config.estimator
    data = ReplayData(names, stamps, int(stamps[0]) if n_rows else 0, diop_step, sampling,
                      sigma, window, [moved] if moved else [], estimator=estimator,
                      every=max(1, -(-n_rows // DECIMATED_ROWS)),
                      methods=tuple(m for m in METHODS if m in options.methods
                                    or m in REQUIRED or m == node_method),
                      node_method=node_method)
    data.filters = {m: FILTER_METHODS[m].build(config, n_joints) for m in data.methods
                    if m in FILTER_METHODS and m != node_method}
    beside_node = dict(data.filters)  # fed the node's samples block by block
    data.filters[node_method] = estimator.filter
    for key in QUANTITIES:
        data.agreement[key] = _Sums.zeros(n_joints)
        for method in data.methods:
            data.truth_error[(key, method)] = _Sums.zeros(n_joints)
    truth_rows = _truth_rows(states, truth)
    data.truth_every = max(1, -(-truth_rows.size // DECIMATED_ROWS))
    in_window = (seconds >= sigma[0]) & (seconds <= sigma[1])
    # Uneven steps: Diop on the real time axis, over the advancing rows. Each is a
    # recording long: not made for uniform stamps, which do not use them.
    clock, increasing = (None, None) if sampling.uniform else advancing_clock(seconds)
    # Backward difference on row stamps (Matlab diff); non-advancing stamps give NaN.
    row_steps = np.r_[diop_step, np.where(steps > 0, steps, np.nan)]
    del steps  # a whole recording long: not held through the loop

    connections = _connections(writer) if writer is not None else None
    # Three stages a block apart: Diop's FFTs one block ahead in a thread, the
    # cascade and the sums here, the encoding and writing one block behind in
    # another thread (FFTs, the cascade, numpy copies and zstd release the GIL).
    beside = ThreadPoolExecutor(1, thread_name_prefix='diop')
    output = ThreadPoolExecutor(1, thread_name_prefix='output')
    written: Optional[Future] = None

    def diop_block(start: int, stop: int) -> tuple[Future, np.ndarray, int]:
        """Start Diop over rows [start, stop) and their halo: future, filled angles, low."""
        if sampling.uniform:
            low, high = max(0, start - window), min(n_rows, stop + window)
        else:  # the halo is a time span: rows may be denser than the median step
            reach = (window + 2) * diop_step
            low = int(np.searchsorted(clock, clock[start] - reach, 'left'))
            high = int(np.searchsorted(clock, clock[stop - 1] + reach, 'right'))
        filled = fill_gaps(states.motor_angles[low:high] / config.gear_ratio)
        if sampling.uniform:
            return beside.submit(diop_uniform, filled, diop_step, window, options.diop_degree,
                                 options.diop_at), filled, low
        return beside.submit(_diop_uneven, seconds[low:high], filled, increasing[low:high],
                             diop_step, window, options), filled, low

    try:
        ahead = diop_block(0, min(n_rows, BLOCK_ROWS)) if n_rows else None
        for start in range(0, n_rows, BLOCK_ROWS):
            stop = min(n_rows, start + BLOCK_ROWS)
            rows = slice(start, stop)
            diop_future, filled, low = ahead
            if stop < n_rows:
                ahead = diop_block(stop, min(n_rows, stop + BLOCK_ROWS))
            local = slice(start - low, stop - low)
            result = estimator.process(stamps[rows], states.motor_angles[rows])
            node = result.estimate
            dio = diop_future.result().rows(local)
            bd_low = max(0, start - 2)
            bd = backward_difference(filled[bd_low - low:local.stop],
                                     row_steps[bd_low:stop]).rows(slice(start - bd_low, None))
            methods = {node_method: node, 'diop': dio, 'backward_difference': bd}
            for method, beside_filter in beside_node.items():
                # The node's samples, steps and resets, as the estimator classified them.
                methods[method] = beside_filter.run(result.angles, result.steps, result.reset)

            window_rows = in_window[rows]
            for method, estimate in methods.items():
                for key in QUANTITIES:
                    data.window_values.setdefault((key, method), []).append(
                        getattr(estimate, key)[window_rows])
            for key in QUANTITIES:
                data.agreement[key].add(getattr(methods['sihd2'], key) - getattr(dio, key))
            if truth is not None:
                chosen = np.flatnonzero((truth_rows >= start) & (truth_rows < stop))
                local_rows = truth_rows[chosen] - start
                shown = chosen % data.truth_every == 0
                data.keep('truth.seconds', seconds[truth_rows[chosen[shown]]])
                for key in QUANTITIES:
                    exact = getattr(truth, key)[chosen]
                    for method, estimate in methods.items():
                        error = getattr(estimate, key)[local_rows] - exact
                        data.truth_error[(key, method)].add(error)
                        data.keep(f'error.{method}.{key}', error[shown])
            kept = np.arange(start, stop)
            kept = kept[kept % data.every == 0] - start
            data.keep('seconds', seconds[rows][kept])
            data.keep('angle', filled[local][kept])
            for method in dict.fromkeys((node_method, 'sihd2')):  # the others' angles: not shown
                data.keep(f'{method}.position', methods[method].position[kept])
            for method, estimate in methods.items():
                for key in QUANTITIES:
                    data.keep(f'{method}.{key}', getattr(estimate, key)[kept])
            if writer is not None:
                if written is not None:
                    data.messages_written += written.result()
                written = output.submit(_write_block, writer, connections, stamps[rows],
                                        states.log_times_ns[rows], result.accepted, names, node,
                                        dio, bd)
            if csv is not None:
                _write_csv(csv, stamps[rows], node_method, node, dio, bd, names,
                           header=start == 0)
            if progress is not None:
                progress(stop - start)
        if written is not None:
            data.messages_written += written.result()
    finally:
        beside.shutdown()
        output.shutdown()
    return data


def _diop_uneven(seconds: np.ndarray, filled: np.ndarray, increasing: np.ndarray,
                 step: float, window: int, options: ReplayOptions) -> Estimate:
    """Diop at the real stamps; NaN on rows whose stamp does not increase."""
    out = [np.full(filled.shape, np.nan) for _ in range(3)]
    if increasing.sum() > 1:
        fit = diop_resampled(seconds[increasing], filled[increasing], step, window,
                             options.diop_degree, options.diop_at)
        for values, fitted in zip(out, (fit.position, fit.velocity, fit.acceleration)):
            values[increasing] = fitted
    return Estimate(*out)


def _connections(writer) -> dict[str, object]:
    kinds = {NODE_STATES: 'sensor_msgs/msg/JointState',
             NODE_ESTIMATES: 'trajectory_msgs/msg/JointTrajectory',
             DIOP_ESTIMATES: 'trajectory_msgs/msg/JointTrajectory',
             BD_ESTIMATES: 'trajectory_msgs/msg/JointTrajectory'}
    return {topic: writer.add_connection(topic, kind, typestore=TYPESTORE)
            for topic, kind in kinds.items()}


def _encode(layout, stamps: np.ndarray, *arrays: np.ndarray) -> MessageBlock:
    """Messages of a fixed layout, built in place as MCAP records.

    Built a few hundred kB at a time: each field is a column write, and the
    rows of a whole block would not stay in the cache from one field to the next.
    """
    block = MessageBlock.empty(stamps.size, layout.size)
    step = max(1, ENCODE_BYTES // layout.size)
    for start in range(0, stamps.size, step):
        rows = slice(start, start + step)
        layout.encode(stamps[rows], *(a[rows] for a in arrays), out=block.messages[rows])
    return block


def _joint_groups(accepted: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """Rows grouped by which joints they updated: (joints used, rows) per group."""
    if accepted.all():  # the usual block: every joint in every row
        return [(np.ones(accepted.shape[1], bool), np.arange(accepted.shape[0]))]
    codes = np.packbits(accepted, axis=1, bitorder='little')
    patterns, first, group = np.unique(codes.view(f'V{codes.shape[1]}').ravel(),
                                       return_index=True, return_inverse=True)
    return [(accepted[first[g]], np.flatnonzero(group == g)) for g in range(patterns.size)]


def _write_block(writer, connections, stamps, log_times, accepted, names, node, dio,
                 bd) -> int:
    """Write one block of the four output topics (``node``: the node's estimator's).

    The node's topics list, per message, the joints that message updated:
    rows are grouped by that set and each group is encoded in one batch.
    """
    streams = []
    for used, rows in _joint_groups(accepted):
        if not used.any():
            continue
        states, estimates = estimate_layouts(tuple(n for n, u in zip(names, used) if u))
        position = node.position[rows][:, used]
        velocity = node.velocity[rows][:, used]
        streams += [
            (connections[NODE_STATES], log_times[rows],
             _encode(states, stamps[rows], position, velocity)),
            (connections[NODE_ESTIMATES], log_times[rows], _encode(
                estimates, stamps[rows], position, velocity, node.acceleration[rows][:, used])),
        ]
    trajectory = estimate_layouts(tuple(names))[1]
    for topic, estimate in ((DIOP_ESTIMATES, dio), (BD_ESTIMATES, bd)):
        finite = np.flatnonzero(np.isfinite(estimate.acceleration).all(axis=1))
        streams.append((connections[topic], log_times[finite], _encode(
            trajectory, stamps[finite], estimate.position[finite], estimate.velocity[finite],
            estimate.acceleration[finite])))
    return write_interleaved(writer, streams)


def _write_csv(csv: TextIO, stamps, node_method: str, node, dio, bd, names,
               header: bool) -> None:
    columns = [(node_method, node, ('position', 'velocity', 'acceleration')),
               ('diop', dio, QUANTITIES), ('backward_difference', bd, QUANTITIES)]
    if header:
        titles = ['stamp_ns'] + [f'{name}.{method}.{key}' for method, _, keys in columns
                                 for key in keys for name in names]
        csv.write(','.join(titles) + '\n')
    table = np.hstack([getattr(estimate, key) for _, estimate, keys in columns
                       for key in keys])
    # Stamps as integers: through a float64 they lose up to 128 ns at 1.7e18 ns.
    values = StringIO()
    np.savetxt(values, table, delimiter=',', fmt='%.17g')
    csv.writelines(f'{stamp},{line}\n' for stamp, line in
                   zip(np.asarray(stamps, dtype=np.int64).tolist(),
                       values.getvalue().splitlines()))
