"""Replay figures: wall time against a bare rosbags loop, a one-hour bag, CLI start-up.

Targets (issue #11), each a ratio or a figure of this run on this machine:
a 10-minute 8-joint 1 kHz bag replayed (whole ``sihd_replay --no-plots``
process, output bag included) in at most 0.5x a bare rosbags read+deserialize
loop over the same bag; one hour in at most 25 s with at most 1 GB peak RSS;
the time per message of the hour within 10 % of the ten minutes'; every
``--help`` in at most 0.3 s. The machine is shared: the 10-minute pair runs
several times and the range is printed. ``taskset -c 0`` gives the one-core figure.
"""

from __future__ import annotations

import os
from pathlib import Path
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np
from rosbags.highlevel import AnyReader

from sihd_ros.bags.writer import bag_writer, write_interleaved
from sihd_ros.messages.cdr import joint_state_layout
from sihd_ros.messages.typestore import TYPESTORE

NAMES = tuple(f'winch_{i}' for i in range(1, 9))
BIN = Path(sys.executable).parent
REPEATS = 3
CLIS = ('sihd_replay', 'sihd_sim', 'sihd_play', 'sihd_node', 'sihd_tune')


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


def measure(command: list[str], timeout: float = 600.0) -> tuple[float, float, float]:
    """Wall seconds, CPU seconds and peak RSS (MB) of one whole process."""
    start = time.perf_counter()
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        _, status, usage = os.wait4(process.pid, 0)
    finally:
        process.returncode = 0  # reaped by wait4
    wall = time.perf_counter() - start
    if os.waitstatus_to_exitcode(status) != 0:
        raise RuntimeError(f'{command[0]} failed: {process.stderr.read().decode()[-500:]}')
    return wall, usage.ru_utime + usage.ru_stime, usage.ru_maxrss / 1024


def replay_command(bag: Path, out: Path, one_core: bool = False) -> list[str]:
    """``sihd_replay BAG --no-plots --out OUT --force`` (pinned to CPU 0 if asked)."""
    command = [str(BIN / 'sihd_replay'), str(bag), '--no-plots', '--out', str(out), '--force']
    return ['taskset', '-c', '0'] + command if one_core else command


def help_time(name: str, repeat: int = 3) -> str:
    """Best wall time of ``NAME --help`` as a whole process, or why there is none."""
    if not (BIN / name).exists():
        return f'{name}: not installed'
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        try:
            subprocess.run([str(BIN / name), '--help'], stdout=subprocess.DEVNULL,
                           stderr=subprocess.DEVNULL, timeout=10, check=False)
        except subprocess.TimeoutExpired:
            return f'{name} --help: did not exit within 10 s (no --help handling)'
        times.append(time.perf_counter() - start)
    return f'{name} --help {min(times):.2f} s'


def main() -> None:
    """Print the replay benchmark figures."""
    print('start-up (best of 3, target <= 0.3 s each): '
          + '; '.join(help_time(name) for name in CLIS), flush=True)
    with tempfile.TemporaryDirectory() as scratch:
        root = Path(scratch)
        ten = root / 'ten_minutes'
        write_bag(ten, 600)
        measure(replay_command(ten, root / 'warm'))  # numba cache, page cache
        ratios, walls, cpus = [], [], []
        for _ in range(REPEATS):
            bare = bare_loop(ten)
            wall, cpu, peak_ten = measure(replay_command(ten, root / 'ten_out'))
            ratios.append(wall / bare)
            walls.append(wall)
            cpus.append(cpu)
            print(f'10-min bag (600 k messages in, 2.4 M out): sihd_replay --no-plots '
                  f'{wall:.2f} s wall, {cpu:.2f} s CPU; bare rosbags read+deserialize '
                  f'{bare:.2f} s: ratio {wall / bare:.2f} (target <= 0.5); peak RSS '
                  f'{peak_ten:.0f} MB', flush=True)
        print(f'10-min ratio over {REPEATS} runs: {min(ratios):.2f}-{max(ratios):.2f}')
        if shutil.which('taskset'):
            one, one_cpu, _ = measure(replay_command(ten, root / 'ten_out', one_core=True))
            print(f'10-min bag on one core (taskset -c 0): {one:.2f} s wall, {one_cpu:.2f} s '
                  f'CPU', flush=True)
        hour = root / 'one_hour'
        write_bag(hour, 3600)
        shutil.rmtree(root / 'ten_out', ignore_errors=True)
        wall, cpu, peak = measure(replay_command(hour, root / 'hour_out'))
        per_ten = min(walls) / 600_000
        per_hour = wall / 3_600_000
        print(f'1-hour bag (3.6 M messages): sihd_replay --no-plots {wall:.1f} s wall '
              f'(target <= 25), {cpu:.1f} s CPU, peak RSS {peak:.0f} MB (target <= 1000); '
              f'per message {per_hour * 1e6:.2f} us against {per_ten * 1e6:.2f} us for '
              f'10 min: ratio {per_hour / per_ten:.2f} (target <= 1.10); CPU per message '
              f'ratio {cpu / 3_600_000 / (min(cpus) / 600_000):.2f}')
