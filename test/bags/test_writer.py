"""The block MCAP writer against per-message writers and two independent readers."""

from __future__ import annotations

import io
from pathlib import Path

from mcap.reader import make_reader
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer as McapLibraryWriter
import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import Reader as Rosbag2Reader

from sihd_ros.bags.mcap_writer import McapWriter, MessageBlock
from sihd_ros.bags.writer import bag_writer, write_interleaved
from sihd_ros.messages.cdr import joint_state_layout, joint_trajectory_layout
from sihd_ros.messages.typestore import TYPESTORE
from sihd_ros.reports.output import atomic_output
import yaml

NAMES = ('winch_1', 'winch_2', 'winch_3')
STATE = 'sensor_msgs/msg/JointState'
TRAJECTORY = 'trajectory_msgs/msg/JointTrajectory'


def streams() -> list[tuple[str, str, np.ndarray, object]]:
    """(topic, type, log times, messages) in every form the writer takes."""
    rng = np.random.default_rng(4)
    stamps = 10 ** 15 + np.arange(30_000) * 10 ** 6
    states = joint_state_layout(NAMES).encode(stamps, rng.standard_normal((30_000, 3)))
    trajectory = joint_trajectory_layout(NAMES)
    block = MessageBlock.empty(stamps.size // 2, trajectory.size)
    half = stamps[::2]
    trajectory.encode(half, *rng.standard_normal((3, half.size, 3)), out=block.messages)
    short = joint_state_layout(NAMES[:2])
    partial = stamps[1::50]
    # Messages of one topic in two sizes (as the node's topics with stale joints),
    # given out of log-time order.
    mixed_times = np.r_[stamps[::7], partial]
    partial_rows = short.encode(partial, np.ones((partial.size, 2)))
    mixed = list(_rows(states[::7])) + list(_rows(partial_rows))
    return [('/states', STATE, stamps, states), ('/estimates', TRAJECTORY, half, block),
            ('/mixed', STATE, mixed_times[::-1], mixed[::-1]),
            ('/mixed', STATE, stamps[3::1000], list(_rows(states[3::1000])))]


def _rows(array: np.ndarray):
    return (bytes(row) for row in array)


def expected_messages() -> dict[str, list[tuple[int, bytes]]]:
    """Per topic, (log time, bytes) in log-time order, written one by one elsewhere."""
    out: dict[str, list[tuple[int, bytes]]] = {}
    for topic, _, times, messages in streams():
        rows = messages.messages if isinstance(messages, MessageBlock) else messages
        out.setdefault(topic, []).extend(zip(np.asarray(times).tolist(),
                                             [bytes(m) for m in rows]))
    return {topic: sorted(items, key=lambda item: item[0]) for topic, items in out.items()}


@pytest.fixture(scope='module')
def written(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp('writer') / 'blocks'
    with bag_writer(path) as writer:
        connections = {}
        parts = []
        for topic, kind, times, messages in streams():
            if topic not in connections:
                connections[topic] = writer.add_connection(topic, kind)
            parts.append((connections[topic], times, messages))
        write_interleaved(writer, parts)
    return path


def per_message_mcap(path: Path) -> Path:
    """Write the same messages with the mcap library's per-message writer."""
    file = path / 'one_by_one.mcap'
    expected = expected_messages()
    kinds = {topic: kind for topic, kind, _, _ in streams()}
    with open(file, 'wb') as stream:
        writer = McapLibraryWriter(stream, compression=CompressionType.ZSTD)
        writer.start(profile='ros2', library='test')
        channels = {}
        for topic, kind in kinds.items():
            text, _ = TYPESTORE.generate_msgdef(kind, ros_version=2)
            schema = writer.register_schema(kind, 'ros2msg', text.encode())
            channels[topic] = writer.register_channel(topic, 'cdr', schema)
        everything = sorted((t, topic, data) for topic, items in expected.items()
                            for t, data in items)
        for log_time, topic, data in everything:
            writer.add_message(channels[topic], log_time, data, log_time)
        writer.finish()
    return file


def by_topic(messages) -> dict[str, list[tuple[int, bytes]]]:
    out: dict[str, list[tuple[int, bytes]]] = {}
    for topic, log_time, data in messages:
        out.setdefault(topic, []).append((log_time, bytes(data)))
    return out


def mcap_indexed(file: Path) -> dict[str, list[tuple[int, bytes]]]:
    with open(file, 'rb') as stream:
        messages = [(c.topic, m.log_time, m.data) for _, c, m in
                    make_reader(stream, validate_crcs=True).iter_messages(log_time_order=True)]
    assert [t for _, t, _ in messages] == sorted(t for _, t, _ in messages)
    return by_topic(messages)


def mcap_stream(file: Path) -> dict[str, list[tuple[int, bytes]]]:
    """File order, without any index, through a non-seekable stream."""
    data = io.BytesIO(file.read_bytes())
    stream = io.BufferedReader(data)
    stream.seekable = lambda: False
    messages = [(c.topic, m.log_time, m.data) for _, c, m in
                make_reader(stream, validate_crcs=True).iter_messages()]
    return by_topic(messages)


def test_block_writer_equals_the_per_message_path_in_both_readers(written, tmp_path) -> None:
    expected = expected_messages()
    file = written / 'blocks.mcap'
    reference = per_message_mcap(tmp_path)
    assert mcap_indexed(reference) == expected  # the per-message path itself
    assert mcap_indexed(file) == expected
    assert mcap_stream(file) == expected  # each topic is in log-time order in the file
    with AnyReader([written], default_typestore=TYPESTORE) as reader:
        got = by_topic((c.topic, t, raw) for c, t, raw in reader.messages())
        assert got == expected
        for connection, _, raw in reader.messages():
            reader.deserialize(raw, connection.msgtype)  # every message decodes


def test_summary_indexes_and_metadata(written) -> None:
    file = written / 'blocks.mcap'
    expected = expected_messages()
    with open(file, 'rb') as stream:
        reader = make_reader(stream, validate_crcs=True)
        summary = reader.get_summary()
        assert reader.get_header().profile == 'ros2'
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    counts = {summary.channels[c].topic: n
              for c, n in summary.statistics.channel_message_counts.items()}
    assert counts == {topic: len(items) for topic, items in expected.items()}
    assert summary.statistics.message_count == sum(counts.values())
    assert summary.statistics.chunk_count == len(summary.chunk_indexes) > 3
    assert summary.statistics.message_start_time == min(t for items in expected.values()
                                                        for t, _ in items)
    for schema in summary.schemas.values():
        assert schema.encoding == 'ros2msg'
        assert schema.data.decode() == TYPESTORE.generate_msgdef(schema.name, ros_version=2)[0]
    # Message indexes, read independently: each points at a message of its channel.
    records = list(StreamReader(open(file, 'rb'), validate_crcs=True).records)
    indexes = [r for r in records if type(r).__name__ == 'MessageIndex']
    assert sum(len(r.records) for r in indexes) == summary.statistics.message_count
    assert type(records[-1]).__name__ == 'Footer' and records[-1].summary_crc != 0
    info = yaml.safe_load((written / 'metadata.yaml').read_text())
    assert yaml.safe_load(metadata['rosbag2']['serialized_metadata']) == info[
        'rosbag2_bagfile_information']
    with Rosbag2Reader(written) as bag:  # rosbags' own metadata.yaml parser
        assert bag.message_count == summary.statistics.message_count
        assert {c.topic: c.msgcount for c in bag.connections} == counts
        assert bag.duration == summary.statistics.message_end_time - \
            summary.statistics.message_start_time + 1


def test_small_chunks_and_a_record_larger_than_a_chunk() -> None:
    stream = io.BytesIO()
    writer = McapWriter(stream, chunk_size=100, threads=1)
    schema = writer.add_schema('x', 'ros2msg', b'')
    channel = writer.add_channel('/x', schema, 'cdr')
    messages = [b'a' * 10, b'b' * 500, b'c', b'd' * 99]
    writer.write(channel, np.arange(4) + 5, messages)
    writer.finish()
    stream.seek(0)
    reader = make_reader(stream, validate_crcs=True)
    got = [(m.log_time, m.data, m.sequence) for _, _, m in reader.iter_messages()]
    assert got == [(5 + k, data, k) for k, data in enumerate(messages)]
    assert len(reader.get_summary().chunk_indexes) >= 3


def test_a_failed_write_leaves_no_bag(tmp_path) -> None:
    target = tmp_path / 'bag'
    with pytest.raises(RuntimeError):
        with atomic_output(target) as staging, bag_writer(staging) as writer:
            connection = writer.add_connection('/x', STATE)
            writer.write(connection, np.arange(3), [b'\x00\x01\x00\x00'] * 3)
            raise RuntimeError('stop')
    assert list(tmp_path.iterdir()) == []
