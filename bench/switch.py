"""Run-time switches on moving joints: bumpless (each joint's state carried) vs a cold restart.

Simulated 8-joint recordings (exact truth), at 1 kHz and 100 Hz, fast
reversals (0.4 s moves) and the paper-like run: SIHD-2 eq. 32 -> Kalman
(bandwidth 30 rad/s) -> Kalman at 60 rad/s -> SIHD-2, each switch in the middle
of a move. Printed per switch: the fastest joint's speed there, the velocity
RMSE against the truth over the first 0.5 s after it (all joints pooled) for
the bumpless switch, for a cold restart (every joint starting again from its
next sample, as before) and for the target filter that ran from the start
(settled), and the largest step of the velocity estimate at the switch.
"""

from __future__ import annotations

from typing import Any, Callable, Sequence

import numpy as np

from sihd_ros.estimator.registry import KALMAN, SIHD2
from sihd_ros.estimator.settings import EstimatorConfig
from sihd_ros.estimator.winch import WinchEstimator
from sihd_ros.sim.measurement import Measurement
from sihd_ros.sim.recording import JOINT_NAMES, Recording, simulate
from sihd_ros.sim.scenarios import paper, reversals
from sihd_ros.sim.trajectory import Trajectory

#: Seconds after a switch over which its error is measured.
WINDOW = 0.5
#: The simulator's angle noise on the output shaft (rad²): the Kalman r.
ANGLE_VARIANCE = (Measurement().noise_std / 8.0) ** 2
#: Switch instants (s), each in the middle of a move, per scenario.
SWITCHES = {'reversals': (3.6, 6.0, 8.4), 'paper': (6.5, 16.5, 22.5)}
SCENARIOS: dict[str, Callable[[], Trajectory]] = {'reversals': reversals, 'paper': paper}


def kalman(bandwidth: float, step: float) -> dict[str, Any]:
    """Return the settings of the Kalman filter of ``bandwidth`` (rad/s) at ``step`` (s)."""
    return {'estimator': KALMAN.name, 'kalman.angle_variance': ANGLE_VARIANCE,
            'kalman.jerk_density': bandwidth ** 6 * ANGLE_VARIANCE * step}


def velocity(recording: Recording, configs: Sequence[dict[str, Any]], rows: Sequence[int],
             cold: bool) -> np.ndarray:
    """Return (T, J) velocity estimates, switching to ``configs[i + 1]`` at ``rows[i]``."""
    estimator = WinchEstimator(EstimatorConfig.from_values(configs[0]))
    edges = [0, *rows, recording.stamps_ns.size]
    parts = []
    for i, (start, stop) in enumerate(zip(edges[:-1], edges[1:])):
        if i:
            config = EstimatorConfig.from_values(configs[i])
            if cold:
                estimator = WinchEstimator(config)
            else:
                estimator.reconfigure(config)
        parts.append(estimator.process(recording.stamps_ns[start:stop],
                                       recording.encoder[start:stop]).estimate.velocity)
    return np.concatenate(parts)


def rmse(estimate: np.ndarray, truth: np.ndarray) -> float:
    """Root mean square over the finite samples."""
    return float(np.sqrt(np.nanmean((estimate - truth) ** 2)))


def case(scenario: str, step: float) -> None:
    """Print the switches of one recording."""
    recording = simulate(SCENARIOS[scenario](), Measurement(sample_period=step), seed=5)
    base = {'joint_names': list(JOINT_NAMES), 'sample_period': step,
            'max_gap': max(0.05, 5 * step)}
    configs = [dict(base, estimator=SIHD2.name), dict(base, **kalman(30.0, step)),
               dict(base, **kalman(60.0, step)), dict(base, estimator=SIHD2.name)]
    seconds = (recording.stamps_ns - recording.stamps_ns[0]) * 1e-9
    rows = [int(np.searchsorted(seconds, t)) for t in SWITCHES[scenario]]
    bumpless = velocity(recording, configs, rows, cold=False)
    cold = velocity(recording, configs, rows, cold=True)
    names = ['SIHD-2 -> Kalman 30 rad/s', 'Kalman 30 -> 60 rad/s', 'Kalman 60 rad/s -> SIHD-2']
    for i, row in enumerate(rows):
        window = slice(row, int(np.searchsorted(seconds, seconds[row] + WINDOW)))
        settled = velocity(recording, [configs[i + 1]], [], cold=False)
        truth = recording.velocity[window]
        jumps = [float(np.nanmax(np.abs(v[row] - v[row - 1]))) for v in (bumpless, cold)]
        print(f'| {scenario} | {1 / step:.0f} Hz | {names[i]} | '
              f'{np.abs(recording.velocity[row]).max():.1f} | '
              f'{rmse(bumpless[window], truth):.3g} | {rmse(cold[window], truth):.3g} | '
              f'{rmse(settled[window], truth):.3g} | {jumps[0]:.3g} | {jumps[1]:.3g} |')


def main() -> None:
    """Print the table."""
    print(f'velocity RMSE (rad/s) against the truth over the first {WINDOW} s after each '
          "switch, 8 joints pooled; jump: largest change of a joint's velocity estimate "
          'at the switch sample (rad/s)')
    print('| run | rate | switch | speed there (rad/s) | bumpless | cold restart | '
          'target settled | jump bumpless | jump cold |')
    print('|---|---|---|---|---|---|---|---|---|')
    for scenario in SCENARIOS:
        for step in (0.001, 0.01):
            case(scenario, step)


if __name__ == '__main__':
    main()
