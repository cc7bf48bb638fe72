"""Batch CDR layouts against rosbags' own serialiser."""

from __future__ import annotations

import numpy as np
import pytest

from sihd_ros.messages.cdr import joint_state_layout, joint_trajectory_layout
from sihd_ros.messages.typestore import TYPESTORE

T = TYPESTORE.types


def header(stamp: int, frame: str):
    return T['std_msgs/msg/Header'](stamp=T['builtin_interfaces/msg/Time'](
        sec=stamp // 10 ** 9, nanosec=stamp % 10 ** 9), frame_id=frame)


@pytest.mark.parametrize('names, lengths, frame', [
    ([f'winch_{i}' for i in range(1, 9)], None, ''),
    (['a', 'bb', 'ccc'], (3, 3, 0), 'base'),
    (['j'], (1, 1, 1), 'odd_len'),
    (['left', 'right'], (2, 0, 2), 'xy'),
])
def test_joint_state_layout_matches_rosbags(names, lengths, frame) -> None:
    rng = np.random.default_rng(len(names))
    layout = joint_state_layout(names, lengths, frame)
    counts = lengths or (len(names), 0, 0)
    stamps = np.array([1_733_000_000_123_456_789, 42, 2 ** 40])
    arrays = [rng.normal(size=(3, n)) for n in counts]
    encoded = layout.encode(stamps, *[a for a, n in zip(arrays, counts) if n])
    for k, stamp in enumerate(stamps):
        message = T['sensor_msgs/msg/JointState'](
            header=header(int(stamp), frame), name=names, position=arrays[0][k],
            velocity=arrays[1][k], effort=arrays[2][k])
        assert bytes(encoded[k]) == bytes(TYPESTORE.serialize_cdr(
            message, 'sensor_msgs/msg/JointState'))
    decoded_stamps, decoded = layout.decode(encoded)
    np.testing.assert_array_equal(decoded_stamps, stamps)
    np.testing.assert_array_equal(decoded[0], arrays[0])


def test_joint_trajectory_layout_matches_rosbags() -> None:
    names = ['winch_1', 'w2', 'third']
    rng = np.random.default_rng(1)
    values = rng.normal(size=(3, 2, 3))
    stamps = np.array([5, 1_733_000_000_999_999_999])
    encoded = joint_trajectory_layout(names, 'f').encode(stamps, *values)
    for k in range(2):
        point = T['trajectory_msgs/msg/JointTrajectoryPoint'](
            positions=values[0, k], velocities=values[1, k], accelerations=values[2, k],
            effort=np.zeros(0), time_from_start=T['builtin_interfaces/msg/Duration'](
                sec=0, nanosec=0))
        message = T['trajectory_msgs/msg/JointTrajectory'](
            header=header(int(stamps[k]), 'f'), joint_names=names, points=[point])
        assert bytes(encoded[k]) == bytes(TYPESTORE.serialize_cdr(
            message, 'trajectory_msgs/msg/JointTrajectory'))
