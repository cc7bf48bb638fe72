"""The auto-tuner's state machine, with a stand-in for the tuning process (no ROS)."""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Optional

import numpy as np
import pytest
from sihd_ros.autotune.job import TuningJob, TuningResult, verdict
from sihd_ros.autotune.judged import unjudged
from sihd_ros.autotune.machine import AutoTuner, AutoTuneSettings, default_output, Phase
from sihd_ros.estimator.settings import SETTINGS
from sihd_ros.tune.report import HeldOutCheck
import yaml

NAMES = ('a', 'b')
RATE = 100.0
RUNNING = {s.name: s.default for s in SETTINGS}
TUNED = {'lambda_1': 300.0, 'theta_1': 0.5}


@dataclass
class FakeTuning:
    """A tuning that ends with ``result`` once ``done`` (and writes tuned.yaml then)."""

    job: TuningJob
    result: TuningResult
    values: dict[str, Any]
    done: bool = False
    stopped: bool = False
    elapsed: float = 0.0

    def poll(self) -> Optional[TuningResult]:
        if not self.done:
            return None
        node = {**{k: v for k, v in RUNNING.items() if not k.startswith('auto_tune.')},
                **self.values}
        self.job.output.mkdir(parents=True, exist_ok=True)
        (self.job.output / 'tuned.yaml').write_text(yaml.safe_dump(
            {'/**': {'ros__parameters': node}}))
        return self.result

    def stop(self) -> None:
        self.stopped = True


class Harness:
    """An AutoTuner fed a synthetic window, with a clock and a launcher it controls."""

    def __init__(self, tmp_path: Path, result: TuningResult = TuningResult(
            better=True, ratio=0.2, judged=('velocity', 'acceleration')),
            values: Optional[dict[str, Any]] = None, **settings: Any) -> None:
        self.now = 0.0
        self.tunings: list[FakeTuning] = []
        self.result, self.values = result, dict(TUNED if values is None else values)
        options = {'mode': 'apply', 'seconds': 4.0, 'max_rate': RATE, 'output': tmp_path / 'out'}
        options.update(settings)
        self.tuner = AutoTuner(AutoTuneSettings(**options), (NAMES, 8.0), self.launch,
                               lambda: self.now)
        self.stamp = 0

    def launch(self, job: TuningJob) -> FakeTuning:
        self.tunings.append(FakeTuning(job, self.result, self.values))
        return self.tunings[-1]

    def feed(self, seconds: float, moving: bool = True) -> None:
        rng = np.random.default_rng(self.stamp)
        for _ in range(int(seconds * RATE)):
            self.stamp += int(1e9 / RATE)
            t = self.stamp * 1e-9
            angles = (np.array([np.sin(t), 2 * np.cos(t)]) if moving else np.zeros(2))
            self.tuner.add(self.stamp, angles + 1e-4 * rng.standard_normal(2))
            self.now = t

    def step(self, running: dict[str, Any] = RUNNING) -> Any:
        self.now += 1.0
        return self.tuner.step(running)


def test_it_collects_then_tunes_once_on_the_latest_window_and_applies(tmp_path) -> None:
    h = Harness(tmp_path)
    h.feed(2.0)
    assert h.step() is None and h.tuner.status.phase is Phase.COLLECTING
    assert '1.99 of 4 s' in h.tuner.status.message
    h.feed(5.0)
    assert h.step() is None and h.tuner.status.phase is Phase.TUNING
    job = h.tunings[0].job
    assert job.stamps_ns[-1] == h.stamp and job.stamps_ns.size == 401  # the latest 4 s
    assert job.values == RUNNING
    assert h.step() is None  # still tuning: the step does not wait
    h.tunings[0].done = True
    proposal = h.step()
    assert proposal is not None and proposal.values == TUNED  # only what changed
    h.feed(0.5)
    h.tuner.applied(proposal)
    status = h.tuner.status
    assert status.phase is Phase.APPLIED and status.values['last_held_out_ratio'] == 0.2
    assert h.tuner.switched_after == h.stamp
    h.feed(10.0)
    for _ in range(5):
        assert h.step() is None
    assert len(h.tunings) == 1  # once (auto_tune.retune_period 0)


def test_it_retunes_after_the_retune_period(tmp_path) -> None:
    h = Harness(tmp_path, retune_period=20.0)
    h.feed(5.0)
    h.step()
    h.tunings[0].done = True
    h.tuner.applied(h.step())
    h.feed(10.0)
    h.step()
    assert len(h.tunings) == 1
    h.feed(15.0)
    h.step()
    assert len(h.tunings) == 2


def test_a_robot_at_rest_is_waited_for(tmp_path) -> None:
    h = Harness(tmp_path)
    h.feed(6.0, moving=False)
    for _ in range(3):
        h.step()
    assert h.tuner.status.phase is Phase.WAITING and not h.tunings
    assert 'σ' in h.tuner.status.message
    h.feed(6.0)  # it moves: the next check starts a tuning
    h.step()
    assert h.tuner.status.phase is Phase.TUNING


@pytest.mark.parametrize('result, values, settings, phase, words', [
    (TuningResult(better=False, ratio=1.3, judged=('velocity', 'acceleration')), TUNED, {},
     Phase.KEPT, 'did not beat the running one (1.3×'),
    (TuningResult(better=True, ratio=0.5, judged=('velocity',)), {'lambda_3': 100.0}, {},
     Phase.KEPT, 'refused: lambda_3 would change the acceleration estimate'),
    (TuningResult(better=True, ratio=0.5, judged=('velocity', 'acceleration')), {}, {},
     Phase.KEPT, 'the tuned set is the running one'),
    (TuningResult(better=True, ratio=0.5, judged=('velocity', 'acceleration')), TUNED,
     {'mode': 'suggest'}, Phase.SUGGESTED, 'not applied (auto_tune.mode suggest)'),
    (TuningResult(error='boom'), TUNED, {}, Phase.FAILED, 'boom; the running set is kept'),
    (TuningResult(error='x: no joint can be scored', no_motion=True), TUNED, {},
     Phase.WAITING, 'the tuner scores no joint'),
])
def test_what_it_does_not_apply_it_says(tmp_path, result, values, settings, phase,
                                        words) -> None:
    h = Harness(tmp_path, result, values, **settings)
    h.feed(5.0)
    h.step()
    h.tunings[0].done = True
    assert h.step() is None
    assert h.tuner.status.phase is phase and words in h.tuner.status.message


def test_a_tuner_that_found_no_motion_tries_again_on_a_renewed_window(tmp_path) -> None:
    h = Harness(tmp_path, TuningResult(error='no joint can be scored', no_motion=True))
    h.feed(5.0)
    h.step()
    h.tunings[0].done = True
    h.step()
    h.step()
    assert len(h.tunings) == 1
    h.feed(5.0)  # auto_tune.seconds of new input
    h.step()
    assert len(h.tunings) == 2


def test_a_change_of_the_parameters_while_it_tuned_keeps_them(tmp_path) -> None:
    h = Harness(tmp_path)
    h.feed(5.0)
    h.step()
    h.tunings[0].done = True
    assert h.step({**RUNNING, 'alpha': 0.9}) is None
    assert h.tuner.status.phase is Phase.KEPT and 'changed while it tuned' in (
        h.tuner.status.message)


def test_a_tuning_out_of_time_is_stopped_and_the_set_kept(tmp_path) -> None:
    h = Harness(tmp_path, timeout=30.0)
    h.feed(5.0)
    h.step()
    h.tunings[0].elapsed = 31.0
    assert h.step() is None
    assert h.tunings[0].stopped and h.tuner.status.phase is Phase.FAILED
    assert 'auto_tune.timeout' in h.tuner.status.message


def test_the_service_request_and_shutdown(tmp_path) -> None:
    h = Harness(tmp_path, mode='off')
    assert h.tuner.request(RUNNING) == (False, 'auto_tune.mode is off: set it to suggest '
                                               'or apply')
    h.tuner.configure(replace(h.tuner.settings, mode='apply'), (NAMES, 8.0))
    assert h.tuner.request(RUNNING) == (False, 'no input yet')
    h.feed(1.0)  # short and all: tuned now, on what there is
    started, message = h.tuner.request(RUNNING)
    assert started and 'tuning' in message and h.tunings[0].job.stamps_ns.size == 100
    assert not h.tuner.request(RUNNING)[0]  # one at a time
    h.tuner.close()
    assert h.tunings[0].stopped


def test_new_joints_start_the_window_again(tmp_path) -> None:
    h = Harness(tmp_path)
    h.feed(3.0)
    h.tuner.configure(h.tuner.settings, (('a', 'b', 'c'), 8.0))
    assert h.tuner.window is not None and h.tuner.window.count == 0
    assert h.tuner.window.joints == 3


def test_the_default_output_is_under_ros_home(monkeypatch, tmp_path) -> None:
    monkeypatch.setenv('ROS_HOME', str(tmp_path))
    assert default_output('est2') == tmp_path / 'sihd_tune' / 'est2'
    values = {**RUNNING, 'auto_tune.output': ''}
    assert AutoTuneSettings.from_values(values, 'n').output == tmp_path / 'sihd_tune' / 'n'


def test_stage_2_changes_need_a_judged_acceleration() -> None:
    assert unjudged(['lambda_3', 'lambda_1'], ('velocity',)) == ['lambda_1', 'lambda_3']
    assert unjudged(['lambda_3', 'lambda_1'], ('velocity', 'acceleration')) == []
    assert unjudged(['lambda_3'], ('acceleration',)) == []


def test_the_verdict_reads_the_written_estimator() -> None:
    decision = HeldOutCheck('tuned', True, ('velocity',),
                            {'paper': 1.0, 'tuned': 0.4, 'kalman': 1.2}, {})
    assert verdict(decision, 'sihd2') == (True, 0.4)
    assert verdict(decision, 'kalman') == (False, 1.2)
    assert verdict(replace(decision, judged=False), 'sihd2') == (False, None)


def test_a_node_running_the_kalman_filter_keeps_it(tmp_path) -> None:
    """The held-out base is the SIHD-2 set: it did not judge against the running Kalman filter."""
    h = Harness(tmp_path)
    h.feed(5.0)
    kalman = {**RUNNING, 'estimator': 'kalman'}
    h.step(kalman)
    h.tunings[0].done = True
    assert h.step(kalman) is None
    status = h.tuner.status
    assert status.phase is Phase.KEPT and 'runs the Kalman filter' in status.message


def test_the_status_gives_the_last_tuning_s_duration(tmp_path) -> None:
    h = Harness(tmp_path)
    assert np.isnan(h.tuner.status.values['tuning_s'])
    h.feed(5.0)
    h.step()
    h.tunings[0].elapsed = 12.5
    assert h.tuner.status.values['tuning_s'] == 12.5  # under way
    h.tunings[0].done = True
    h.tuner.applied(h.step())
    assert h.tuner.status.values['tuning_s'] == 12.5  # the last one's, once applied


def test_a_reset_starts_the_window_again(tmp_path) -> None:
    h = Harness(tmp_path)
    h.feed(5.0)
    h.tuner.restart_window('~/reset')
    assert h.tuner.recent(10.0) is None
    assert h.tuner.status.phase is Phase.COLLECTING and '~/reset' in h.tuner.status.message
    h.feed(2.0)
    assert h.step() is None and not h.tunings  # 2 of 4 s: it collects again
    h.feed(3.0)
    h.step()
    assert len(h.tunings) == 1  # a full window again
