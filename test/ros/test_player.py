"""sihd_play's schedule and options, without ROS (the process tests play into a node)."""

from __future__ import annotations

import argparse
import itertools
import math

import pytest

from sihd_ros.ros.player import PlayOptions, rate_value, timeline

MESSAGES = [(None, 1_000_000_000 + k * 10_000_000, bytes([k])) for k in range(5)]  # 100 Hz


def offsets(options: PlayOptions, passes: int = 1) -> list:
    schedule = timeline(itertools.repeat(MESSAGES), options)
    return [(offset, raw[0]) for offset, _, raw in itertools.islice(
        schedule, passes * len(MESSAGES))]


def check(schedule: list, step: float, order: list) -> None:
    assert [raw for _, raw in schedule] == order
    assert [offset for offset, _ in schedule] == pytest.approx(
        [k * step for k in range(len(order))])


def test_rate_scales_the_recorded_pace() -> None:
    check(offsets(PlayOptions()), 0.01, [0, 1, 2, 3, 4])
    check(offsets(PlayOptions(rate=2.0)), 0.005, [0, 1, 2, 3, 4])
    check(offsets(PlayOptions(rate=0.5)), 0.02, [0, 1, 2, 3, 4])
    assert offsets(PlayOptions(rate=math.inf)) == [(None, k) for k in range(5)]


def test_one_pass_unless_loop_and_each_pass_one_step_after_the_last() -> None:
    assert len(list(timeline(itertools.repeat(MESSAGES), PlayOptions()))) == 5
    check(offsets(PlayOptions(loop=True), passes=3), 0.01, [k % 5 for k in range(15)])


def test_duration_cuts_each_pass() -> None:
    assert [raw for _, raw in offsets(PlayOptions(duration=0.025))] == [0, 1, 2]


@pytest.mark.parametrize('text, value', [('0.5', 0.5), ('2', 2.0), ('max', math.inf)])
def test_rate_values(text, value) -> None:
    assert rate_value(text) == value


@pytest.mark.parametrize('text', ['0', '-1', 'nan', 'inf', 'fast'])
def test_bad_rates_are_refused(text) -> None:
    with pytest.raises(argparse.ArgumentTypeError, match='factor > 0'):
        rate_value(text)


@pytest.mark.ros
@pytest.mark.parametrize('missing', ['bag', 'topic'])
def test_a_missing_bag_or_topic_fails_at_once_naming_it(tmp_path, missing) -> None:
    """Before waiting (up to --timeout) for a subscriber that would never get anything."""
    import subprocess
    import sys
    import time
    from pathlib import Path
    root = Path(__file__).resolve().parents[2]
    bag = tmp_path / 'no_such_bag' if missing == 'bag' else root / 'bags' / 'craft_sim'
    started = time.monotonic()
    result = subprocess.run([sys.executable, '-m', 'sihd_ros.ros.player', str(bag), '--topic',
                             '/no/such/topic', '--timeout', '60'], capture_output=True,
                            text=True, timeout=120)
    assert result.returncode == 1, result.stderr
    assert time.monotonic() - started < 30.0  # not the 60 s wait
    want = f'{bag}: no such bag' if missing == 'bag' else 'no topic /no/such/topic'
    assert want in result.stderr and 'subscriber' not in result.stderr, result.stderr
