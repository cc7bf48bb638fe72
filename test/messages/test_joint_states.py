"""The JointState decoder's velocity field, on its fast (layout) and slow (rosbags) paths."""

from __future__ import annotations

import numpy as np
import pytest

from sihd_ros.messages.cdr import RawMessages
from sihd_ros.messages.joint_states import JointStateDecoder
from sihd_ros.messages.typestore import TYPESTORE

NAMES = ['a', 'b', 'c']


def message(names, position, velocity, stamp_ns: int) -> bytes:
    """Serialise one JointState with rosbags."""
    types = TYPESTORE.types
    header = types['std_msgs/msg/Header'](
        stamp=types['builtin_interfaces/msg/Time'](sec=stamp_ns // 10 ** 9,
                                                   nanosec=stamp_ns % 10 ** 9), frame_id='')
    state = types['sensor_msgs/msg/JointState'](
        header=header, name=names, position=np.array(position, dtype=float),
        velocity=np.array(velocity, dtype=float), effort=np.zeros(0))
    return bytes(TYPESTORE.serialize_cdr(state, 'sensor_msgs/msg/JointState'))


@pytest.mark.parametrize('learn', [True, False])
def test_velocities_in_configured_order(learn: bool) -> None:
    raws = [message(['c', 'a', 'b'], [3.0, 1.0, 2.0], [30.0, 10.0, 20.0], 10 ** 9 + k)
            for k in range(4)]
    raws.append(message(['a', 'b'], [1.0, 2.0], [], 10 ** 9 + 9))  # no velocity field
    decoder = JointStateDecoder(NAMES, TYPESTORE.deserialize_cdr, learn_layouts=learn)
    stamps, _, angles, velocities = decoder.decode_block(RawMessages.join(raws), np.arange(5))
    np.testing.assert_array_equal(angles[0], [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(velocities[:4], np.tile([10.0, 20.0, 30.0], (4, 1)))
    assert np.isnan(velocities[4]).all() and angles[4, 1] == 2.0
    assert stamps[-1] == 10 ** 9 + 9
