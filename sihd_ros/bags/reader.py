"""Reading JointState (and ground truth) from rosbag2, bare MCAP and ROS 1 bags."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator, Optional, Sequence

import numpy as np
from rosbags.highlevel import AnyReader
from rosbags.interfaces import Connection

from sihd_ros.bags.mcap_reader import IndexUnusable, read_indexed
from sihd_ros.bags.recovery import mcap_files, Recovery
from sihd_ros.messages.cdr import joint_trajectory_layout, Layout, RawMessages
from sihd_ros.messages.joint_states import JointStateDecoder
from sihd_ros.messages.names import JOINT_STATE, JOINT_TRAJECTORY
from sihd_ros.messages.typestore import TYPESTORE
from sihd_ros.reports.report_warnings import MALFORMED_GROUND_TRUTH

__all__ = ['BagError', 'DamagedBagError', 'GroundTruth', 'JointStates', 'MALFORMED_TRUTH',
           'NoJointsError', 'open_bag', 'read_bag', 'topic_connections']

#: Reason in ``JointStates.rejected``: a ground-truth message that does not decode
#: (the name of the warning it leads to).
MALFORMED_TRUTH = MALFORMED_GROUND_TRUTH
#: Messages decoded per block: bounds the raw bytes held at once.
BLOCK = 50_000


class BagError(Exception):
    """A bag cannot be read as asked; the message names the file."""


class DamagedBagError(BagError):
    """The bag cannot be opened or read to its end (truncated, corrupt)."""


class NoJointsError(BagError):
    """No message has a sample of the configured joints.

    Attributes:
        available: The joint names the topic does have, in first-seen order.
    """

    def __init__(self, message: str, available: Sequence[str]) -> None:
        super().__init__(message)
        self.available = tuple(available)


@dataclass
class JointStates:
    """JointState messages of one topic, mapped onto the configured joints.

    Attributes:
        joint_names: Configured joints (column order).
        stamps_ns: (T,) header stamps of the messages kept.
        log_times_ns: (T,) bag log times of the messages kept.
        motor_angles: (T, J) positions, NaN where a joint is absent or not finite.
        messages: Messages on the topic, kept or not.
        rejected: Rejected messages and skipped samples, by reason; also
            ground-truth messages that do not decode (``MALFORMED_TRUTH``).
        unknown_names: Names seen that are not configured (ignored).
        bag_joint_names: Every joint name on the topic, in first-seen order.
        recovered: What was read of a damaged MCAP, or None for a sound bag.
        motor_velocities: (T, J) the messages' ``velocity`` field (motor
            shaft, rad/s), NaN where absent; None when no message has one.
    """

    joint_names: tuple[str, ...]
    stamps_ns: np.ndarray
    log_times_ns: np.ndarray
    motor_angles: np.ndarray
    messages: int
    rejected: Counter[str] = field(default_factory=Counter)
    unknown_names: int = 0
    bag_joint_names: tuple[str, ...] = ()
    recovered: Optional[Recovery] = None
    motor_velocities: Optional[np.ndarray] = None


@dataclass(frozen=True)
class GroundTruth:
    """Exact output-shaft values from ``/craft/ground_truth``, in configured order."""

    stamps_ns: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray


def open_bag(path: Path) -> AnyReader:
    """Open a bag of any kind rosbags reads (Jazzy type store); BagError names the file."""
    if not Path(path).exists():
        raise BagError(f'{path}: no such bag')
    try:
        reader = AnyReader([Path(path)], default_typestore=TYPESTORE)
        reader.open()
    except Exception as error:  # noqa: B902 - rosbags raises many types
        raise DamagedBagError(f'{path}: cannot open bag: {error}') from None
    return reader


def topic_connections(reader: AnyReader, path: Path, topic: str, msgtype: str
                      ) -> list[Connection]:
    """Return the connections of ``topic``, checked to be ``msgtype``; else BagError."""
    connections = [c for c in reader.connections if c.topic == topic]
    if not connections:
        topics = ', '.join(sorted({c.topic for c in reader.connections})) or 'none'
        raise BagError(f'{path}: no topic {topic} (topics: {topics})')
    wrong = [c.msgtype for c in connections if c.msgtype != msgtype]
    if wrong:
        raise BagError(f'{path}: topic {topic} has type {wrong[0]}, not {msgtype}')
    return connections


def _blocks(reader: AnyReader, connections: list[Connection], path: Path
            ) -> Iterator[tuple[str, RawMessages, np.ndarray]]:
    """Yield (topic, raw messages, log times) blocks from rosbags, in log-time order."""
    raws: dict[str, list[bytes]] = {}
    times: dict[str, list[int]] = {}
    try:
        for connection, log_time, raw in reader.messages(connections=connections):
            raws.setdefault(connection.topic, []).append(raw)
            times.setdefault(connection.topic, []).append(log_time)
            if len(raws[connection.topic]) >= BLOCK:
                yield connection.topic, RawMessages.join(raws.pop(connection.topic)), np.array(
                    times.pop(connection.topic), dtype=np.int64)
    except Exception as error:  # noqa: B902 - corrupt chunks surface as many types
        raise DamagedBagError(f'{path}: bag is corrupt or truncated: {error}') from None
    for topic, block in raws.items():
        yield topic, RawMessages.join(block), np.array(times[topic], dtype=np.int64)


def read_bag(path: Path, topic: str, joint_names: Sequence[str],
             truth_topic: Optional[str] = None,
             progress: Optional[Callable[[int], None]] = None
             ) -> tuple[JointStates, Optional[GroundTruth]]:
    """Read a JointState topic (and, when present, the ground truth) in one pass.

    Indexed MCAP files are read a chunk at a time (:mod:`~sihd_ros.bags.mcap_reader`);
    other bags, and MCAP files whose indexes do not account for every message,
    message by message with rosbags; both give the messages in log-time order.
    An MCAP that the indexed reader refuses (a killed recorder leaves no
    summary; a corrupt chunk) is read again as a stream up to the damage
    (:mod:`~sihd_ros.bags.recovery`); ``recovered`` then says what was found.

    Args:
        path: rosbag2 directory, bare ``.mcap`` file, or ROS 1 ``.bag``.
        topic: JointState topic.
        joint_names: Configured joints.
        truth_topic: JointTrajectory ground-truth topic, read when in the bag.
        progress: Called with the number of messages read, per block.

    Raises:
        BagError: Missing or unreadable bag (nothing recoverable), missing
            topic, wrong type, or no configured joint in any message.
    """
    try:
        reader = open_bag(path)
        try:
            connections = topic_connections(reader, path, topic, JOINT_STATE)
            truth_connections = []
            if truth_topic and any(c.topic == truth_topic for c in reader.connections):
                truth_connections = topic_connections(reader, path, truth_topic,
                                                      JOINT_TRAJECTORY)
            wanted = connections + truth_connections
            expected: Counter[str] = Counter()
            for connection in wanted:
                expected[connection.topic] += connection.msgcount
            files = mcap_files(path) if reader.is2 else []
            if files:
                try:
                    return _decode(path, topic, joint_names, truth_topic, progress,
                                   read_indexed(files, list(expected), expected),
                                   reader.deserialize, True, expected)
                except IndexUnusable:
                    pass  # read message by message instead
            return _decode(path, topic, joint_names, truth_topic, progress,
                           _blocks(reader, wanted, path), reader.deserialize, reader.is2,
                           expected)
        finally:
            reader.close()
    except DamagedBagError as error:
        if not mcap_files(path):
            raise
        return _recover(path, topic, joint_names, truth_topic, progress, error)


def _recover(path: Path, topic: str, joint_names: Sequence[str], truth_topic: Optional[str],
             progress: Optional[Callable[[int], None]], damage: DamagedBagError
             ) -> tuple[JointStates, Optional[GroundTruth]]:
    """Read a damaged MCAP recording as a stream (see :func:`read_bag`)."""
    recovery = Recovery(tuple(mcap_files(path)), str(damage))

    def check() -> None:
        if not recovery.counts:
            raise BagError(f'{damage}; no complete message could be read from it') from None
        if topic not in recovery.types:
            topics = ', '.join(sorted(recovery.types))
            raise BagError(f'{path}: no topic {topic} in what could be read (topics: '
                           f'{topics})')
        if recovery.types[topic] != JOINT_STATE:
            raise BagError(f'{path}: topic {topic} has type {recovery.types[topic]}, not '
                           f'{JOINT_STATE}')

    try:
        wanted = [topic] if truth_topic is None else [topic, truth_topic]
        blocks = ((t, RawMessages.join(raws), times) for t, raws, times in recovery.blocks(wanted))
        states, truth = _decode(path, topic, joint_names, truth_topic, progress, blocks,
                                TYPESTORE.deserialize_cdr, True)
    except NoJointsError:
        check()
        raise
    check()
    states.recovered = recovery
    return states, truth


class _Columns:
    """Rows appended block by block into arrays sized for the expected count.

    Filling arrays in place, rather than concatenating blocks at the end, keeps
    one copy of a long recording in memory instead of two.
    """

    def __init__(self, capacity: int) -> None:
        self.capacity = max(1, capacity)
        self.arrays: list[np.ndarray] = []
        self.size = 0

    def append(self, *columns: np.ndarray) -> None:
        count = len(columns[0])
        if not self.arrays:
            self.arrays = [np.empty((self.capacity,) + c.shape[1:], c.dtype) for c in columns]
        if self.size + count > self.capacity:  # more messages than expected
            self.capacity = max(2 * self.capacity, self.size + count)
            self.arrays = [np.concatenate([a[:self.size], np.empty(
                (self.capacity - self.size,) + a.shape[1:], a.dtype)]) for a in self.arrays]
        for array, column in zip(self.arrays, columns):
            array[self.size:self.size + count] = column
        self.size += count

    def result(self) -> list[np.ndarray]:
        """Return the columns (empty list: no rows)."""
        return [a[:self.size] for a in self.arrays]


def _in_log_time_order(log_times: np.ndarray, *columns: np.ndarray) -> list[np.ndarray]:
    """Return the columns sorted by log time (stable: ties keep their read order)."""
    if log_times.size < 2 or (np.diff(log_times) >= 0).all():
        return [log_times, *columns]
    order = np.argsort(log_times, kind='stable')
    return [log_times[order]] + [c[order] for c in columns]


def _decode(path: Path, topic: str, joint_names: Sequence[str], truth_topic: Optional[str],
            progress: Optional[Callable[[int], None]],
            blocks: Iterable[tuple[str, RawMessages, np.ndarray]],
            deserialize: Callable[[bytes, str], Any], learn_layouts: bool,
            expected: Optional[Counter[str]] = None
            ) -> tuple[JointStates, Optional[GroundTruth]]:
    """Decode the JointState and ground-truth blocks of a bag, into log-time order.

    ``expected`` (messages per topic, from the bag's metadata) sizes the arrays.
    """
    expected = expected or Counter()
    decoder = JointStateDecoder(joint_names, deserialize, learn_layouts=learn_layouts)
    rows = _Columns(expected[topic])
    # Velocities only from the first message that has them (a (T, J) array of NaN
    # would double the memory of a long recording that has none).
    velocities = _Columns(expected[topic])
    without_velocity = 0
    truth = _Truth(joint_names, _Columns(0 if truth_topic is None else expected[truth_topic]))
    messages = 0
    for block_topic, raws, times in blocks:
        if block_topic == topic:
            messages += len(raws)
            *decoded, velocity = decoder.decode_block(raws, times)
            rows.append(*decoded)
            if velocities.size or np.isfinite(velocity).any():
                if without_velocity:
                    velocities.append(np.full((without_velocity, len(joint_names)), np.nan))
                    without_velocity = 0
                velocities.append(velocity)
            else:
                without_velocity += len(velocity)
        elif block_topic == truth_topic:
            truth.add(raws, times)
        if progress is not None:
            progress(len(raws))
    stamps, log_times, angles = rows.result() if rows.size else (
        np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, len(joint_names))))
    available = tuple(decoder.names_seen)
    if not np.isfinite(angles).any():
        raise NoJointsError(f'{path}: no sample of the configured joints '
                            f'({", ".join(joint_names) or "none"}) on {topic}; its joints: '
                            f'{", ".join(available) or "none"}', available)
    measured = velocities.result()
    log_times, stamps, angles, *measured = _in_log_time_order(log_times, stamps, angles,
                                                              *measured)
    rejected = decoder.rejected
    if truth.malformed:
        rejected[MALFORMED_TRUTH] = truth.malformed
    states = JointStates(tuple(joint_names), stamps, log_times, angles, messages,
                         rejected, decoder.unknown, available,
                         motor_velocities=measured[0] if measured else None)
    return states, truth.result()


@dataclass
class _Truth:
    """Ground-truth JointTrajectory blocks (fixed layout, as sihd_sim writes them).

    The layout is the first decodable message's; a message of any other
    layout, or names without the configured joints, make the whole ground
    truth unusable. A message that does not decode is counted in
    ``malformed`` and skipped.
    """

    joint_names: Sequence[str]
    rows: _Columns
    layout: Optional[tuple[Layout, list[int]]] = None
    usable: bool = True
    malformed: int = 0

    def add(self, raws: RawMessages, log_times: np.ndarray) -> None:
        if not self.usable:
            return
        if self.layout is None:
            first = next(filter(None, (_deserialize(raws[k]) for k in range(len(raws)))),
                         None)
            if first is None:
                self.malformed += len(raws)
                return
            names = list(first.joint_names)
            if not set(self.joint_names) <= set(names):
                self.usable = False
                return
            self.layout = (joint_trajectory_layout(names, first.header.frame_id),
                           [names.index(name) for name in self.joint_names])
        layout, columns = self.layout
        matched, block = layout.match_block(raws)
        for k in np.flatnonzero(~matched):
            if _deserialize(raws[int(k)]) is not None:  # another layout: not sihd_sim's truth
                self.usable = False
                return
            self.malformed += 1
        stamps, (position, velocity, acceleration) = layout.decode(block)
        self.rows.append(log_times[matched], stamps, position[:, columns],
                         velocity[:, columns], acceleration[:, columns])

    def result(self) -> Optional[GroundTruth]:
        """Return the ground truth in log-time order, or None if unusable or absent."""
        if not self.usable or not self.rows.size:
            return None
        return GroundTruth(*_in_log_time_order(*self.rows.result())[1:])


def _deserialize(raw: bytes) -> Any:
    """Return a ground-truth JointTrajectory, or None when it does not decode."""
    try:
        return TYPESTORE.deserialize_cdr(raw, JOINT_TRAJECTORY)
    except Exception:  # noqa: B902 - rosbags raises many types on bad bytes
        return None
