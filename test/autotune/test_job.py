"""The tuning process itself: spawned, reports failures, stops on request."""

from __future__ import annotations

import os
import time

import numpy as np
import pytest
from sihd_ros.autotune.job import LOG_NAME, TuningJob, TuningProcess
from sihd_ros.estimator.settings import SETTINGS

VALUES = {s.name: s.default for s in SETTINGS}


def job_at_rest(tmp_path, seconds: float = 5.0) -> TuningJob:
    stamps = np.arange(1, int(seconds * 200) + 1, dtype=np.int64) * 5_000_000
    rng = np.random.default_rng(0)
    angles = 1e-3 * rng.standard_normal((stamps.size, 8))
    return TuningJob(stamps, angles, VALUES, tmp_path / 'out', trials=2, niceness=0)


def wait(tuning: TuningProcess, timeout: float):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        result = tuning.poll()
        if result is not None:
            return result
        time.sleep(0.1)
    raise AssertionError('the tuning process did not end')


def test_a_window_at_rest_is_reported_as_no_motion_and_writes_nothing_else(tmp_path) -> None:
    tuning = TuningProcess(job_at_rest(tmp_path))
    try:
        result = wait(tuning, 120.0)
    finally:
        tuning.stop()
    assert result.no_motion and 'no joint can be scored' in result.error
    assert sorted(p.name for p in (tmp_path / 'out').iterdir()) == [LOG_NAME]
    assert 'BagError' in (tmp_path / 'out' / LOG_NAME).read_text()  # its traceback


def test_a_stopped_tuning_leaves_no_process(tmp_path) -> None:
    tuning = TuningProcess(job_at_rest(tmp_path, 60.0))
    time.sleep(1.0)
    tuning.stop()
    with pytest.raises(ProcessLookupError):  # ended and reaped: no such process
        os.kill(tuning.pid, 0)


def test_a_tuning_out_of_memory_is_reported(tmp_path) -> None:
    from dataclasses import replace
    tuning = TuningProcess(replace(job_at_rest(tmp_path), memory_mb=300))
    try:
        result = wait(tuning, 120.0)
    finally:
        tuning.stop()
    assert 'auto_tune.memory_mb = 300' in result.error and not result.better, result
    assert not (tmp_path / 'out' / 'tuned.yaml').exists()
