"""The stop-signal handling of sihd_node, without ROS: each phase in a child process."""

from __future__ import annotations

import subprocess
import sys

import pytest

SCRIPT = """
import os, signal, sys, time
from sihd_ros.ros.stop_signals import Interrupted, StopSignals
stop = StopSignals().install()
phase = sys.argv[1]
try:
    if phase == 'spinning':
        stop.spinning()
    for number in (signal.SIGINT, signal.SIGINT, signal.SIGTERM):
        os.kill(os.getpid(), number)
        time.sleep(0.01)  # the handler runs in the main thread, between bytecodes
    print('went on;', stop.name)
except Interrupted as interrupted:
    print('interrupted:', interrupted)
    os.kill(os.getpid(), signal.SIGINT)  # while unwinding: recorded only
finally:
    stop.exiting()
os.kill(os.getpid(), signal.SIGINT)  # after exiting(): ignored, through the interpreter's end
os.kill(os.getpid(), signal.SIGTERM)
print('exit 0')
"""


@pytest.mark.parametrize('phase, said', [('starting', 'interrupted: SIGINT'),
                                         ('spinning', 'went on; SIGINT')])
def test_stop_signals_raise_only_before_spinning_and_never_kill(phase, said):
    result = subprocess.run([sys.executable, '-c', SCRIPT, phase], capture_output=True,
                            text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    assert result.stdout.splitlines() == [said, 'exit 0']
    assert 'Traceback' not in result.stderr and 'KeyboardInterrupt' not in result.stderr


def test_without_it_a_late_sigint_kills_the_process():
    """The check above can fail: Python's own handler raises, the default action kills."""
    late = ('import os, signal\nsignal.signal(signal.SIGINT, signal.default_int_handler)\n'
            'os.kill(os.getpid(), signal.SIGINT)\n')
    result = subprocess.run([sys.executable, '-c', late], capture_output=True, text=True,
                            timeout=60)
    assert result.returncode != 0 and 'KeyboardInterrupt' in result.stderr


SWALLOWED = """
import ctypes, os, signal, time
from sihd_ros.ros.stop_signals import Interrupted, StopSignals
stop = StopSignals().install()


def inside_a_c_callback():  # as llvmlite's object cache calls back while numba loads
    os.kill(os.getpid(), signal.SIGINT)
    time.sleep(0.01)


print('failure before:', stop.interrupted_failure(RuntimeError()))
try:
    ctypes.CFUNCTYPE(None)(inside_a_c_callback)()
    print('swallowed; received', stop.name, stop.interrupted_failure(RuntimeError()))
    os.kill(os.getpid(), signal.SIGTERM)  # launch's next signal
    time.sleep(0.01)
    print('not reached')
except Interrupted as interrupted:
    print('interrupted:', interrupted)
finally:
    stop.exiting()
"""


def test_a_signal_swallowed_in_a_c_callback_is_not_printed_and_the_next_one_raises():
    result = subprocess.run([sys.executable, '-c', SWALLOWED], capture_output=True, text=True,
                            timeout=60)
    assert result.returncode == 0, result.stderr
    assert result.stdout.splitlines() == [
        'failure before: False', 'swallowed; received SIGINT True', 'interrupted: SIGINT']
    assert result.stderr == ''  # no "Exception ignored on calling ctypes callback function"
