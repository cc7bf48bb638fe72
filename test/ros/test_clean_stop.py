"""Ctrl-C as ``ros2 launch`` delivers it: SIGINT twice, at 1 kHz and more, and while starting.

Under ``ros2 launch`` a terminal's Ctrl-C reaches the node twice (the whole
process group, then launch's own). Each stop must end with exit code 0 and
no traceback, wherever the signals land: inside a callback the events
executor dispatches, while numba loads the kernels, during the shutdown.
"""

from __future__ import annotations

from pathlib import Path
import signal
import subprocess
import sys
import time

import pytest
from sihd_ros.ros.live import spin_until

pytestmark = [pytest.mark.ros, pytest.mark.slow]
ROOT = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent
#: What a stop must not print.
CRASHES = ('Traceback', 'KeyboardInterrupt', 'terminate called', 'Fatal Python error')


def start_node(*parameters: str) -> subprocess.Popen:
    """Start the repository's ``sihd_node`` script (the one colcon and pip install)."""
    command = [sys.executable, str(ROOT / 'scripts' / 'sihd_node'), '--ros-args',
               '--params-file', str(ROOT / 'config' / 'craft.yaml')]
    for parameter in parameters:
        command += ['-p', parameter]
    return subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def signal_twice(process: subprocess.Popen, gap: float,
                 signals=(signal.SIGINT, signal.SIGINT)) -> tuple[int, str]:
    """Send the signals ``gap`` s apart; return (exit code, stderr)."""
    first, second = signals
    process.send_signal(first)
    time.sleep(gap)
    if process.poll() is None:
        process.send_signal(second)
    _, err = process.communicate(timeout=60)
    return process.returncode, err


def handles_stop_signals(pid: int) -> bool:
    """Whether the process catches SIGTERM: Python does not, sihd_node's handler does."""
    status = Path(f'/proc/{pid}/status').read_text()
    caught = int(next(line for line in status.splitlines()
                      if line.startswith('SigCgt:')).split()[1], 16)
    return bool(caught >> (signal.SIGTERM - 1) & 1)


@pytest.mark.parametrize('gap', [0.0, 0.002, 0.05])
def test_two_sigints_while_dispatching_as_fast_as_possible_exit_cleanly(recorder, gap):
    recorder_node, executor = recorder
    node = start_node('qos_reliability:=reliable')
    player = subprocess.Popen([str(BIN / 'sihd_play'), str(ROOT / 'bags' / 'craft_sim'),
                               '--rate', 'max', '--loop'], stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL)
    try:
        # Estimates flowing: the node's callback runs for nearly every instant.
        assert spin_until(executor, lambda: len(recorder_node.messages) >= 3000, 120.0), \
            f'{len(recorder_node.messages)} estimates'
        code, err = signal_twice(node, gap)
    finally:
        for process in (player, node):
            if process.poll() is None:
                process.kill()
            process.wait(timeout=30)
    assert code == 0, err
    assert not [c for c in CRASHES if c in err], err
    assert 'SIGINT: shutting down' in err


@pytest.mark.skipif(not Path('/proc/self/status').exists(), reason='needs /proc (Linux)')
@pytest.mark.parametrize('delay, signals', [
    (0.0, (signal.SIGINT, signal.SIGINT)),
    (0.3, (signal.SIGINT, signal.SIGINT)),
    (1.5, (signal.SIGINT, signal.SIGINT)),
    (0.5, (signal.SIGINT, signal.SIGTERM)),  # launch's SIGTERM after its SIGINT
])
def test_two_signals_while_starting_exit_cleanly(delay, signals):
    """From the moment the handler is in place: importing rclpy and numba, loading kernels."""
    node = start_node()
    try:
        assert spin_until_true(lambda: handles_stop_signals(node.pid), 30.0)
        time.sleep(delay)
        code, err = signal_twice(node, 0.002, signals)
    finally:
        if node.poll() is None:
            node.kill()
        node.wait(timeout=30)
    assert code == 0, err
    assert not [c for c in CRASHES if c in err], err
    assert 'stopped during start-up' in err or 'shutting down' in err, err


def spin_until_true(condition, timeout: float) -> bool:
    """Poll ``condition`` every 5 ms for ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.005)
    return True


def test_signals_during_the_shutdown_are_ignored(recorder):
    """A third and fourth signal while the node shuts down change nothing."""
    recorder_node, executor = recorder
    node = start_node()
    try:
        assert spin_until(executor, lambda: recorder_node.count_publishers(
            '/sihd_node/joint_estimates') > 0, 60.0)
        for number in (signal.SIGINT, signal.SIGTERM, signal.SIGINT, signal.SIGTERM):
            node.send_signal(number)
            time.sleep(0.02)
            if node.poll() is not None:
                break
        _, err = node.communicate(timeout=60)
    finally:
        if node.poll() is None:
            node.kill()
        node.wait(timeout=30)
    assert node.returncode == 0, err
    assert not [c for c in CRASHES if c in err], err
