"""``sihd_play``: publish a bag's JointState over ROS at its recorded pace.

A small stand-in for ``ros2 bag play`` (not on PyPI) for users without
rosbag2: the recorded CDR bytes are published as they are, no re-encoding.
"""

from __future__ import annotations

import argparse
from pathlib import Path
import sys
import time
from typing import Optional, Sequence

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from sihd_ros.bags.reader import BagError, JOINT_STATE, open_bag, topic_connections


def wait_for_subscribers(node: Node, publisher, count: int, timeout: float) -> bool:
    """Spin until ``count`` subscribers match the publisher, or ``timeout`` s pass."""
    deadline = time.monotonic() + timeout
    while publisher.get_subscription_count() < count:
        if time.monotonic() > deadline:
            return False
        rclpy.spin_once(node, timeout_sec=0.05)
    return True


def play(node: Node, bag: Path, topic: str, out_topic: str, rate: float,
         duration: Optional[float], subscribers: int, timeout: float,
         reliable: bool = True) -> int:
    """Publish the JointState messages of ``bag``; returns how many were sent."""
    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                     reliability=ReliabilityPolicy.RELIABLE if reliable
                     else ReliabilityPolicy.BEST_EFFORT)
    publisher = node.create_publisher(JointState, out_topic, qos)
    if subscribers and not wait_for_subscribers(node, publisher, subscribers, timeout):
        raise TimeoutError(f'no subscriber on {publisher.topic_name} after {timeout:g} s')
    reader = open_bag(bag)
    sent = 0
    try:
        connections = topic_connections(reader, bag, topic, JOINT_STATE)
        first = None
        started = time.monotonic()
        for _, log_time, raw in reader.messages(connections=connections):
            first = log_time if first is None else first
            offset = (log_time - first) * 1e-9
            if duration is not None and offset > duration:
                break
            target = started + offset / rate
            while (delay := target - time.monotonic()) > 0:
                time.sleep(min(delay, 0.0005) if delay < 0.002 else delay - 0.001)
            publisher.publish(raw)
            sent += 1
    finally:
        reader.close()
    return sent


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Run ``sihd_play``; returns the exit code."""
    parser = argparse.ArgumentParser(prog='sihd_play', description=__doc__.splitlines()[0])
    parser.add_argument('bag', type=Path)
    parser.add_argument('--topic', default='/joint_states', help='JointState topic in the bag')
    parser.add_argument('--to', default='/joint_states', help='topic to publish on')
    parser.add_argument('--rate', type=float, default=1.0, help='speed factor')
    parser.add_argument('--duration', type=float, default=None,
                        help='stop after this many seconds of the bag')
    parser.add_argument('--wait-subscribers', type=int, default=1,
                        help='wait for this many subscribers before playing (0: none)')
    parser.add_argument('--timeout', type=float, default=30.0,
                        help='seconds to wait for the subscribers')
    parser.add_argument('--best-effort', action='store_true', help='best-effort QoS')
    args, ros_args = parser.parse_known_args(argv)
    if not args.rate > 0:
        parser.error(f'--rate {args.rate} must be > 0')
    rclpy.init(args=ros_args)
    node = Node('sihd_play')
    code = 0
    try:
        sent = play(node, args.bag, args.topic, args.to, args.rate, args.duration,
                    args.wait_subscribers, args.timeout, not args.best_effort)
        print(f'sihd_play: published {sent} messages from {args.bag}')
    except (BagError, TimeoutError) as error:
        print(f'sihd_play: error: {error}', file=sys.stderr)
        code = 1
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == '__main__':
    sys.exit(main())
