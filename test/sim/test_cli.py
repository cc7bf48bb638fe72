"""sihd_sim command: bags readable by rosbags and mcap, reproducible, clean errors."""

from __future__ import annotations

from pathlib import Path
import subprocess
import sys

from mcap.reader import make_reader
import pytest
from rosbags.highlevel import AnyReader

from sihd_ros.messages.typestore import TYPESTORE
from sihd_ros.sim.cli import main


def messages(bag: Path) -> dict[str, list[tuple[int, bytes]]]:
    """Every message of a bag by topic, as (log time, raw bytes)."""
    out: dict[str, list] = {}
    with AnyReader([bag], default_typestore=TYPESTORE) as reader:
        for connection, log_time, raw in reader.messages():
            out.setdefault(connection.topic, []).append((log_time, bytes(raw)))
    return out


def test_bag_reads_with_rosbags_and_mcap(tmp_path) -> None:
    bag = tmp_path / 'static'
    assert main(['--scenario', 'static', '--seed', '4', '--out', str(bag)]) == 0
    metadata = (bag / 'metadata.yaml').read_text()
    assert 'version: 9' in metadata and 'storage_identifier: mcap' in metadata
    with AnyReader([bag], default_typestore=TYPESTORE) as reader:
        topics = {c.topic: c.msgtype for c in reader.connections}
        assert topics == {'/joint_states': 'sensor_msgs/msg/JointState',
                          '/craft/ground_truth': 'trajectory_msgs/msg/JointTrajectory',
                          '/craft/platform_pose': 'geometry_msgs/msg/PoseStamped'}
        connection = next(c for c in reader.connections if c.topic == '/joint_states')
        _, log_time, raw = next(reader.messages(connections=[connection]))
        state = reader.deserialize(raw, connection.msgtype)
    assert state.name == [f'winch_{i}' for i in range(1, 9)]
    assert state.header.stamp.sec * 10 ** 9 + state.header.stamp.nanosec == log_time
    with open(bag / 'static.mcap', 'rb') as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        assert {c.topic for c in summary.channels.values()} == set(topics)
        assert all(c.compression == 'zstd' for c in summary.chunk_indexes)
        counts = summary.statistics.channel_message_counts
        by_topic = {summary.channels[i].topic: n for i, n in counts.items()}
    assert by_topic['/joint_states'] == 30001


def test_same_seed_same_bag_and_other_seed_differs(tmp_path) -> None:
    """Byte for byte: the three bags are made in this run, on this CPU."""
    for name, seed in (('a', 9), ('b', 9), ('c', 10)):
        assert main(['--scenario', 'reversals', '--seed', str(seed), '--out',
                     str(tmp_path / name)]) == 0
    assert messages(tmp_path / 'a') == messages(tmp_path / 'b')
    assert messages(tmp_path / 'a')['/joint_states'] != messages(tmp_path / 'c')[
        '/joint_states']


@pytest.mark.parametrize('arguments, message', [
    (['--noise-std', '-1'], 'noise_std = -1.0 is outside'),
    (['--drop-rate', '2'], 'drop_rate = 2.0'),
    (['--truth-rate', '0'], '--truth-rate = 0.0 must be > 0'),
])
def test_bad_arguments_give_a_clear_error_and_no_output(tmp_path, capsys, arguments,
                                                        message) -> None:
    out = tmp_path / 'bad'
    assert main(['--out', str(out)] + arguments) == 2
    assert message in capsys.readouterr().err
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_existing_output_is_refused_unless_forced(tmp_path, capsys) -> None:
    out = tmp_path / 'bag'
    out.mkdir()
    (out / 'keep').write_text('x')
    assert main(['--scenario', 'static', '--out', str(out)]) == 2
    assert 'exists' in capsys.readouterr().err and (out / 'keep').exists()
    assert main(['--scenario', 'static', '--out', str(out), '--force']) == 0
    assert not (out / 'keep').exists() and (out / 'metadata.yaml').exists()


def test_unknown_scenario_is_an_argparse_error(tmp_path) -> None:
    result = subprocess.run([sys.executable, '-m', 'sihd_ros.sim.cli', '--scenario', 'moon',
                             '--out', str(tmp_path / 'x')], capture_output=True, text=True)
    assert result.returncode == 2 and 'invalid choice' in result.stderr
