"""Fixtures of the ROS tests: a private rclpy context, and a recorder spinning in it."""

from __future__ import annotations

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from sihd_ros.ros.live import EstimateRecorder


@pytest.fixture()
def context():
    """Provide a private rclpy context."""
    context = rclpy.Context()
    rclpy.init(context=context)
    yield context
    rclpy.shutdown(context=context)


@pytest.fixture()
def recorder(context):
    """Provide an estimate recorder node and the executor that spins it."""
    node = EstimateRecorder(name='test_recorder', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    yield node, executor
    executor.shutdown()
    node.destroy_node()
