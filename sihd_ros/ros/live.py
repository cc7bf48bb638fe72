"""Helpers to watch the node from rclpy: an estimate recorder and match waits.

Used by the demo, the tests and the benchmarks (ros2cli is not on PyPI).
"""

from __future__ import annotations

import time
from typing import Any, Callable

import numpy as np
from rclpy.executors import Executor
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sihd_ros.messages.names import NODE_ESTIMATES
from trajectory_msgs.msg import JointTrajectory


class EstimateRecorder(Node):
    """Records ``JointTrajectory`` estimates with their arrival time."""

    def __init__(self, topic: str = NODE_ESTIMATES,
                 name: str = 'sihd_recorder', depth: int = 1000, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                         reliability=ReliabilityPolicy.RELIABLE)
        self.messages: list[tuple[int, float, list[str], np.ndarray]] = []
        self.subscription = self.create_subscription(JointTrajectory, topic, self._on_message,
                                                     qos)

    def _on_message(self, message: JointTrajectory) -> None:
        stamp = message.header.stamp.sec * 1_000_000_000 + message.header.stamp.nanosec
        point = message.points[0]
        values = np.array([point.positions, point.velocities, point.accelerations])
        self.messages.append((stamp, time.time(), list(message.joint_names), values))


def spin_until(executor: Executor, condition: Callable[[], bool], timeout: float) -> bool:
    """Spin ``executor`` until ``condition()`` holds or ``timeout`` s pass."""
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            return False
        executor.spin_once(timeout_sec=0.05)
    return True
