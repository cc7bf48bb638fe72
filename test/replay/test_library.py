"""The replay as a library: one bag in, a typed report out; options checked on the way in."""

from __future__ import annotations

import json
from pathlib import Path
import shutil
import subprocess
import sys

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from sihd_ros.estimator.settings import load_config
from sihd_ros.messages.typestore import TYPESTORE
from sihd_ros.replay.bag import Outputs, replay_bag
from sihd_ros.replay.pipeline import ReplayOptions
from sihd_ros.replay.report import Report

ROOT = Path(__file__).resolve().parents[2]


def test_replay_bag_returns_the_report_it_writes(tmp_path, faulty_bag) -> None:
    config, _ = load_config(None)
    notes: list[str] = []
    result = replay_bag(faulty_bag, config, ReplayOptions(methods=('sihd2', 'diop')),
                        Outputs(tmp_path / 'out', csv=True, plots=False), note=notes.append)
    assert isinstance(result.report, Report) and result.directory == tmp_path / 'out'
    assert json.loads((tmp_path / 'out' / 'report.json').read_text()) == json.loads(
        json.dumps(result.report.as_json()))
    assert result.figures == () and (tmp_path / 'out' / 'estimates.csv').is_file()
    with AnyReader([tmp_path / 'out' / 'estimates'], default_typestore=TYPESTORE) as reader:
        assert sum(c.msgcount for c in reader.connections) == result.messages_written > 0
    joint = result.report.joints['winch_1']
    # The report's methods: those asked for and the references every replay runs.
    assert result.report.methods == ('backward_difference', 'sihd2', 'diop')
    assert joint.ground_truth_rmse is not None  # the simulated bag carries its truth
    assert set(joint.ground_truth_rmse['velocity']) == set(result.report.methods)
    assert np.isfinite(joint.sigma['velocity']['sihd2'])
    assert result.report.input.samples > 0 and notes == []


@pytest.mark.parametrize('options, named', [
    ({'diop_span': 0.0}, '--diop-span'), ({'diop_window': 0}, '--diop-window'),
    ({'diop_degree': 0}, '--diop-degree'), ({'window': (2.0, 1.0)}, '--window'),
    ({'diop_at': 'middle'}, '--diop-at'), ({'methods': ('sihd2', 'spline')}, 'spline'),
])
def test_bad_options_are_refused_naming_them(options, named) -> None:
    with pytest.raises(ValueError, match=named):
        ReplayOptions(**options)


def test_demo_outside_the_source_tree_says_what_it_needs(tmp_path) -> None:
    """The package as a colcon or pip install has it: without bags/ and config/ beside it."""
    shutil.copytree(ROOT / 'sihd_ros', tmp_path / 'sihd_ros',
                    ignore=shutil.ignore_patterns('__pycache__'))
    done = subprocess.run([sys.executable, '-m', 'sihd_ros.ros.demo'], cwd=tmp_path,
                          env={'PYTHONPATH': str(tmp_path), 'PATH': '/usr/bin:/bin'},
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 1
    assert 'needs the sihd_ros source tree' in done.stderr
    assert 'bags/craft_sim/metadata.yaml' in done.stderr and 'Traceback' not in done.stderr
