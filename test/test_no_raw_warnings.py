"""No raw Python or numpy warning reaches the terminal: each tool on its edge cases.

Every command runs as ``python -W error``: a warning would be an exception
(a traceback, a failed bag, a non-zero exit). Only lark's deprecation warning
at import (rclpy's message parser, not ours) is let through, by its module.
The tools' own warnings (``<tool>: warning: <code>: …``) are what the user sees.
"""

from __future__ import annotations

import json
from pathlib import Path
import re
import subprocess
import sys

import numpy as np
import pytest

#: Runs processes, long searches or whole bags: make test only, not make test-fast.
pytestmark = pytest.mark.slow

BIN = Path(sys.executable).parent
STRICT = [sys.executable, '-W', 'error', '-W', 'ignore::DeprecationWarning:lark.utils']
#: What Python prints for a warning (``file:line: RuntimeWarning: …``) or an exception.
RAW = re.compile(r'\w+Warning: |Traceback')
NAMES = ['a', 'b']


def strict(tool: str, *args: str, timeout: float = 300.0) -> subprocess.CompletedProcess:
    """Run a tool with warnings as errors; fail on anything Python printed itself."""
    done = subprocess.run([*STRICT, str(BIN / tool), *args], capture_output=True, text=True,
                          timeout=timeout)
    assert not RAW.search(done.stderr), done.stderr
    return done


@pytest.fixture(scope='module')
def edge_bags(tmp_path_factory, states_bag) -> dict[str, Path]:
    """Small two-joint bags of the cases that once made numpy warn, or could."""
    root = tmp_path_factory.mktemp('edge')
    rng = np.random.default_rng(5)
    n = 4000
    t = np.arange(n) * 1e-3
    moving = np.column_stack([np.sin(t), np.cos(t)]) + 1e-4 * rng.standard_normal((n, 2))
    at_rest = 0.2 + 1e-4 * rng.standard_normal((n, 2))
    stamps = 10 ** 18 + np.arange(n) * 10 ** 6
    some_zero = stamps.copy()
    some_zero[100:300] = 0
    one_nan = moving.copy()
    one_nan[1:, 1] = np.nan  # one sample of b
    cases = {
        'at_rest': (stamps, at_rest), 'constant': (stamps, np.full((n, 2), 0.5)),
        'one_sample': (stamps[:1], moving[:1]), 'three_samples': (stamps[:3], moving[:3]),
        'one_joint': (stamps, moving[:, :1]), 'one_sample_of_b': (stamps, one_nan),
        'repeated_75': (stamps, moving[(np.arange(n) // 4) * 4]),
        'zero_stamps': (np.zeros(n, np.int64), moving), 'some_zero_stamps': (some_zero, moving),
    }
    return {name: states_bag(root / name, NAMES[:positions.shape[1]], s, positions)
            for name, (s, positions) in cases.items()}


@pytest.mark.parametrize('skip', ['--no-skip-stale', '--skip-stale'])
def test_sihd_replay(edge_bags, tmp_path, skip) -> None:
    out = tmp_path / 'out'
    figures = ['--csv'] if skip == '--no-skip-stale' else ['--no-plots']  # matplotlib once
    done = strict('sihd_replay', *map(str, edge_bags.values()), '--out', str(out),
                  '--joints', 'auto', '--gear-ratio', '1', skip, *figures)
    assert done.returncode == 0, done.stderr
    summary = json.loads((out / 'summary.json').read_text())
    assert {b['status'] for b in summary['bags']} == {'ok'}, summary


def test_sihd_replay_sigma_over_one_sample(edge_bags, tmp_path) -> None:
    """Table 1 over a window holding one sample: no σ (–), no warning of numpy's."""
    done = strict('sihd_replay', str(edge_bags['at_rest']), '--out', str(tmp_path / 'out'),
                  '--joints', 'auto', '--gear-ratio', '1', '--window', '1', '1.0005',
                  '--no-plots')
    assert done.returncode == 0, done.stderr
    report = json.loads((tmp_path / 'out' / 'report.json').read_text())
    assert report['joints']['a']['sigma']['velocity']['sihd2'] is None


@pytest.mark.parametrize('case, code, expected', [
    ('at_rest', 1, 'no_motion'), ('constant', 1, 'the angle never changes'),
    ('three_samples', 1, 'too_short'), ('one_joint', 0, 'wrote'),
    # One sample of b: the smoother reference has one row there, nothing to score over.
    ('one_sample_of_b', 0, 'sihd_tune: warning: too_short'),
    ('repeated_75', 0, 'sihd_tune: warning: stale_samples'), ('zero_stamps', 0, 'wrote'),
])
def test_sihd_tune(edge_bags, tmp_path, case, code, expected) -> None:
    figures = [] if case == 'one_joint' else ['--no-plots']  # matplotlib once
    done = strict('sihd_tune', str(edge_bags[case]), '--out', str(tmp_path / 'out'),
                  '--joints', 'auto', '--gear-ratio', '1', '--trials', '3', '--skip-stale',
                  *figures)
    assert done.returncode == code, done.stderr
    assert expected in done.stderr + done.stdout


def test_sihd_sim_with_every_fault(tmp_path) -> None:
    done = strict('sihd_sim', '--scenario', 'static', '--out', str(tmp_path / 'sim'),
                  '--noise-std', '0', '--drop-rate', '0.5', '--nan-rate', '0.5',
                  '--outlier-rate', '0.01', '--jitter-std', '1e-4', '--velocity-std', '0',
                  '--truth-rate', '1')
    assert done.returncode == 0, done.stderr


@pytest.mark.ros
@pytest.mark.parametrize('case', ['one_sample', 'zero_stamps'])
def test_sihd_play(edge_bags, case) -> None:
    done = strict('sihd_play', str(edge_bags[case]), '--wait-subscribers', '0',
                  '--rate', 'max')
    assert done.returncode == 0, done.stderr
    assert f'published {1 if case == "one_sample" else 4000} messages' in done.stdout


@pytest.mark.ros
def test_the_node_logs_python_warnings_as_its_own() -> None:
    """A warning through Python (rclpy's, when a parameter client gave up): a log line."""
    code = ('import warnings, rclpy\n'
            'from sihd_ros.ros.node_cli import log_python_warnings\n'
            'rclpy.init()\n'
            'log_python_warnings()\n'
            "warnings.warn('failed to send response (timeout)', RuntimeWarning)\n"
            'rclpy.shutdown()\n')
    done = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 0, done.stderr
    assert '[sihd_node]: RuntimeWarning (<string>:5): failed to send response' in done.stderr
    assert not RAW.search(done.stderr), done.stderr
