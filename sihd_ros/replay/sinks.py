"""The replay's output sinks: the estimates bag and ``estimates.csv``, a block at a time.

The bag sink encodes and writes one block behind the estimates, in a thread
of its own (numpy copies and zstd release the GIL).
"""

from __future__ import annotations

from concurrent.futures import Future, ThreadPoolExecutor
from io import StringIO
from types import TracebackType
from typing import Optional, Protocol, Sequence, TextIO

import numpy as np

from sihd_ros.analysis.quantities import QUANTITIES
from sihd_ros.bags.mcap_writer import MessageBlock
from sihd_ros.bags.reader import JointStates
from sihd_ros.bags.writer import BagWriter, Connection, write_interleaved
from sihd_ros.estimation import Estimate
from sihd_ros.messages.cdr import estimate_layouts, Layout
from sihd_ros.messages.names import (BACKWARD_DIFFERENCE_ESTIMATES as BD_ESTIMATES, DIOP_ESTIMATES,
                                     JOINT_STATE, JOINT_TRAJECTORY, NODE_ESTIMATES, NODE_STATES)
from sihd_ros.messages.typestore import TYPESTORE
from sihd_ros.replay.gathered import Block

__all__ = ['BagSink', 'CsvSink', 'Sink']

#: Bytes of output messages encoded at a time (fits in a core's L2 cache).
ENCODE_BYTES = 1 << 18


class Sink(Protocol):
    """Where the replay's estimates go, a block at a time."""

    def write(self, block: Block) -> None:
        """Take one block's estimates (blocks come in row order)."""

    def finish(self) -> None:
        """Complete the output after the last block."""


class BagSink:
    """The four output topics of the estimates bag, written one block behind.

    A context manager: leaving it waits for the block being written.
    """

    def __init__(self, writer: BagWriter, states: JointStates, names: Sequence[str],
                 node_method: str) -> None:
        self.writer = writer
        self.states = states
        self.names = tuple(names)
        self.node_method = node_method
        self.connections = _connections(writer)
        self.pool = ThreadPoolExecutor(1, thread_name_prefix='output')
        self.written: Optional[Future[int]] = None
        #: Messages written so far.
        self.messages = 0

    def __enter__(self) -> BagSink:
        return self

    def __exit__(self, kind: Optional[type[BaseException]], error: Optional[BaseException],
                 trace: Optional[TracebackType]) -> None:
        self.pool.shutdown()

    def write(self, block: Block) -> None:
        """Start writing the block once the previous one is written."""
        self.finish()
        estimates = block.estimates
        self.written = self.pool.submit(
            _write_block, self.writer, self.connections, self.states.stamps_ns[block.rows],
            self.states.log_times_ns[block.rows], block.accepted, self.names,
            estimates[self.node_method], estimates['diop'], estimates['backward_difference'])

    def finish(self) -> None:
        """Wait for the block being written."""
        if self.written is not None:
            self.messages += self.written.result()
            self.written = None


class CsvSink:
    """``estimates.csv``: the stamp, then the node's estimator's, Diop's and BD's columns."""

    def __init__(self, stream: TextIO, states: JointStates, names: Sequence[str],
                 node_method: str) -> None:
        self.stream = stream
        self.stamps = states.stamps_ns
        self.names = tuple(names)
        self.node_method = node_method

    def write(self, block: Block) -> None:
        """Append the block's rows (the header before the first)."""
        estimates = block.estimates
        _write_csv(self.stream, self.stamps[block.rows], self.node_method,
                   estimates[self.node_method], estimates['diop'],
                   estimates['backward_difference'], self.names, header=block.start == 0)

    def finish(self) -> None:
        """Nothing left to write: every block is written as it comes."""


def _connections(writer: BagWriter) -> dict[str, Connection]:
    kinds = {NODE_STATES: JOINT_STATE, NODE_ESTIMATES: JOINT_TRAJECTORY,
             DIOP_ESTIMATES: JOINT_TRAJECTORY, BD_ESTIMATES: JOINT_TRAJECTORY}
    return {topic: writer.add_connection(topic, kind, typestore=TYPESTORE)
            for topic, kind in kinds.items()}


def _encode(layout: Layout, stamps: np.ndarray, *arrays: np.ndarray) -> MessageBlock:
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


def _write_block(writer: BagWriter, connections: dict[str, Connection], stamps: np.ndarray,
                 log_times: np.ndarray, accepted: np.ndarray, names: tuple[str, ...],
                 node: Estimate, dio: Estimate, bd: Estimate) -> int:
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


def _write_csv(csv: TextIO, stamps: np.ndarray, node_method: str, node: Estimate,
               dio: Estimate, bd: Estimate, names: tuple[str, ...], header: bool) -> None:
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
