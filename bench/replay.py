"""Replay figures: wall time against a bare rosbags loop, peak memory of a long bag.

Targets (issue #5): a 10-minute 8-joint 1 kHz bag replayed with --no-plots in at
most 2x the time of a bare rosbags read+deserialize loop over the same bag, both
measured here in the same run; peak memory under 1.5 GB for a one-hour bag.
"""

from __future__ import annotations

from pathlib import Path
import resource
import subprocess
import sys
import tempfile
import time

import numpy as np
from rosbags.highlevel import AnyReader

from sihd_ros.bags.codec import joint_state_layout
from sihd_ros.bags.writer import bag_writer, TYPESTORE, write_interleaved

NAMES = tuple(f'winch_{i}' for i in range(1, 9))


def write_bag(path: Path, seconds: int) -> int:
    """Write ``seconds`` of 8-joint 1 kHz JointState, a minute at a time."""
    rng = np.random.default_rng(0)
    layout = joint_state_layout(NAMES)
    with bag_writer(path) as writer:
        connection = writer.add_connection('/joint_states', 'sensor_msgs/msg/JointState',
                                           typestore=TYPESTORE)
        for minute in range(0, seconds, 60):
            k = np.arange(minute * 1000, min(seconds, minute + 60) * 1000)
            stamps = 1_733_000_000 * 10 ** 9 + k * 10 ** 6
            t = k[:, None] * 1e-3
            angles = 8 * (100 + 20 * np.sin(0.3 * t + np.arange(8)) +
                          3e-4 * rng.standard_normal((k.size, 8)))
            write_interleaved(writer, [(connection, stamps, layout.encode(stamps, angles))])
    return seconds * 1000


def bare_loop(path: Path) -> float:
    """Seconds for a plain rosbags read + deserialize of every message."""
    start = time.perf_counter()
    with AnyReader([path], default_typestore=TYPESTORE) as reader:
        for connection, _, raw in reader.messages():
            reader.deserialize(raw, connection.msgtype)
    return time.perf_counter() - start


def replay_process(path: Path, out: Path) -> tuple[float, float]:
    """Wall seconds and peak RSS (MB) of a whole ``sihd_replay --no-plots`` process."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    start = time.perf_counter()
    subprocess.run([str(Path(sys.executable).parent / 'sihd_replay'), str(path), '--no-plots',
                    '--out', str(out)], check=True, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - start
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    return wall, max(peak, before) / 1024


def main() -> None:
    """Print the replay benchmark figures."""
    with tempfile.TemporaryDirectory() as scratch:
        root = Path(scratch)
        ten = root / 'ten_minutes'
        write_bag(ten, 600)
        replay_process(ten, root / 'warm')  # numba cache, page cache
        bare = bare_loop(ten)
        wall, peak_ten = replay_process(ten, root / 'ten_out')
        print(f'10-min bag (600 k messages): sihd_replay --no-plots {wall:.1f} s (whole '
              f'process, output bag included), bare rosbags read+deserialize {bare:.1f} s: '
              f'ratio {wall / bare:.2f} (target <= 2); peak RSS {peak_ten:.0f} MB')
        hour = root / 'one_hour'
        write_bag(hour, 3600)
        wall, peak = replay_process(hour, root / 'hour_out')
        print(f'1-hour bag (3.6 M messages): sihd_replay --no-plots {wall:.1f} s, '
              f'peak RSS {peak:.0f} MB (target < 1500)')
