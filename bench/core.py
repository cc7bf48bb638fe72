"""Estimation-core figures: cascade throughput, step latency, Diop cost.

Each target is a ratio or a rate measured in this one run, on one core.
"""

from __future__ import annotations

import time

from bench.reference import cascade_reference, diop_reference
import numpy as np

from sihd_ros.estimation import Cascade, CascadeParams, diop_uniform

H = 1e-3


def best_of(function, repeat: int = 3) -> float:
    """Return the shortest wall time of ``repeat`` calls."""
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return min(times)


def signal(n: int, joints: int) -> np.ndarray:
    """CRAFT-like angles: slow motion, noise, offsets of hundreds of radians."""
    rng = np.random.default_rng(0)
    t = np.arange(n)[:, None] * H
    phase = rng.uniform(0, 6, joints)
    return (300 + 40 * np.sin(0.2 * t + phase) + 3e-4 * rng.standard_normal((n, joints)))


def main() -> None:
    """Print the core benchmark figures."""
    params = CascadeParams.paper()
    joints = 8
    y = signal(600_000, joints)  # 10 min of CRAFT: 4.8 M joint-samples
    estimator = Cascade(params, joints, H)
    estimator.run(y[:10])
    batch = best_of(lambda: Cascade(params, joints, H).run(y))
    rate = y.size / batch
    reference_n = 20_000
    reference = best_of(lambda: cascade_reference(y[:reference_n, 0], H, params), 1)
    reference_rate = reference_n / reference
    print(f'cascade batch, 8 joints: {rate / 1e6:.1f} M joint-samples/s '
          f'(target >= 10); one hour of CRAFT (28.8 M) in {28.8e6 / rate:.2f} s '
          f'(target < 3); scalar reference {reference_rate / 1e3:.0f} k/s, '
          f'ratio {rate / reference_rate:.0f}x')

    step_times = np.empty(20_000)
    row = y[0]
    for i in range(2000):
        estimator.step(row)
    for i in range(step_times.size):
        start = time.perf_counter()
        estimator.step(y[i])
        step_times[i] = time.perf_counter() - start
    print(f'Cascade.step, 8 joints: median {np.median(step_times) * 1e6:.1f} us, '
          f'p99 {np.percentile(step_times, 99) * 1e6:.1f} us (target median <= 20)')

    diop_uniform(y[:5000], H)
    diop_time = best_of(lambda: diop_uniform(y, H, window=2000, degree=4))
    per_million = diop_time / (y.size / 1e6)
    indices = np.linspace(1000, y.shape[0] - 1001, 200).astype(int)
    start = time.perf_counter()
    for index in indices:
        diop_reference(y[:, 0], H, int(index), 2000, 4, 'center')
    lstsq_per_sample = (time.perf_counter() - start) / indices.size
    print(f'diop w=2000 N=4, value+velocity+acceleration: {per_million:.3f} s per '
          f'M joint-samples (target <= 0.5); per-window lstsq '
          f'{lstsq_per_sample * 1e6:.0f} us/sample, ratio '
          f'{lstsq_per_sample * 1e6 / per_million:.0f}x')
