"""Shared fixtures. Every rclpy process of the suite discovers on loopback only."""

from __future__ import annotations

import os
from pathlib import Path

# Before rclpy is imported anywhere: no discovery traffic off this machine.
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'

import pytest  # noqa: E402

from sihd_ros.sim.cli import write_recording  # noqa: E402
from sihd_ros.sim.measurement import Measurement  # noqa: E402
from sihd_ros.sim.recording import simulate  # noqa: E402
from sihd_ros.sim.scenarios import SCENARIOS  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent


def make_bag(path: Path, scenario: str = 'paper', seed: int = 1, truth_rate: float = 1000.0,
             **measurement) -> Path:
    """Simulate a recording and write it as a bag at ``path``."""
    model = Measurement(**measurement)
    recording = simulate(SCENARIOS[scenario](), model, seed)
    write_recording(recording, path, model.sample_period, truth_rate, pose_rate=10.0)
    return path


@pytest.fixture(scope='session')
def bag_factory():
    """Provide :func:`make_bag` to tests that need their own bag."""
    return make_bag


@pytest.fixture(scope='session')
def paper_bag(tmp_path_factory) -> Path:
    """Write the paper scenario with full-rate ground truth."""
    return make_bag(tmp_path_factory.mktemp('bags') / 'paper')


@pytest.fixture(scope='session')
def faulty_bag(tmp_path_factory) -> Path:
    """Write a static recording with jitter, drops (gaps), NaN and outliers."""
    return make_bag(tmp_path_factory.mktemp('bags') / 'faulty', scenario='static', seed=3,
                    jitter_std=5e-5, drop_rate=0.01, nan_rate=0.001, outlier_rate=1e-4)
