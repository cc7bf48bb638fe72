"""Distributed tuning on a real PostgreSQL server, as docs/tuning.md's "More than one machine".

The server is a throwaway one (``tools/postgres_server.py``): a temporary directory, a free
loopback port, password authentication; run as the ``postgres`` user when the suite runs
as root. The tests skip, saying why, where no PostgreSQL server binaries are installed.
"""

from __future__ import annotations

import importlib.util
import json
import os
from pathlib import Path
import subprocess
import sys

import numpy as np
import pytest

from sihd_ros.tune.cli import main

#: Runs processes, long searches or whole bags: make test only, not make test-fast.
pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent
_spec = importlib.util.spec_from_file_location('postgres_server',
                                               ROOT / 'tools' / 'postgres_server.py')
postgres_server = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(postgres_server)
#: SIHD-2 trials of each process (the first also runs the three starting points).
TRIALS = 4


@pytest.fixture(scope='module')
def postgres(tmp_path_factory):
    """Start a PostgreSQL server with an empty database; stop and remove it afterwards.

    Started from a directory the server's user cannot read (pytest's, private to root when
    the suite runs as root), as CI does.
    """
    try:
        server = postgres_server.PostgresServer()
    except postgres_server.Unavailable as reason:
        pytest.skip(str(reason))
    here = os.getcwd()
    os.chdir(tmp_path_factory.mktemp('private'))
    try:
        server.start()
    finally:
        os.chdir(here)
    yield server
    server.stop()


@pytest.fixture(scope='module')
def small_bag(tmp_path_factory, states_bag) -> Path:
    """Write 12 s of two joints at 1 kHz with exact truth: at rest, a 4-s move, at rest."""
    t = np.arange(12_000) * 1e-3
    moving = (t > 3) & (t < 7)
    phase, rate = np.where(moving, np.pi / 2 * (t - 3), 0.0), np.pi / 2
    position = np.where(moving[:, None], np.stack([1 - np.cos(phase), np.sin(2 * phase)], 1), 0)
    velocity = np.where(moving[:, None], np.stack([rate * np.sin(phase),
                                                   2 * rate * np.cos(2 * phase)], 1), 0)
    acceleration = np.where(moving[:, None], np.stack([rate ** 2 * np.cos(phase),
                                                       -4 * rate ** 2 * np.sin(2 * phase)], 1), 0)
    noisy = position + 2e-4 * np.random.default_rng(5).standard_normal(position.shape)
    return states_bag(tmp_path_factory.mktemp('distributed') / 'small', ['a', 'b'],
                      10 ** 18 + np.arange(t.size) * 10 ** 6, noisy,
                      truth=(position, velocity, acceleration))


def tune_command(bag: Path, url: str, out: Path, seed: int) -> list[str]:
    """Return the sihd_tune command of one process sharing the study ``shared``."""
    return [str(BIN / 'sihd_tune'), str(bag), '--joints', 'auto', '--gear-ratio', '1',
            '--storage', url, '--study', 'shared', '--trials', str(TRIALS),
            '--tune', 'theta_1,lambda_2', '--objective', 'velocity', '--min-smoothing', '1',
            '--no-plots',
            '--out', str(out), '--seed', str(seed)]


def test_two_processes_share_one_study(postgres, small_bag, tmp_path) -> None:
    # Started from a directory the server's user cannot read (root's private temp dir).
    runs = [subprocess.Popen(tune_command(small_bag, postgres.url, tmp_path / f'out{i}', i),
                             cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True) for i in range(2)]
    for run in runs:
        _, error = run.communicate(timeout=300)
        assert run.returncode == 0, error
    import optuna
    finished = {name: sum(t.state.is_finished() for t in optuna.load_study(
        study_name=name, storage=postgres.url).trials) for name in ('shared', 'shared.kalman')}
    assert finished == {'shared': 2 * TRIALS, 'shared.kalman': 2 * 30}
    reports = [json.loads((tmp_path / f'out{i}' / 'report.json').read_text()) for i in range(2)]
    # Each reports every trial in the study when it finished: the last one all of them.
    assert all(r['trials']['sihd2'] >= TRIALS for r in reports)
    assert max(r['trials']['sihd2'] for r in reports) == 2 * TRIALS
    assert max(r['trials']['kalman'] for r in reports) == 2 * 30
    text = (tmp_path / 'out0' / 'report.json').read_text()
    assert postgres.password not in text and '127.0.0.1' in text
    if os.geteuid() == 0:  # the server's files belong to its own user
        assert postgres.root.stat().st_uid != 0


def test_a_missing_driver_names_it_and_the_extra(small_bag, tmp_path, capsys,
                                                 monkeypatch) -> None:
    monkeypatch.setitem(sys.modules, 'psycopg', None)  # import psycopg: ImportError
    url = 'postgresql://user:secret@127.0.0.1:5432/sihd'
    assert main(tune_command(small_bag, url, tmp_path / 'out', 0)[1:]) == 2
    error = capsys.readouterr().err
    assert "psycopg driver, which is not installed: pip install 'psycopg[binary]'" in error
    assert "extra distributed: pip install -e '.[distributed]'" in error
    assert 'secret' not in error and 'Failed to import DB access module' not in error
    assert not (tmp_path / 'out').exists()


def test_a_server_that_does_not_answer_is_a_clear_error(small_bag, tmp_path, capsys) -> None:
    url = f'postgresql+psycopg://user:secret@127.0.0.1:{postgres_server.free_port()}/sihd'
    assert main(tune_command(small_bag, url, tmp_path / 'out', 0)[1:]) == 1
    error = capsys.readouterr().err
    assert error.startswith('sihd_tune: error: --storage postgresql+psycopg://user:***@')
    assert 'cannot connect' in error and 'secret' not in error
    assert not (tmp_path / 'out').exists()


def test_an_sqlite_storage_is_checked_without_creating_the_file(tmp_path, capsys) -> None:
    missing = tmp_path / 'absent' / 'study.db'
    command = [str(tmp_path / 'no_bag'), '--out', str(tmp_path / 'out'), '--storage']
    assert main(command + [f'sqlite:///{missing}']) == 1
    assert f'no directory {missing.parent}' in capsys.readouterr().err
    database = tmp_path / 'study.db'
    assert main(command + [f'sqlite:///{database}']) == 1  # the bag is checked later
    assert 'no_bag' in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == []
