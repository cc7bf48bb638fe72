"""Joint selection of the bag-reading CLIs: absent joints and the shared options."""

from __future__ import annotations

import argparse

import numpy as np
from rosbags.rosbag2 import Writer

from sihd_ros.bags.selection import read_joint_states
from sihd_ros.cli.options import add_joint_options, setting_overrides
from sihd_ros.estimator.settings import load_config
from sihd_ros.messages.cdr import joint_state_layout, joint_trajectory_layout
from sihd_ros.messages.names import GROUND_TRUTH
from sihd_ros.messages.typestore import TYPESTORE


def test_an_absent_joint_is_dropped_from_angles_and_velocities(tmp_path) -> None:
    stamps = 1_700_000_000_000_000_000 + np.arange(50, dtype=np.int64) * 10_000_000
    positions = np.c_[np.linspace(0, 1, 50), np.linspace(2, 3, 50)]
    velocities = np.c_[np.full(50, 10.0), np.full(50, 20.0)]
    rows = joint_state_layout(['a', 'c'], (2, 2, 0)).encode(stamps, positions, velocities)
    with Writer(tmp_path / 'bag', version=9) as writer:
        connection = writer.add_connection('/joint_states', 'sensor_msgs/msg/JointState',
                                           typestore=TYPESTORE)
        for stamp, row in zip(stamps.tolist(), rows):
            writer.write(connection, stamp, row.tobytes())
    config, _ = load_config(None, [('joint_names', ['a', 'b', 'c'])])
    selection = read_joint_states(tmp_path / 'bag', '/joint_states', config)
    states = selection.states
    assert states.joint_names == ('a', 'c') == selection.config.joint_names
    assert [w.code for w in selection.warnings] == ['joint_absent']
    np.testing.assert_array_equal(states.motor_angles, positions)
    np.testing.assert_array_equal(states.motor_velocities, velocities)


def test_a_malformed_ground_truth_message_is_counted_and_skipped(tmp_path) -> None:
    names = ['a', 'b']
    stamps = 1_700_000_000_000_000_000 + np.arange(40, dtype=np.int64) * 10_000_000
    positions = np.c_[np.linspace(0, 1, 40), np.linspace(2, 3, 40)]
    truth = (positions, positions + 10, positions + 20)
    rows = joint_state_layout(names).encode(stamps, positions)
    truth_rows = joint_trajectory_layout(names).encode(stamps, *truth)
    corrupt = b'\x00\x01\x00\x00' + b'\xff' * 12  # a CDR header, then a string too long
    with Writer(tmp_path / 'bag', version=9) as writer:
        states = writer.add_connection('/joint_states', 'sensor_msgs/msg/JointState',
                                       typestore=TYPESTORE)
        exact = writer.add_connection(GROUND_TRUTH, 'trajectory_msgs/msg/JointTrajectory',
                                      typestore=TYPESTORE)
        for k, stamp in enumerate(stamps.tolist()):
            writer.write(states, stamp, rows[k].tobytes())
            writer.write(exact, stamp, corrupt if k in (0, 7) else truth_rows[k].tobytes())
    config, _ = load_config(None, [('joint_names', names)])
    selection = read_joint_states(tmp_path / 'bag', '/joint_states', config,
                                  truth_topic=GROUND_TRUTH)
    kept = np.ones(40, bool)
    kept[[0, 7]] = False
    np.testing.assert_array_equal(selection.truth.stamps_ns, stamps[kept])
    np.testing.assert_array_equal(selection.truth.velocity, truth[1][kept])
    assert selection.states.rejected['malformed_ground_truth'] == 2
    warning, = selection.warnings
    assert warning.code == 'malformed_ground_truth'
    assert f'2 messages of {GROUND_TRUTH} do not decode' in warning.message


def test_skip_stale_can_be_turned_off_over_the_params_file(tmp_path) -> None:
    params = tmp_path / 'robot.yaml'
    params.write_text('sihd_node:\n  ros__parameters:\n    skip_stale: true\n')
    parser = argparse.ArgumentParser()
    add_joint_options(parser)
    for argv, want in (([], True), (['--no-skip-stale'], False), (['--skip-stale'], True)):
        config, _ = load_config(params, setting_overrides(parser.parse_args(argv)))
        assert config.skip_stale is want, argv
    config, _ = load_config(None, setting_overrides(parser.parse_args(['--skip-stale'])))
    assert config.skip_stale is True
