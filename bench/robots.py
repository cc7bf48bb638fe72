"""Other robots' recordings: what --skip-stale changes, and the cost of Diop on uneven steps.

The stale bag is the simulated paper run published at 400 Hz by a driver whose
encoder updates at 100 Hz (three messages in four repeat the previous angles),
with the exact ground truth on every message's stamp.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
import tempfile

from bench.core import best_of, signal
import numpy as np

from sihd_ros.estimation import diop_uniform
from sihd_ros.estimation.diop import diop_resampled
from sihd_ros.estimator.settings import load_config
from sihd_ros.replay.bag import Outputs, replay_bag
from sihd_ros.sim.cli import write_recording
from sihd_ros.sim.measurement import Measurement
from sihd_ros.sim.recording import simulate
from sihd_ros.sim.scenarios import SCENARIOS

H = 1e-3


def stale_effect(root: Path) -> None:
    """Print the SIHD-2 errors against the truth with and without --skip-stale."""
    measurement = Measurement(sample_period=0.0025)
    recording = simulate(SCENARIOS['paper'](), measurement, 7)
    held = recording.encoder[np.arange(recording.stamps_ns.size) // 4 * 4]
    bag = root / 'stale'
    write_recording(replace(recording, encoder=held), bag, 0.0025, 400.0, 0.0)
    reports = {}
    for label, skip in (('used', False), ('skipped', True)):
        config, _ = load_config(None, [('skip_stale', skip)])
        reports[label] = replay_bag(bag, config, outputs=Outputs(root / label, plots=False)
                                    ).report.as_json()
    share = reports['used']['input']['stale_samples']['winch_1']['share']
    print(f'stale bag: 400 Hz messages, 100 Hz encoder, {share:.1%} of winch_1 samples '
          'repeat; SIHD-2 (paper parameters) over all 8 winches, median [min, max]:')
    for label, report in reports.items():
        joints = report['joints'].values()
        figures = {
            'velocity RMSE vs truth (rad/s)': [
                j['ground_truth_rmse']['velocity']['sihd2'] for j in joints],
            'acceleration RMSE vs truth (rad/s²)': [
                j['ground_truth_rmse']['acceleration']['sihd2'] for j in joints],
            'lag behind Diop (s)': [j['sihd2_vs_diop']['velocity']['lag_s'] for j in joints],
            'σ velocity in 29–31 s (rad/s)': [j['sigma']['velocity']['sihd2'] for j in joints],
        }
        text = '; '.join(f'{name} {np.median(v):.4g} [{min(v):.3g}, {max(v):.3g}]'
                         for name, v in figures.items())
        print(f'  stale samples {label}: {text}')


def diop_cost() -> None:
    """Print Diop's cost on uneven steps against the uniform FIR path."""
    y = signal(600_000, 8)
    rng = np.random.default_rng(1)
    seconds = np.cumsum(H * (1 + rng.uniform(-0.3, 0.3, y.shape[0])))
    uniform = best_of(lambda: diop_uniform(y, H, window=2000, degree=4))
    uneven = best_of(lambda: diop_resampled(seconds, y, H, window=2000, degree=4))
    per_million = 1e6 / y.size
    print(f'diop w=2000 N=4 on ±30 % jittered steps (resampled): {uneven * per_million:.3f} s '
          f'per M joint-samples; uniform path {uniform * per_million:.3f} s; ratio '
          f'{uneven / uniform:.2f}x')


def main() -> None:
    """Print the figures of this suite."""
    diop_cost()
    with tempfile.TemporaryDirectory() as root:
        stale_effect(Path(root))
