"""Start-up figures: node import and first estimate after the process starts.

Targets (issue #10): importing ``sihd_ros.ros.node`` <= 0.4 s; the first estimate
<= 1.0 s after ``sihd_node`` starts, with numba's cache warm (every CLI's
``--help`` is timed by the replay suite). Figures are medians of a few runs in
this one run; the cold-cache run (an empty NUMBA_CACHE_DIR) shows what the
cache saves. The first estimate also waits for DDS discovery, which the node
does not control. Two cases: the node starting beside a running robot-side
process (each run a fresh one: the target), and the node restarted against
one long-lived participant, where Fast DDS sometimes matches only at that
participant's next announcement; a bare rclpy subscriber shows the same.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time

from bench.node import ROOT, Source, start_node, stop_node
import numpy as np

RUNS = 5
#: The first estimate waits on DDS discovery, which is bimodal here: more runs.
FIRST_ESTIMATE_RUNS = 11
#: Discovery slower than this missed its first round (Fast DDS announces every 3 s).
DISCOVERY_SLOW = 1.0


def import_seconds(module: str) -> float:
    """Median wall time of importing ``module`` in a fresh interpreter."""
    code = (f'import time; start = time.perf_counter(); import {module}; '
            'print(time.perf_counter() - start)')
    return float(np.median([float(subprocess.run(
        [sys.executable, '-c', code], capture_output=True, text=True, check=True).stdout)
        for _ in range(RUNS)]))


def first_estimate_seconds(source: Source, env: dict) -> tuple[float, float, float]:
    """Seconds from starting ``sihd_node`` to it being ready, to the match, to its first estimate.

    Ready: the node's start-up log line (imports, rclpy, kernels loaded).
    Match: this process sees the node's subscription and its estimates
    publisher (DDS discovery, whose time the node does not set). This process
    publishes at 1 kHz throughout, as a robot would; estimates of samples
    stamped before the start (a previous node's) do not count.
    """
    started_ns = time.time_ns()
    start = time.monotonic()
    node = start_node(env=env, stderr=subprocess.PIPE)
    matched = None

    def estimated() -> bool:
        return any(stamp >= started_ns for stamp, *_ in source.recorder.messages)

    try:
        deadline = start + 30.0
        while not estimated() and time.monotonic() < deadline:
            source.publish(0.002)
            if matched is None and (source.publisher.get_subscription_count() > 0
                                    and source.recorder.subscription.get_publisher_count() > 0):
                matched = time.monotonic() - start
        arrival = time.monotonic() - start
    finally:
        stop_node(node)
        # Until the graph forgets this node: the next run starts on a graph without it.
        source.spin_until(lambda: source.recorder.subscription.get_publisher_count() == 0, 30.0)
    if not estimated():
        raise RuntimeError('no estimate within 30 s of starting sihd_node')
    log = node.stderr.read()
    ready = float(log.split('[INFO] [', 1)[1].split(']', 1)[0]) - started_ns * 1e-9
    return ready, arrival if matched is None else matched, arrival


def bare_discovery_seconds(source: Source) -> float:
    """Seconds from starting a bare rclpy subscriber process to its match here.

    The DDS share of any node's first estimate, without sihd_ros code.
    """
    code = ('import rclpy\nfrom sensor_msgs.msg import JointState\nrclpy.init()\n'
            'node = rclpy.create_node("bench_bare")\n'
            'node.create_subscription(JointState, "/joint_states", print, 10)\n'
            'rclpy.spin(node)\n')
    before = source.publisher.get_subscription_count()
    start = time.monotonic()
    process = subprocess.Popen([sys.executable, '-c', code], stderr=subprocess.DEVNULL,
                               stdout=subprocess.DEVNULL)
    try:
        if not source.spin_until(lambda: source.publisher.get_subscription_count() > before,
                                 30.0):
            raise RuntimeError('a bare rclpy subscriber did not match within 30 s')
        return time.monotonic() - start
    finally:
        stop_node(process)
        source.spin_until(lambda: source.publisher.get_subscription_count() == before, 30.0)


def fresh_start(cache: str = '') -> None:
    """Print ready, match and first-estimate seconds of one start on a fresh graph.

    Run as its own process: its robot-side participant has never seen a
    ``sihd_node`` (as when a robot's driver runs and the node starts).
    ``cache``: a NUMBA_CACHE_DIR for the node (default: the usual one).
    """
    env = {**os.environ, 'NUMBA_CACHE_DIR': cache} if cache else dict(os.environ)
    source = Source('bench_startup_fresh')
    try:
        print(json.dumps(first_estimate_seconds(source, env)))
    finally:
        source.close()


def fresh_starts(runs: int, cache: str = '') -> np.ndarray:
    """Return (runs, 3) ready, match and first-estimate seconds, each run a fresh process."""
    code = f'from bench.startup import fresh_start; fresh_start({cache!r})'
    return np.array([json.loads(subprocess.run(
        [sys.executable, '-c', code], cwd=ROOT, capture_output=True, text=True,
        check=True).stdout) for _ in range(runs)])


def each(values: np.ndarray) -> str:
    """Format each figure of a run series, for the report lines."""
    return ', '.join(f'{v:.2f}' for v in values)


def main() -> None:
    """Print the start-up figures."""
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    node_import = import_seconds('sihd_ros.ros.node')
    numba_import = import_seconds('numba')
    print(f'import sihd_ros.ros.node: {node_import:.2f} s (target <= 0.4); of which numba '
          f'alone {numba_import:.2f} s (imported by the compiled kernels); median of {RUNS}')
    runs = FIRST_ESTIMATE_RUNS
    fresh_starts(1)  # fills numba's cache if it is cold
    ready, matched, first = fresh_starts(runs).T
    with tempfile.TemporaryDirectory() as cache:
        cold = fresh_starts(1, cache)[0]
    print(f'sihd_node start, robot side already running (a fresh process each run), warm '
          f'numba cache, {runs} runs:')
    print(f'  ready (imports, rclpy, kernels loaded): median {np.median(ready):.2f} s, max '
          f'{ready.max():.2f} s; cold cache (compiling): {cold[0]:.2f} s')
    print(f'  first estimate: median {np.median(first):.2f} s (target <= 1.0), '
          f'{(first <= 1.0).sum()} of {runs} within 1.0 s; each: {each(first)} s; cold '
          f'cache: {cold[2]:.2f} s')
    print(f'  DDS matches seen from the robot side: each {each(matched)} s')
    source = Source('bench_startup')
    try:
        first_estimate_seconds(source, dict(os.environ))
        restarts = np.array([first_estimate_seconds(source, dict(os.environ))
                             for _ in range(runs)])
        bare = np.array([bare_discovery_seconds(source) for _ in range(runs)])
    finally:
        source.close()
    _, matched, first = restarts.T
    slow = DISCOVERY_SLOW
    print(f'sihd_node restarted against a robot-side participant that saw the previous one, '
          f'{runs} runs:')
    print(f'  first estimate: median {np.median(first):.2f} s, {(first <= 1.0).sum()} of '
          f'{runs} within 1.0 s; each: {each(first)} s')
    print(f'  DDS matches: each {each(matched)} s; a bare rclpy subscriber process restarted '
          f'the same way: {(bare > slow).sum()} of {runs} over {slow:g} s; each: {each(bare)} s')
    if (matched > slow).any():
        print(f'  note: {(matched > slow).sum()} restart(s) matched only after {slow:g} s: DDS '
              'discovery, not the node (see the bare subscriber); docs/node.md, "Start-up".')
