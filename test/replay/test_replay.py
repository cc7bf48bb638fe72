"""sihd_replay end to end, checked against independent computations."""

from __future__ import annotations

import json
from pathlib import Path

from mcap.reader import make_reader
import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from sihd_ros.estimation import batch_cascade, CascadeParams
from sihd_ros.messages.typestore import TYPESTORE
from sihd_ros.replay.cli import main

#: Runs processes, long searches or whole bags: make test only, not make test-fast.
pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[2]
NAMES = [f'winch_{i}' for i in range(1, 9)]


def read_topic(bag: Path, topic: str) -> list:
    """(log time, message) of a topic, decoded by rosbags."""
    with AnyReader([bag], default_typestore=TYPESTORE) as reader:
        connections = [c for c in reader.connections if c.topic == topic]
        return [(t, reader.deserialize(raw, c.msgtype))
                for c, t, raw in reader.messages(connections=connections)]


def stamp(message) -> int:
    return message.header.stamp.sec * 10 ** 9 + message.header.stamp.nanosec


@pytest.fixture(scope='module')
def replayed(paper_bag, tmp_path_factory):
    out = tmp_path_factory.mktemp('replay') / 'out'
    assert main([str(paper_bag), '--params', str(ROOT / 'config' / 'craft.yaml'), '--out',
                 str(out), '--csv']) == 0
    inputs = read_topic(paper_bag, '/joint_states')
    y = np.array([m.position for _, m in inputs]) / 8.0
    stamps = np.array([stamp(m) for _, m in inputs])
    return out, y, stamps, inputs


def test_estimates_bag_equals_offline_cascade(replayed) -> None:
    out, y, stamps, inputs = replayed
    h = np.r_[1e-3, np.diff(stamps) * 1e-9]
    want = batch_cascade(y, h, CascadeParams.paper())
    estimates = read_topic(out / 'estimates', '/sihd_node/joint_estimates')
    states = read_topic(out / 'estimates', '/sihd_node/joint_states')
    assert [stamp(m) for _, m in estimates] == stamps.tolist()
    assert [t for t, _ in estimates] == [t for t, _ in inputs]  # log times kept
    got = np.array([[m.points[0].positions, m.points[0].velocities,
                     m.points[0].accelerations] for _, m in estimates])
    np.testing.assert_array_equal(got[:, 0], want.position)
    np.testing.assert_array_equal(got[:, 1], want.velocity)
    np.testing.assert_array_equal(got[:, 2], want.acceleration)
    assert all(m.joint_names == NAMES for _, m in estimates[:10])
    assert all(m.points[0].time_from_start.sec == 0 for _, m in estimates[:10])
    np.testing.assert_array_equal(np.array([m.velocity for _, m in states]), want.velocity)
    np.testing.assert_array_equal(np.array([m.position for _, m in states]), want.position)


def test_estimates_bag_reads_the_same_with_the_mcap_library(replayed) -> None:
    out = replayed[0]
    decoded = {}
    with open(out / 'estimates' / 'estimates.mcap', 'rb') as stream:
        for schema, channel, message in make_reader(stream).iter_messages(
                topics=['/diop/joint_estimates']):
            assert schema.name == 'trajectory_msgs/msg/JointTrajectory'
            decoded[message.log_time] = TYPESTORE.deserialize_cdr(message.data, schema.name)
    rosbags = dict(read_topic(out / 'estimates', '/diop/joint_estimates'))
    assert decoded.keys() == rosbags.keys() and len(decoded) > 80_000
    for t in list(decoded)[::5000]:
        np.testing.assert_array_equal(decoded[t].points[0].velocities,
                                      rosbags[t].points[0].velocities)


def test_report_numbers_match_independent_computations(replayed, paper_bag) -> None:
    out, y, stamps, _ = replayed
    report = json.loads((out / 'report.json').read_text())
    seconds = (stamps - stamps[0]) * 1e-9
    window = (seconds >= 29) & (seconds <= 31)
    h = np.diff(stamps) * 1e-9
    bd_velocity = np.r_[np.nan * np.ones((1, 8)), np.diff(y, axis=0) / h[:, None]]
    bd_acceleration = np.r_[np.nan * np.ones((1, 8)), np.diff(bd_velocity, axis=0)
                            / h[:, None]]
    sihd = batch_cascade(y, np.r_[1e-3, h])
    truth = read_topic(paper_bag, '/craft/ground_truth')
    truth_velocity = np.array([m.points[0].velocities for _, m in truth])
    assert [stamp(m) for _, m in truth] == stamps.tolist()
    for j, name in enumerate(NAMES):
        sigma = report['joints'][name]['sigma']
        assert sigma['velocity']['backward_difference'] == pytest.approx(
            np.std(bd_velocity[window, j]), rel=1e-12)
        assert sigma['acceleration']['backward_difference'] == pytest.approx(
            np.std(bd_acceleration[window, j]), rel=1e-12)
        assert sigma['velocity']['sihd2'] == pytest.approx(
            np.std(sihd.velocity[window, j]), rel=1e-12)
        rmse = report['joints'][name]['ground_truth_rmse']['velocity']['sihd2']
        assert rmse == pytest.approx(np.sqrt(np.mean((sihd.velocity[:, j]
                                                      - truth_velocity[:, j]) ** 2)), rel=1e-9)
        # Table 1's point: SIHD-2 is far smoother than backward difference.
        assert sigma['velocity']['sihd2'] < sigma['velocity']['backward_difference'] / 100
    assert report['input']['samples'] == stamps.size
    assert report['input']['rate_hz'] == pytest.approx(1000.0)
    assert report['window_s'] == [29.0, 31.0] and report['window_chosen_by'] == 'paper'
    assert report['warnings'] == []  # the CRAFT reference case has nothing to warn about
    assert report['parameters']['lambda_3'] == 525.0
    markdown = (out / 'report.md').read_text()
    assert markdown.index('## Table 1') < markdown.index('SIHD-2 vs Diop')
    assert all(f'| {name} |' in markdown for name in NAMES)


def test_lag_estimate_finds_a_known_delay() -> None:
    from sihd_ros.analysis.lag import estimate_lag
    t = np.arange(20000) * 1e-3
    reference = np.sin(2 * t) + np.sin(0.7 * t)
    delayed = np.sin(2 * (t - 0.137)) + np.sin(0.7 * (t - 0.137))
    assert estimate_lag(delayed, reference, 1e-3) == pytest.approx(0.137, abs=2e-4)


def test_figures(replayed) -> None:
    """Issue 9 #7: figures of several joints say joints; one joint's carry its name."""
    figures = sorted(p.name for p in (replayed[0] / 'figures').iterdir())
    assert figures == ['errors_winch_1.png', 'fig4_joints_1-4.png', 'fig5_joints_5-8.png',
                       'fig6_winch_1.png', 'fig7_winch_1_backward_difference.png']
    assert all((replayed[0] / 'figures' / f).read_bytes()[:4] == b'\x89PNG' for f in figures)


def test_csv(replayed) -> None:
    out, y, stamps, _ = replayed
    with open(out / 'estimates.csv') as csv:
        header = csv.readline().strip().split(',')
        rows = [line.split(',', 2)[:2] for line in csv]
    assert header[0] == 'stamp_ns' and header[1] == 'winch_1.sihd2.position'
    # Issue 9 #7: every stamp exact (through a float64, 1e6-ns steps at 1.7e18 ns are not).
    assert [int(r[0]) for r in rows] == stamps.tolist()
    assert float(rows[0][1]) == y[0, 0]


def test_faulty_bag_completes_and_reports_its_faults(faulty_bag, tmp_path) -> None:
    out = tmp_path / 'faulty_out'
    assert main([str(faulty_bag), '--out', str(out), '--no-plots', '--window', '5', '7']) == 0
    report = json.loads((out / 'report.json').read_text())
    info = report['input']
    assert info['gaps'] > 100  # 1 % of the samples dropped
    assert info['rejected']['non_finite_position'] > 100
    assert info['stamp_jitter_s'] > 1e-5
    assert not (out / 'figures').exists()
    sigma = report['joints']['winch_3']['sigma']['velocity']
    assert all(np.isfinite(v) for v in sigma.values())
    # Like the node, a message lists only the joints it updated (NaN samples skipped).
    estimates = read_topic(out / 'estimates', '/sihd_node/joint_estimates')
    partial = [m for _, m in estimates if len(m.joint_names) < 8]
    assert len(estimates) == info['samples'] and partial
    assert all(len(m.points[0].accelerations) == len(m.joint_names) for m in partial)
    assert all(np.isfinite(m.points[0].velocities).all() for m in partial)


@pytest.mark.parametrize('make, message', [
    (lambda d: d / 'missing', 'no such bag'),
    (lambda d: (d / 'junk.mcap').write_bytes(b'x' * 500) and d / 'junk.mcap', 'junk.mcap'),
])
def test_unreadable_bags_exit_non_zero_and_leave_nothing(tmp_path, capsys, make,
                                                         message) -> None:
    bag = make(tmp_path)
    assert main([str(bag), '--out', str(tmp_path / 'out')]) == 1
    assert message in capsys.readouterr().err
    assert not (tmp_path / 'out').exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith('.out')]


def test_truncated_bag_missing_topic_bad_yaml_and_joints(paper_bag, tmp_path, capsys) -> None:
    truncated = tmp_path / 'truncated'
    truncated.mkdir()
    for item in paper_bag.iterdir():
        data = item.read_bytes()
        (truncated / ('truncated.mcap' if item.suffix == '.mcap' else item.name)).write_bytes(
            data[:len(data) // 3] if item.suffix == '.mcap' else data.replace(
                b'paper.mcap', b'truncated.mcap'))
    yaml_bad = tmp_path / 'bad.yaml'
    yaml_bad.write_text('sihd_node:\n  ros__parameters:\n    lambda_1: -1.0\n')
    yaml_joints = tmp_path / 'joints.yaml'
    yaml_joints.write_text('sihd_node:\n  ros__parameters:\n    joint_names: [elbow]\n')
    cases = [([str(paper_bag), '--topic', '/nope'], 'no topic /nope'),
             ([str(paper_bag), '--params', str(yaml_bad)], 'bad.yaml: lambda_1 = -1.0'),
             ([str(paper_bag), '--params', str(yaml_joints)], 'no sample of the configured')]
    for arguments, message in cases:
        out = tmp_path / 'out'
        assert main(arguments + ['--out', str(out), '--no-plots']) == 1, arguments
        assert message in capsys.readouterr().err
        assert not out.exists()
    # A recorder killed a third of the way: what it wrote is replayed, and the report says so.
    out = tmp_path / 'recovered'
    assert main([str(truncated), '--out', str(out), '--no-plots']) == 0
    assert f'warning: bag {truncated}: truncated_bag: recovered ' in capsys.readouterr().err
    report = json.loads((out / 'report.json').read_text())
    (warning,) = [w for w in report['warnings'] if w['code'] == 'truncated_bag']
    assert f'recovered {report["input"]["messages"]} messages of /joint_states' in (
        warning['message'])
    assert 'truncated.mcap ends at byte' in warning['message']
    assert report['input']['messages'] > 0


def test_existing_output_needs_force(paper_bag, tmp_path, capsys) -> None:
    out = tmp_path / 'exists'
    out.mkdir()
    assert main([str(paper_bag), '--out', str(out), '--no-plots']) == 1
    assert 'pass --force' in capsys.readouterr().err
