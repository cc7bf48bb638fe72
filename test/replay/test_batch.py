"""sihd_replay over several bags: worker processes, one bad bag, the summary."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from sihd_ros.estimation.diop import EVALUATION_POINTS
from sihd_ros.replay import batch, cli


def test_cli_choices_spell_out_the_estimation_constants() -> None:
    assert cli.DIOP_POINTS == EVALUATION_POINTS


@pytest.mark.parametrize('module, heavy', [
    ('sihd_ros.replay.cli', ('numpy', 'numba', 'rosbags', 'scipy', 'matplotlib')),
    # The simulator's scenarios need numpy.
    ('sihd_ros.sim.cli', ('numba', 'rosbags', 'scipy', 'matplotlib', 'mcap', 'zstandard')),
    ('sihd_ros.tune.cli', ('numpy', 'numba', 'rosbags', 'scipy', 'matplotlib', 'optuna')),
])
def test_help_imports_nothing_heavy(module, heavy) -> None:
    code = (f'import sys\nfrom {module} import parse_args\ntry:\n'
            '    parse_args(["--help"])\nexcept SystemExit:\n    pass\n'
            f'print(sorted(m for m in {heavy!r} if m in sys.modules))')
    loaded = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                            check=True).stdout.strip().splitlines()[-1]
    assert loaded == '[]'


@pytest.fixture(scope='module')
def three_bags(bag_factory, tmp_path_factory):
    root = tmp_path_factory.mktemp('many') / 'recordings'
    bag_factory(root / 'a_static', scenario='static', seed=2)
    bag_factory(root / 'day2' / 'b_paper', seed=5, truth_rate=100.0)
    (root / 'day2' / 'broken.mcap').write_bytes(b'not an mcap file' * 64)
    out = root.parent / 'out'
    code = cli.main([str(root), '--jobs', '2', '--out', str(out), '--no-plots'])
    return root, out, code


def test_three_bags_two_jobs_one_corrupt(three_bags) -> None:
    root, out, code = three_bags
    assert code == 1  # one bag failed
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['replayed'] == 2 and summary['failed'] == 1
    entries = {e['bag']: e for e in summary['bags']}
    assert list(entries) == [str(root / 'a_static'), str(root / 'day2' / 'b_paper'),
                             str(root / 'day2' / 'broken.mcap')]
    broken = entries[str(root / 'day2' / 'broken.mcap')]
    assert broken['status'] == 'failed' and 'broken.mcap' in broken['error']
    assert not (out / 'broken').exists()
    static, paper = entries[str(root / 'a_static')], entries[str(root / 'day2' / 'b_paper')]
    assert static['status'] == paper['status'] == 'ok'
    # The static scenario lasts 30 s, the paper one 90 s, both sampled at 1 kHz.
    assert static['duration_s'] == pytest.approx(30.0, abs=0.01)
    assert paper['duration_s'] == pytest.approx(90.0, abs=0.01)
    assert static['rate_hz'] == pytest.approx(1000.0) == paper['rate_hz']
    for entry, name in ((static, 'a_static'), (paper, 'b_paper')):
        report = json.loads((out / name / 'report.json').read_text())
        assert (out / name / 'estimates' / 'metadata.yaml').is_file()
        for joint, figures in entry['joints'].items():
            assert figures['sigma'] == report['joints'][joint]['sigma']
            assert np.isfinite(figures['sigma']['velocity']['sihd2'])
    assert set(paper['joints']['winch_1']['ground_truth_rmse']) == {'velocity', 'acceleration'}
    markdown = (out / 'summary.md').read_text()
    assert '3 bags, 2 replayed, 1 failed.' in markdown
    assert f'| {root / "day2" / "broken.mcap"} | **failed** |' in markdown
    assert markdown.count('| winch_8 |') == 2


def test_folder_outputs_are_kept_apart_and_not_replayed_again(three_bags, tmp_path) -> None:
    root, out, _ = three_bags
    assert batch.find_bags([root, out]) == [root / 'a_static', root / 'day2' / 'b_paper',
                                            root / 'day2' / 'broken.mcap']
    assert batch.output_names([root / 'x', root / 'y' / 'x.mcap', root / 'x.bag']) == [
        'x', 'x-2', 'x-3']


def test_several_bags_need_an_output_folder(tmp_path, capsys) -> None:
    assert cli.main([str(tmp_path / 'a'), str(tmp_path / 'b')]) == 1
    assert 'give --out' in capsys.readouterr().err
    empty = tmp_path / 'empty'
    empty.mkdir()
    assert cli.main([str(empty)]) == 1
    assert 'no bags in' in capsys.readouterr().err


def test_summary_has_a_column_per_method_the_reports_have() -> None:
    """The Kalman baseline's σ is in the summary, not silently left out."""
    sigma = {key: {'backward_difference': 3.0, 'sihd2': 1.0, 'diop': 2.0, 'kalman': 0.5}
             for key in ('velocity', 'acceleration')}
    entry = {'bag': 'a', 'status': 'ok', 'duration_s': 1.0, 'rate_hz': 100.0, 'samples': 101,
             'warnings': [], 'joints': {'j': {'sigma': sigma, 'sihd2_vs_diop_rmse': {
                 'velocity': 0.1, 'acceleration': 0.2}}}}
    lines = batch.markdown([entry]).splitlines()
    header = next(line for line in lines if line.startswith('| bag | joint |'))
    assert 'σ Kalman vel.' in header and 'σ Kalman acc.' in header
    columns = [c.strip() for c in header.split('|')]
    row = [c.strip() for c in next(line for line in lines if line.startswith('| a | j |'))
           .split('|')]
    assert row[columns.index('σ Kalman vel.')] == '0.5'
    assert row[columns.index('σ BD acc.')] == '3'
