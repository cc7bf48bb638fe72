"""Damaged MCAP recordings: everything complete up to the damage is read, and said so."""

from __future__ import annotations

from pathlib import Path

from mcap.reader import make_reader
import numpy as np
import pytest

from sihd_ros.bags.reader import BagError, read_bag
from sihd_ros.bags.selection import read_joint_states
from sihd_ros.estimator.settings import EstimatorConfig

NAMES = ['shoulder', 'elbow', 'wrist']
N = 30_000  # four 1 MiB chunks


@pytest.fixture(scope='module')
def sound_bag(tmp_path_factory, states_bag) -> tuple[Path, np.ndarray, np.ndarray, list]:
    """Write a zstd-chunked rosbag2 MCAP; return it, its stamps, positions and chunks."""
    stamps = 1_700_000_000_001_000_000 + np.arange(N, dtype=np.int64) * 2_500_000
    positions = np.sin(np.arange(N)[:, None] * 1e-3 + np.arange(3))
    path = states_bag(tmp_path_factory.mktemp('sound') / 'bag', NAMES, stamps, positions,
                      zstd=True)
    with open(next(path.glob('*.mcap')), 'rb') as stream:
        chunks = make_reader(stream).get_summary().chunk_indexes
    assert len(chunks) >= 3
    return path, stamps, positions, chunks


def damaged_copy(sound: Path, tmp_path: Path, edit, metadata: bool = True) -> Path:
    """Copy ``sound`` with its MCAP bytes passed through ``edit``."""
    copy = tmp_path / 'damaged'
    copy.mkdir(parents=True)
    for item in sound.iterdir():
        if item.suffix == '.mcap':
            (copy / item.name).write_bytes(edit(bytearray(item.read_bytes())))
        elif metadata:
            (copy / item.name).write_bytes(item.read_bytes())
    return copy


def in_chunk(stamps: np.ndarray, chunk) -> np.ndarray:
    return (stamps >= chunk.message_start_time) & (stamps <= chunk.message_end_time)


@pytest.mark.parametrize('metadata', [True, False])
def test_a_killed_recorder_leaves_every_complete_chunk_readable(sound_bag, tmp_path,
                                                                metadata) -> None:
    path, stamps, positions, chunks = sound_bag
    cut = chunks[2].chunk_start_offset + chunks[2].chunk_length // 2
    damaged = damaged_copy(path, tmp_path, lambda data: data[:cut], metadata)
    states, _ = read_bag(damaged, '/joint_states', NAMES)
    complete = in_chunk(stamps, chunks[0]) | in_chunk(stamps, chunks[1])
    np.testing.assert_array_equal(states.stamps_ns, stamps[complete])
    np.testing.assert_array_equal(states.motor_angles, positions[complete])
    summary = states.recovered.summary('/joint_states')
    assert f'recovered {complete.sum()} messages of /joint_states' in summary
    assert f'ends at byte {cut} inside a record that starts at byte ' \
        f'{chunks[2].chunk_start_offset}' in summary
    seconds = (stamps[complete][-1] - stamps[0]) * 1e-9
    assert f'up to {seconds:.6g} s after its first' in summary


# Cuts inside the chunk record's own fields: opcode/length, start/end times, sizes, CRC.
@pytest.mark.parametrize('into', [1, 5, 9, 13, 21, 30, 37, 45])
def test_a_cut_inside_a_record_header_is_said_to_be_a_cut(sound_bag, tmp_path, into) -> None:
    path, stamps, _, chunks = sound_bag
    cut = chunks[2].chunk_start_offset + into
    damaged = damaged_copy(path, tmp_path, lambda data: data[:cut])
    states, _ = read_bag(damaged, '/joint_states', NAMES)
    complete = in_chunk(stamps, chunks[0]) | in_chunk(stamps, chunks[1])
    np.testing.assert_array_equal(states.stamps_ns, stamps[complete])
    assert f'ends at byte {cut} inside a record that starts at byte ' \
        f'{chunks[2].chunk_start_offset}' in states.recovered.summary('/joint_states')


def test_a_corrupt_chunk_in_the_middle_is_skipped(sound_bag, tmp_path) -> None:
    path, stamps, positions, chunks = sound_bag
    start = chunks[1].chunk_start_offset

    def corrupt(data: bytearray) -> bytearray:
        data[start + 53:start + 57] = b'\0\0\0\0'  # the zstd frame magic of its records
        return data

    selection = read_joint_states(damaged_copy(path, tmp_path, corrupt), '/joint_states',
                                  EstimatorConfig.from_values({'joint_names': NAMES}))
    kept = ~in_chunk(stamps, chunks[1])
    np.testing.assert_array_equal(selection.states.stamps_ns, stamps[kept])
    (warning,) = selection.warnings
    assert warning.code == 'truncated_bag'
    assert f'recovered {kept.sum()} messages' in warning.message
    assert f'1 unreadable chunk(s) skipped: damaged.mcap: chunk at byte {start}' in (
        warning.message.replace(next(path.glob('*.mcap')).name, 'damaged.mcap'))


def test_unreadable_and_empty_recordings_still_fail_naming_the_file(sound_bag,
                                                                    tmp_path) -> None:
    path, *_ = sound_bag
    header_only = damaged_copy(path, tmp_path, lambda data: data[:30])
    with pytest.raises(BagError, match='damaged.*no complete message'):
        read_bag(header_only, '/joint_states', NAMES)
    with pytest.raises(BagError, match=r'no topic /nope in what could be read'):
        read_bag(damaged_copy(path, tmp_path / 'x', lambda data: data[:-200]), '/nope',
                 NAMES)


def test_the_recovered_span_is_from_the_earliest_to_the_latest_log_time(tmp_path) -> None:
    """Messages out of log-time order in the file: the span is max - min, not last - first."""
    from mcap.writer import Writer
    from sihd_ros.bags.recovery import Recovery
    path = tmp_path / 'unordered.mcap'
    with open(path, 'wb') as stream:
        writer = Writer(stream, chunk_size=64)
        writer.start(profile='ros2', library='test')
        schema = writer.register_schema('std_msgs/msg/Empty', 'ros2msg', b'')
        channel = writer.register_channel('/t', 'cdr', schema)
        for seconds in (5, 1, 9, 3):
            writer.add_message(channel, seconds * 10 ** 9, b'\x00\x01\x00\x00', 0)
        writer.finish()
    recovery = Recovery((path,))
    times = np.concatenate([t for _, _, t in recovery.blocks(['/t'])])
    assert sorted(times.tolist()) == [1e9, 3e9, 5e9, 9e9]
    assert recovery.spans['/t'] == [1 * 10 ** 9, 9 * 10 ** 9]
    assert 'up to 8 s after its first' in recovery.summary('/t')
