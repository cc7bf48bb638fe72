"""Reading JointState from every bag kind, and the errors that name the file."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import get_typestore, Stores

from sihd_ros.bags.reader import BagError, read_bag
from sihd_ros.messages.typestore import TYPESTORE

NAMES = [f'winch_{i}' for i in range(1, 4)]
T = TYPESTORE.types


def state(stamp: int, names, positions):
    return T['sensor_msgs/msg/JointState'](
        header=T['std_msgs/msg/Header'](stamp=T['builtin_interfaces/msg/Time'](
            sec=stamp // 10 ** 9, nanosec=stamp % 10 ** 9), frame_id=''),
        name=list(names), position=np.asarray(positions, float), velocity=np.zeros(0),
        effort=np.zeros(0))


def mixed_messages() -> list:
    """Regular messages with reordered, partial, malformed and NaN ones mixed in."""
    out = []
    for k in range(50):
        stamp = 10 ** 12 + k * 10 ** 6
        values = [k + 0.1, k + 0.2, k + 0.3]
        if k == 5:
            out.append(state(stamp, NAMES[::-1], values[::-1]))
        elif k == 6:
            out.append(state(stamp, NAMES[:2], values[:2]))
        elif k == 7:
            out.append(state(stamp, NAMES, values[:1]))  # position shorter than name
        elif k == 8:
            out.append(state(stamp, NAMES + ['extra'], values + [9.0]))
        elif k == 9:
            out.append(state(stamp, NAMES, [values[0], np.nan, values[2]]))
        else:
            out.append(state(stamp, NAMES, values))
    return out


def expected_angles() -> np.ndarray:
    rows = []
    for k in range(50):
        if k == 7:
            continue
        row = [k + 0.1, k + 0.2, k + 0.3]
        if k == 6:
            row[2] = np.nan
        if k == 9:
            row[1] = np.nan
        rows.append(row)
    return np.array(rows)


def write_rosbag2(path: Path, storage: StoragePlugin) -> Path:
    with Writer(path, version=9, storage_plugin=storage) as writer:
        connection = writer.add_connection('/joint_states', 'sensor_msgs/msg/JointState',
                                           typestore=TYPESTORE)
        for message in mixed_messages():
            stamp = message.header.stamp.sec * 10 ** 9 + message.header.stamp.nanosec
            writer.write(connection, stamp, TYPESTORE.serialize_cdr(
                message, 'sensor_msgs/msg/JointState'))
    return path


@pytest.mark.parametrize('kind', ['mcap', 'sqlite3', 'bare_mcap', 'ros1'])
def test_every_bag_kind_gives_the_same_rows(tmp_path, kind) -> None:
    if kind == 'ros1':
        store = get_typestore(Stores.ROS1_NOETIC)
        path = tmp_path / 'states.bag'
        with Writer1(path) as writer:
            connection = writer.add_connection('/joint_states', 'sensor_msgs/msg/JointState',
                                               typestore=store)
            for message in mixed_messages():
                stamp = message.header.stamp.sec * 10 ** 9 + message.header.stamp.nanosec
                ros1 = store.types['sensor_msgs/msg/JointState'](
                    header=store.types['std_msgs/msg/Header'](
                        seq=0, stamp=store.types['builtin_interfaces/msg/Time'](
                            sec=message.header.stamp.sec,
                            nanosec=message.header.stamp.nanosec), frame_id=''),
                    name=message.name, position=message.position, velocity=np.zeros(0),
                    effort=np.zeros(0))
                writer.write(connection, stamp, store.serialize_ros1(
                    ros1, 'sensor_msgs/msg/JointState'))
    else:
        storage = StoragePlugin.SQLITE3 if kind == 'sqlite3' else StoragePlugin.MCAP
        path = write_rosbag2(tmp_path / 'states', storage)
        if kind == 'bare_mcap':
            path = path / 'states.mcap'
    states, truth = read_bag(path, '/joint_states', NAMES)
    assert truth is None
    np.testing.assert_array_equal(states.motor_angles, expected_angles())
    assert states.messages == 50 and states.stamps_ns.size == 49
    assert states.rejected == {'position_shorter_than_name': 1, 'non_finite_position': 1}
    assert states.unknown_names == 1


def test_missing_bag_topic_and_joints_are_errors_naming_the_file(tmp_path) -> None:
    path = write_rosbag2(tmp_path / 'states', StoragePlugin.MCAP)
    with pytest.raises(BagError, match='no such bag'):
        read_bag(tmp_path / 'nothing', '/joint_states', NAMES)
    with pytest.raises(BagError, match=r'states: no topic /js \(topics: /joint_states\)'):
        read_bag(path, '/js', NAMES)
    with pytest.raises(BagError, match='no sample of the configured joints'):
        read_bag(path, '/joint_states', ['elbow'])


def test_corrupt_and_truncated_bags_are_errors(tmp_path) -> None:
    path = write_rosbag2(tmp_path / 'states', StoragePlugin.MCAP)
    data = (path / 'states.mcap').read_bytes()
    (path / 'states.mcap').write_bytes(data[:len(data) // 2])
    with pytest.raises(BagError, match=str(path)):
        read_bag(path, '/joint_states', NAMES)
    garbage = tmp_path / 'garbage.mcap'
    garbage.write_bytes(b'not a bag at all' * 100)
    with pytest.raises(BagError, match='garbage.mcap'):
        read_bag(garbage, '/joint_states', NAMES)


def write_mcap_library(path: Path, order, **options) -> Path:
    """Write the mixed messages in ``order`` with the mcap library (small chunks)."""
    from mcap.writer import Writer as McapWriter
    with open(path, 'wb') as stream:
        writer = McapWriter(stream, chunk_size=600, **options)
        writer.start(profile='ros2', library='test')
        text, _ = TYPESTORE.generate_msgdef('sensor_msgs/msg/JointState', ros_version=2)
        schema = writer.register_schema('sensor_msgs/msg/JointState', 'ros2msg', text.encode())
        channel = writer.register_channel('/joint_states', 'cdr', schema)
        messages = mixed_messages()
        for k in order:
            stamp = messages[k].header.stamp.sec * 10 ** 9 + messages[k].header.stamp.nanosec
            writer.add_message(channel, stamp, bytes(TYPESTORE.serialize_cdr(
                messages[k], 'sensor_msgs/msg/JointState')), stamp)
        writer.finish()
    return path


@pytest.mark.parametrize('indexed', [True, False])
def test_mcap_chunks_out_of_log_time_order_and_without_indexes(tmp_path, indexed) -> None:
    # Without indexes rosbags reads the file, and only in log-time order.
    from mcap.writer import IndexType
    order = np.random.default_rng(2).permutation(50) if indexed else np.arange(50)
    path = write_mcap_library(tmp_path / 'shuffled.mcap', order,
                              index_types=IndexType.ALL if indexed else IndexType.NONE)
    states, _ = read_bag(path, '/joint_states', NAMES)
    np.testing.assert_array_equal(states.motor_angles, expected_angles())
    assert np.all(np.diff(states.log_times_ns) > 0)
    assert states.rejected == {'position_shorter_than_name': 1, 'non_finite_position': 1}
