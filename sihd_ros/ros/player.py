"""``sihd_play``: publish a bag's JointState over ROS at its recorded pace.

A small stand-in for ``ros2 bag play`` (not on PyPI) for users without
rosbag2: the recorded CDR bytes are published as they are, no re-encoding.
Options: ``--rate`` (a factor, or ``max``), ``--loop``, ``--clock`` (publishes
``/clock`` from the bag's time, for nodes run with ``use_sim_time``).

Before the first message it waits until every subscriber is ready to
receive: see :func:`wait_until_ready`.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
import itertools
import math
from pathlib import Path
import sys
import time
from typing import Any, Callable, Iterable, Iterator, Optional, Sequence, TYPE_CHECKING

from sihd_ros.cli.options import add_topic_option
from sihd_ros.messages.names import JOINT_STATES

if TYPE_CHECKING:  # rclpy is imported when playing, not for --help
    from rclpy.executors import Executor
    from rclpy.node import Node
    from rclpy.publisher import Publisher

#: Publisher history: 1 s at 1 kHz.
DEPTH = 1000
#: Name the ROS graph gives an endpoint whose node it does not know yet.
UNKNOWN_NODE = '_NODE_NAME_UNKNOWN_'
#: Longest wait (s) for a subscriber's node to answer before playing anyway.
SERVICE_WAIT = 5.0


@dataclass(frozen=True)
class PlayOptions:
    """How to play a bag.

    Attributes:
        topic: JointState topic in the bag.
        out_topic: Topic to publish on.
        rate: Speed factor; ``inf`` plays as fast as possible.
        duration: Seconds of the bag to play (None: all).
        subscribers: Subscribers to wait for before playing (0: none).
        timeout: Seconds to wait for them.
        reliable: Reliable QoS (else best effort).
        clock_rate: Publish ``/clock`` at this rate (Hz of bag time), or None.
        loop: Play the bag again and again until interrupted.
    """

    topic: str = JOINT_STATES
    out_topic: str = JOINT_STATES
    rate: float = 1.0
    duration: Optional[float] = None
    subscribers: int = 1
    timeout: float = 30.0
    reliable: bool = True
    clock_rate: Optional[float] = None
    loop: bool = False


def spin_for(spin_once: Callable[[], None], condition: Callable[[], bool],
             deadline: float) -> bool:
    """Call ``spin_once()`` until ``condition()`` holds or the monotonic ``deadline`` passes."""
    while not condition():
        if time.monotonic() > deadline:
            return False
        spin_once()
    return True


def wait_until_ready(node: Node, publisher: Publisher, count: int, timeout: float,
                     executor: Optional[Executor] = None) -> None:
    """Wait until ``count`` subscriptions matched and each of their nodes answered.

    A publisher that sees a subscription knows only its own side of the match:
    the subscriber may not have matched the publisher yet, and a best-effort
    (or volatile) subscriber then drops the first messages. DDS announces a
    process's endpoints in order over one reliable channel, so once a
    subscriber's node has answered a request sent through a client created
    after the publisher, that node has matched the publisher too. The request
    is ``list_parameters`` (every rclpy and rclcpp node serves it); a node
    without parameter services gets a warning and the playback starts anyway.

    Args:
        node: The publisher's node.
        publisher: The publisher about to send.
        count: Subscribers to wait for.
        timeout: Seconds to wait for them.
        executor: The executor ``node`` is in (None: rclpy's global one).

    Raises:
        TimeoutError: Fewer than ``count`` subscribers after ``timeout`` s.
    """
    import rclpy
    from rcl_interfaces.srv import ListParameters
    deadline = time.monotonic() + timeout
    topic = publisher.topic_name

    def spin_once() -> None:
        if executor is None:
            rclpy.spin_once(node, timeout_sec=0.02)
        else:
            executor.spin_once(timeout_sec=0.02)

    def subscriber_nodes() -> Optional[set[str]]:
        infos = node.get_subscriptions_info_by_topic(topic)
        names = {f'{i.node_namespace.rstrip("/")}/{i.node_name}' for i in infos}
        ready = (publisher.get_subscription_count() >= count and len(infos) >= count
                 and not any(UNKNOWN_NODE in name for name in names))
        return names if ready else None

    if not spin_for(spin_once, lambda: subscriber_nodes() is not None, deadline):
        raise TimeoutError(f'fewer than {count} subscriber(s) on {topic} after {timeout:g} s')
    for name in sorted(subscriber_nodes() or ()):
        client = node.create_client(ListParameters, f'{name}/list_parameters')
        try:
            limit = min(deadline, time.monotonic() + SERVICE_WAIT)
            answered = spin_for(spin_once, client.service_is_ready, limit)
            if answered:
                future = client.call_async(ListParameters.Request(depth=1))
                answered = spin_for(spin_once, future.done, limit)
        finally:
            node.destroy_client(client)
        if not answered:
            node.get_logger().warn(f'{name} did not answer list_parameters: it may miss the '
                                   'first messages')


def play(node: Node, bag: Path, options: PlayOptions) -> int:
    """Publish the JointState messages of ``bag``; returns how many were sent."""
    from rclpy.duration import Duration
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState

    from sihd_ros.bags.reader import open_bag, topic_connections
    from sihd_ros.messages.names import JOINT_STATE

    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=DEPTH,
                     reliability=ReliabilityPolicy.RELIABLE if options.reliable
                     else ReliabilityPolicy.BEST_EFFORT)
    publisher = node.create_publisher(JointState, options.out_topic, qos)
    clock_publisher = (None if options.clock_rate is None else
                       node.create_publisher(Clock, '/clock', 10))
    clock_step = math.inf if options.clock_rate is None else 1e9 / options.clock_rate
    ack_timeout = Duration(seconds=options.timeout)
    reader = open_bag(bag)  # a missing or unreadable bag fails at once, not after the wait
    sent = 0
    last_clock = -math.inf
    try:
        connections = topic_connections(reader, bag, options.topic, JOINT_STATE)
        if options.subscribers:
            wait_until_ready(node, publisher, options.subscribers, options.timeout)
        started = time.monotonic()
        passes = (reader.messages(connections=connections) for _ in itertools.repeat(None))
        for offset, log_time, raw in timeline(passes, options):
            if offset is not None:
                pace(started + offset)
            elif sent and sent % (DEPTH // 2) == 0:
                # As fast as possible, yet no faster than reliable subscribers take it.
                publisher.wait_for_all_acked(ack_timeout)
            if clock_publisher is not None and abs(log_time - last_clock) >= clock_step:
                clock_publisher.publish(clock_message(Clock, log_time))
                last_clock = log_time
            publisher.publish(raw)
            sent += 1
    except KeyboardInterrupt:  # the way to end --loop: report what was sent
        pass
    except Exception:  # noqa: B902 - rclpy's SIGINT handler shuts the context down at once,
        # so the next publish fails before KeyboardInterrupt arrives, or with none at all
        # where SIGINT was ignored at start (a background job of a shell script).
        if node.context.ok():
            raise
    finally:
        reader.close()
    if node.context.ok():  # after SIGINT the context is gone, and so is any wait
        # The process exits next: without this the last messages could still be in
        # flight, unsent or unacknowledged, and be lost (seen: 500 of 501 arrived).
        publisher.wait_for_all_acked(ack_timeout)
    return sent


def timeline(passes: Iterator[Iterable[tuple[object, int, bytes]]], options: PlayOptions
             ) -> Iterator[tuple[Optional[float], int, bytes]]:
    """Yield (wall seconds after the start, log time, raw) of each message to send.

    Args:
        passes: Each item is one pass over the bag's ``(connection, log time ns,
            raw)`` messages; only the first is used unless ``options.loop``.
        options: Rate, duration and loop.

    The wall offset is None when playing as fast as possible. A pass starts one
    mean message step after the previous pass's last message.
    """
    played = 0.0  # bag seconds of the passes before this one
    for messages in passes:
        first = last = None
        count = 0
        for _, log_time, raw in messages:
            first = log_time if first is None else first
            offset = (log_time - first) * 1e-9
            if options.duration is not None and offset > options.duration:
                break
            yield ((played + offset) / options.rate if math.isfinite(options.rate) else None,
                   log_time, raw)
            count += 1
            last = log_time
        if not options.loop or count < 2 or first is None or last is None:
            return
        played += (last - first) * 1e-9 * count / (count - 1)


def pace(target: float) -> None:
    """Sleep until the monotonic time ``target`` (short sleeps for the last 2 ms)."""
    while (delay := target - time.monotonic()) > 0:
        time.sleep(min(delay, 0.0005) if delay < 0.002 else delay - 0.001)


def clock_message(kind: Callable[[], Any], stamp_ns: int) -> Any:
    """Return a ``rosgraph_msgs/Clock`` message of ``stamp_ns``."""
    message = kind()
    message.clock.sec, message.clock.nanosec = divmod(int(stamp_ns), 1_000_000_000)
    return message


def rate_value(text: str) -> float:
    """Parse ``--rate``: a factor > 0, or ``max`` for as fast as possible."""
    if text == 'max':
        return math.inf
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (value > 0 and math.isfinite(value)):
        raise argparse.ArgumentTypeError(f'{text!r} is not a factor > 0 or "max"')
    return value


def parser() -> argparse.ArgumentParser:
    """Return the command-line parser of ``sihd_play``."""
    result = argparse.ArgumentParser(prog='sihd_play', description=__doc__.splitlines()[0],
                                     epilog='Arguments after --ros-args go to ROS.')
    result.add_argument('bag', type=Path)
    add_topic_option(result, 'JointState topic in the bag')
    result.add_argument('--to', default=JOINT_STATES, help='topic to publish on')
    result.add_argument('--rate', type=rate_value, default=1.0,
                        help='speed factor (0.5: half speed), or "max": as fast as the '
                        'subscribers take it')
    result.add_argument('--duration', type=float, default=None,
                        help='stop after this many seconds of the bag (of each pass)')
    result.add_argument('--loop', action='store_true', help='play the bag until interrupted')
    result.add_argument('--clock', nargs='?', type=float, const=100.0, default=None,
                        metavar='HZ', help="publish /clock from the bag's time, at HZ of bag "
                        'time (default 100), for nodes with use_sim_time')
    result.add_argument('--wait-subscribers', type=int, default=1,
                        help='wait for this many ready subscribers before playing (0: none)')
    result.add_argument('--timeout', type=float, default=30.0,
                        help='seconds to wait for the subscribers')
    result.add_argument('--best-effort', action='store_true', help='best-effort QoS')
    return result


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Run ``sihd_play``; returns the exit code."""
    command = parser()
    args, ros_args = command.parse_known_args(argv)
    if args.clock is not None and not args.clock > 0:
        command.error(f'--clock {args.clock:g} must be > 0 Hz')
    options = PlayOptions(args.topic, args.to, args.rate, args.duration,
                          args.wait_subscribers, args.timeout, not args.best_effort,
                          args.clock, args.loop)
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.node import Node
    from rclpy.utilities import try_shutdown

    from sihd_ros.bags.reader import BagError
    rclpy.init(args=ros_args)
    node = Node('sihd_play')
    code = 0
    try:
        sent = play(node, args.bag, options)
        print(f'sihd_play: published {sent} messages from {args.bag}')
    except (BagError, TimeoutError) as error:
        print(f'sihd_play: error: {error}', file=sys.stderr)
        code = 1
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        try_shutdown()
    return code


if __name__ == '__main__':
    sys.exit(main())
