"""Node figures at 1 kHz with 8 joints: callback CPU, stamp-to-output latency, node CPU.

The node runs as its own process (the shipped YAML); this process publishes
JointState stamped with the wall clock and records the node's estimates.
Everything stays on loopback (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST).
"""

from __future__ import annotations

import os
from pathlib import Path
import signal
import subprocess
import sys
import time

import numpy as np

SECONDS = 20.0
ROOT = Path(__file__).resolve().parent.parent


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process so far."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def main() -> None:
    """Print the node benchmark figures."""
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    from sihd_ros.live import EstimateRecorder, spin_until

    node = subprocess.Popen([str(Path(sys.executable).parent / 'sihd_node'), '--ros-args',
                             '--params-file', str(ROOT / 'config' / 'craft.yaml')],
                            stderr=subprocess.DEVNULL)
    rclpy.init()
    recorder = EstimateRecorder(name='bench_recorder')
    diagnostics: list = []
    recorder.create_subscription(DiagnosticArray, '/diagnostics', diagnostics.append, 10)
    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                     reliability=ReliabilityPolicy.RELIABLE)
    publisher = recorder.create_publisher(JointState, '/joint_states', qos)
    executor = SingleThreadedExecutor()
    executor.add_node(recorder)
    try:
        assert spin_until(executor, lambda: publisher.get_subscription_count() > 0
                          and recorder.subscription.get_publisher_count() > 0, 30.0)
        names = [f'winch_{i}' for i in range(1, 9)]
        message = JointState(name=names)
        count = int(SECONDS * 1000)
        start = time.monotonic()
        cpu_start = cpu_seconds(node.pid)
        for k in range(count):
            # Take the node's estimates while waiting for the next sample time.
            target = start + k * 1e-3
            while (delay := target - time.monotonic()) > 0:
                if delay > 3e-4:
                    executor.spin_once(timeout_sec=0.0)
                else:
                    time.sleep(delay)
            now = time.time_ns()
            message.header.stamp.sec, message.header.stamp.nanosec = divmod(now, 10 ** 9)
            message.position = [800.0 + 0.001 * k + i for i in range(8)]
            publisher.publish(message)
        elapsed = time.monotonic() - start
        cpu = cpu_seconds(node.pid) - cpu_start
        spin_until(executor, lambda: len(recorder.messages) >= count, 5.0)
        seen = len(diagnostics)
        spin_until(executor, lambda: len(diagnostics) > seen, 3.0)
    finally:
        node.send_signal(signal.SIGINT)
        node.wait(timeout=20)
        recorder.destroy_node()
        rclpy.try_shutdown()
    latency = np.array([arrival * 1e9 - stamp for stamp, arrival, _, _ in
                        recorder.messages]) / 1e6
    values = {kv.key: kv.value for kv in diagnostics[-1].status[0].values}
    print(f'node at 1 kHz, 8 joints, {SECONDS:g} s: {len(recorder.messages)} of {count} '
          f'estimates received')
    print(f'callback CPU (node diagnostics, last 2000 callbacks): median '
          f'{float(values["callback_cpu_median_us"]):.0f} us (target <= 150), p99 '
          f'{float(values["callback_cpu_p99_us"]):.0f} us (target <= 500)')
    print(f'stamp -> output received latency: p50 {np.percentile(latency, 50):.2f} ms '
          f'(target <= 1), p99 {np.percentile(latency, 99):.2f} ms (target <= 3)')
    print(f'node CPU: {100 * cpu / elapsed:.0f} % of one core (target <= 35)')
