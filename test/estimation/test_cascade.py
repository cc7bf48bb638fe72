"""The SIHD-2 cascade kernel against a literal reference, and its algebraic facts."""

from __future__ import annotations

import os
import subprocess
import sys

from bench.reference import cascade_reference, sihd2_stage
import numpy as np
import pytest

from sihd_ros.estimation import (backward_difference, batch_cascade, Cascade, CascadeParams,
                                 StageParams)
from sihd_ros.estimation.compiled import jit_enabled
from sihd_ros.estimation.kernel import sihd2_step

H = 1e-3


def relative_difference(a: np.ndarray, b: np.ndarray) -> float:
    """Max absolute difference relative to the reference's magnitude."""
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


def motion_signal(rng: np.random.Generator, n: int = 6000) -> np.ndarray:
    """Smooth motion with noise, an abrupt stop and a large encoder offset."""
    t = np.arange(n) * H
    motion = 2.0 * np.sin(1.3 * t) + 0.5 * t ** 2
    stop = int(n * 0.6)
    motion[stop:] = motion[stop]
    return 400.0 + motion + 3e-4 * rng.standard_normal(n)


def random_params(rng: np.random.Generator) -> CascadeParams:
    """Parameters spread around the paper's (gains 50 … 2000, any θ and α)."""
    def stage() -> StageParams:
        return StageParams(*(10 ** rng.uniform(1.7, 3.3, 2)),
                           *rng.uniform(0.0, 0.999, 2))
    return CascadeParams(alpha=rng.uniform(0.5, 0.99), mu=10 ** rng.uniform(-0.5, 0.5),
                         velocity=stage(), acceleration=stage())


@pytest.mark.cpu_sensitive
@pytest.mark.parametrize('seed', range(12))
def test_kernel_matches_reference(seed: int) -> None:
    rng = np.random.default_rng(seed)
    params = CascadeParams.paper() if seed == 0 else random_params(rng)
    y = motion_signal(rng)
    h = H * (1 + 0.2 * rng.uniform(-1, 1, y.size)) if seed % 2 else H
    fast = batch_cascade(y, h, params)
    slow = cascade_reference(y, h, params)
    for got, want in zip((fast.position, fast.velocity, fast.acceleration), slow):
        assert np.all(np.isfinite(got))
        assert relative_difference(got, want) <= 1e-8


@pytest.mark.cpu_sensitive
def test_streaming_equals_batch_bit_for_bit() -> None:
    rng = np.random.default_rng(1)
    y = np.stack([motion_signal(rng, 3000) for _ in range(8)], axis=1)
    y[100, 3] = np.nan
    batch = batch_cascade(y, H)
    stream = Cascade(CascadeParams.paper(), 8, H)
    rows = [stream.step(row) for row in y]
    for name in ('position', 'velocity', 'acceleration'):
        streamed = np.array([getattr(r, name) for r in rows])
        np.testing.assert_array_equal(streamed, getattr(batch, name))


def test_blocks_continue_the_state() -> None:
    rng = np.random.default_rng(2)
    y = np.stack([motion_signal(rng, 2000) for _ in range(3)], axis=1)
    whole = batch_cascade(y, H)
    blocks = Cascade(CascadeParams.paper(), 3, H)
    parts = [blocks.run(y[:700]), blocks.run(y[700:701]), blocks.run(y[701:])]
    np.testing.assert_array_equal(
        np.concatenate([p.acceleration for p in parts]), whole.acceleration)


def test_first_domain_correction_is_one_minus_theta_times_error() -> None:
    stage = StageParams(210.0, 210.0, 0.9, 0.9)
    for e in (1e-6, -3e-4, 2e-2):
        z1, z2 = 1.0, 0.3
        new_z1, new_z2, inside = sihd2_step(z1 + e, z1, z2, H, 0.95, 1.0, 210.0,
                                            210.0, 0.9, 0.9)
        assert inside
        assert new_z1 - z1 - H * new_z2 == pytest.approx((1 - 0.9) * e, rel=1e-9)
        ref_z1, ref_z2 = sihd2_stage(z1 + e, z1, z2, H, 0.95, 1.0, stage)
        assert (new_z1, new_z2) == pytest.approx((ref_z1, ref_z2), rel=1e-12)


def test_second_domain_correction_is_one_minus_theta_times_error_over_h() -> None:
    # α = 0.5 makes SD' reachable: (1-θb)|e| < λb μ² h².
    e = 1e-8
    _, new_z2, inside = sihd2_step(e, 0.0, 0.0, H, 0.5, 1.0, 10.0, 500.0, 0.2, 0.5)
    assert inside
    assert new_z2 == pytest.approx((1 - 0.5) * e / H, rel=1e-12)


def test_zero_error_gives_zero_corrections() -> None:
    z1, z2, inside = sihd2_step(2.0, 2.0, 0.5, H, 0.95, 1.0, 210.0, 210.0, 0.9, 0.9)
    assert (z1, z2, inside) == (2.0 + H * 0.5, 0.5, True)
    flat = batch_cascade(np.full(500, 7.0), H)
    np.testing.assert_array_equal(flat.position, 7.0)
    np.testing.assert_array_equal(flat.velocity, 0.0)
    np.testing.assert_array_equal(flat.acceleration, 0.0)


def test_ramp_gives_its_slope_and_zero_acceleration() -> None:
    t = np.arange(50000) * H
    est = batch_cascade(100.0 + 1.7 * t, H)
    settled = slice(40000, None)
    np.testing.assert_allclose(est.velocity[settled], 1.7, rtol=1e-6)
    np.testing.assert_allclose(est.acceleration[settled], 0.0, atol=1e-5)


def test_parabola_gives_its_constant_acceleration() -> None:
    t = np.arange(30000) * H
    est = batch_cascade(-50.0 + 0.2 * t + 0.5 * 0.8 * t ** 2, H)
    settled = slice(25000, None)
    np.testing.assert_allclose(est.acceleration[settled], 0.8, rtol=1e-4)


def test_paper_parameters_filter_noise_like_table_1() -> None:
    rng = np.random.default_rng(3)
    y = 250.0 + 3e-4 * rng.standard_normal((40000, 2))
    sihd = batch_cascade(y, H)
    bd = backward_difference(y, H)
    window = slice(20000, None)
    for j in range(2):
        ratio_v = np.std(sihd.velocity[window, j]) / np.std(bd.velocity[window, j])
        ratio_a = (np.std(sihd.acceleration[window, j])
                   / np.std(bd.acceleration[window, j]))
        assert ratio_v <= 1 / 100
        assert ratio_a <= 1 / 1000


def test_first_sample_initialises_and_reset_restarts() -> None:
    estimator = Cascade(CascadeParams.paper(), 2, H)
    first = estimator.step([3.0, np.nan])
    assert first.position[0] == 3.0 and first.velocity[0] == 0.0
    assert np.isnan(first.position[1])
    assert list(estimator.initialised) == [True, False]
    estimator.step([3.1, 5.0])
    estimator.reset([0], position=10.0, velocity=2.0)
    np.testing.assert_array_equal(estimator.state[0], [10.0, 2.0, 2.0, 0.0])
    estimator.reset()
    again = estimator.step([-1.0, 4.0])
    np.testing.assert_array_equal(again.position, [-1.0, 4.0])
    np.testing.assert_array_equal(again.velocity, [0.0, 0.0])


def test_params_change_takes_effect_from_next_sample() -> None:
    y = 1.0 + 0.001 * np.arange(200)
    estimator = Cascade(CascadeParams.paper(), 1, H)
    estimator.run(y[:100, None])
    estimator.params = CascadeParams.paper(theta_1=0.5)
    tail = estimator.run(y[100:, None])
    reference = Cascade(CascadeParams.paper(), 1, H)
    reference.run(y[:100, None])
    assert not np.array_equal(tail.velocity, reference.run(y[100:, None]).velocity)


def test_bad_steps_are_refused() -> None:
    with pytest.raises(ValueError, match='positive'):
        batch_cascade(np.zeros(10), np.r_[np.nan, np.ones(8) * H, 0.0])
    with pytest.raises(ValueError, match='does not fit'):
        batch_cascade(np.zeros((10, 2)), np.ones(3))
    estimator = Cascade(CascadeParams.paper(), 1)
    estimator.step([0.0], h=-1.0)  # first sample: h unused
    with pytest.raises(ValueError, match='positive'):
        estimator.step([0.0], h=-1.0)


@pytest.mark.cpu_sensitive
@pytest.mark.skipif(not jit_enabled(), reason='numba not installed')
def test_interpreted_kernel_matches_compiled() -> None:
    """The same source without numba (NUMBA_DISABLE_JIT=1) gives the same numbers."""
    rng = np.random.default_rng(4)
    y = np.stack([motion_signal(rng, 1500) for _ in range(2)], axis=1)
    code = ('import sys, numpy as np\n'
            'from sihd_ros.estimation import batch_cascade\n'
            'from sihd_ros.estimation.compiled import jit_enabled\n'
            'assert not jit_enabled()\n'
            'y = np.load(sys.argv[1])\n'
            'e = batch_cascade(y, 1e-3)\n'
            'np.save(sys.argv[1], np.stack([e.position, e.velocity, e.acceleration]))\n')
    path = os.path.join(os.environ.get('TMPDIR', '/tmp'), f'sihd_nojit_{os.getpid()}.npy')
    np.save(path, y)
    try:
        subprocess.run([sys.executable, '-c', code, path], check=True,
                       env={**os.environ, 'NUMBA_DISABLE_JIT': '1'}, timeout=300)
        interpreted = np.load(path)
    finally:
        os.remove(path)
    compiled = batch_cascade(y, H)
    for got, want in zip(interpreted, (compiled.position, compiled.velocity,
                                       compiled.acceleration)):
        assert relative_difference(got, want) <= 1e-12


def test_reference_stage_takes_numpy_scalars() -> None:
    """Issue 9 #8: ``sign`` of a numpy float64 subtracted numpy booleans (TypeError)."""
    stage = CascadeParams.paper().velocity
    want = sihd2_stage(1.25, 1.0, 0.5, H, 0.95, 1.0, stage)
    got = sihd2_stage(np.float64(1.25), np.float64(1.0), np.float64(0.5), np.float64(H),
                      np.float64(0.95), np.float64(1.0), stage)
    assert got == want
    assert sihd2_stage(np.float64(-1.0), np.float64(-1.0), 0.0, H, 0.95, 1.0, stage) == (
        -1.0, 0.0)


def test_retune_re_anchors_each_stage_where_the_gains_change() -> None:
    """Stage 1 z1 = last input + h·z2, stage 2 z1 = stage-1 z2 + h·z2; z2s kept."""
    rng = np.random.default_rng(3)
    y = motion_signal(rng, 600)[:, None] + np.array([[0.0, 1.0, 2.0]])
    y[-1, 2] = np.nan  # joint 2 skips the last sample: its last input is the one before
    estimator = Cascade(CascadeParams.paper(), 4, H)  # joint 3: no sample yet
    estimator.run(np.hstack([y, np.full((600, 1), np.nan)]))
    before = estimator.state
    last = np.array([y[-1, 0], y[-1, 1], y[-2, 2]])
    estimator.retune(CascadeParams.paper())  # the same gains: the state as it is
    np.testing.assert_array_equal(estimator.state, before)
    stronger = CascadeParams.paper(lambda_2=6.7e5, theta_2=0.1)
    estimator.retune(stronger)
    assert estimator.params == stronger
    after = estimator.state
    np.testing.assert_array_equal(after[:3, 0], last + H * before[:3, 1])
    np.testing.assert_array_equal(after[:3, 2], before[:3, 1] + H * before[:3, 3])
    np.testing.assert_array_equal(after[:, [1, 3]], before[:, [1, 3]])
    np.testing.assert_array_equal(after[3], before[3])  # waiting for its first sample
    assert (np.abs(after[:3, 0] - before[:3, 0]) > 0).all()  # eq. 32's stage 1 lags
    estimator.reset([0], position=5.0)  # a reset forgets the last input: nothing to anchor to
    estimator.retune(CascadeParams.paper())
    assert estimator.state[0, 0] == 5.0
