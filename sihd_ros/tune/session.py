"""One tuning run as a library function: recordings in, chosen sets, decision and report out.

:func:`tune` is what ``sihd_tune`` runs between parsing its options and
writing its files (:func:`write_outputs`); other tools call it the same way.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from datetime import datetime, timezone
import json
from pathlib import Path
import sys
import tempfile
from typing import Any, Optional, Sequence

import numpy as np

from sihd_ros.bags.reader import BagError
from sihd_ros.estimation.domains import MIN_INSIDE_SHARE
from sihd_ros.progress import progress_bar
from sihd_ros.report_warnings import print_warnings
from sihd_ros.settings import EstimatorConfig
from sihd_ros.tune.choices import OBJECTIVES, TuneOptions
from sihd_ros.tune.choose import choose_estimator, choose_set, decide, Decision, EstimatorChoice
from sihd_ros.tune.compare import BagResult, compare
from sihd_ros.tune.objectives import angle_variance, evaluate, Summary
from sihd_ros.tune.points import best_smoothing, pareto_front, Point, points
from sihd_ros.tune.recording import part, prepare, Recording
from sihd_ros.tune.report import build_report, markdown, tuned_yaml, warnings_of
from sihd_ros.tune.storage import StorageSpec
from sihd_ros.tune.trial import Task
from sihd_ros.tune.workers import run_workers
from sihd_ros.tune.usability import require_scorable

__all__ = ['Outcome', 'read_recordings', 'tune', 'write_outputs']

#: Kalman trials per SIHD-2 trial (one parameter to search, against eight), and the least.
KALMAN_SHARE = 0.25
KALMAN_TRIALS = 30


@dataclass(frozen=True)
class Outcome:
    """What one tuning run found.

    Attributes:
        config: The base configuration with the bags' joints.
        params: ``paper``, ``tuned`` (SIHD-2) and ``kalman`` parameters.
        written: The SIHD-2 set ``tuned.yaml`` carries (eq. 32 unless the tuned one won).
        report: The report (``report.json``'s content).
        every: Every finished trial per method.
        fronts: Their Pareto fronts.
        chosen: The chosen trial per method.
        paper_point: Eq. 32 as a point of the SIHD-2 search (for the figure).
        results: Per bag and role, the three methods compared.
        choice: The estimator ``tuned.yaml`` runs, and why.
    """

    config: EstimatorConfig
    params: dict[str, Any]
    written: Any
    report: dict[str, Any]
    every: dict[str, list[Point]]
    fronts: dict[str, list[Point]]
    chosen: dict[str, Point]
    paper_point: Point
    results: list[BagResult]
    choice: EstimatorChoice


def read_recordings(options: TuneOptions, config: EstimatorConfig
                    ) -> tuple[list[Recording], list[Recording]]:
    """Decode the tuning and the validation bags; BagError names a bag nothing can use."""
    with progress_bar('reading', unit='msg') as advance:
        tuning = [prepare(b, options.topic, config, options.reference, advance, options.joints,
                          options.diop_span, options.holdout) for b in options.bags]
        checking = [prepare(b, options.topic, config, options.reference, advance,
                            options.joints, options.diop_span, 0.0) for b in options.validate]
    # Before any search: a bag nothing can be scored on stops here, naming it.
    for recording in tuning + checking:
        require_scorable(recording.bag, recording.usability)
    for recording in tuning + checking:
        print_warnings('sihd_tune', recording.usability.warnings)
    return tuning, checking


def _same_joints(config: EstimatorConfig, recordings: Sequence[Recording]) -> EstimatorConfig:
    """Return ``config`` with the joints the bags have; BagError if they differ."""
    first = recordings[0]
    for other in recordings[1:]:
        if other.joint_names != first.joint_names:
            raise BagError(f'{other.bag}: joints {", ".join(other.joint_names)} differ from '
                           f'those of {first.bag} ({", ".join(first.joint_names)}); give '
                           '--joints')
    return dataclasses.replace(config, joint_names=first.joint_names)


def _quantities(objective: Optional[str], recordings: Sequence[Recording]) -> tuple[str, ...]:
    """Return the objective's quantities, given what the references hold."""
    without = [r.bag for r in recordings if 'acceleration' not in r.reference.values]
    if objective is None:
        return ('velocity',) if without else OBJECTIVES['both']
    wanted = OBJECTIVES[objective]
    if without and 'acceleration' in wanted:
        raise BagError(f'{without[0]}: --objective {objective}, but the '
                       f'{recordings[0].reference.kind} reference has no acceleration')
    return wanted


def _search(options: TuneOptions, tasks: Sequence[Task], setup: dict[str, Any]
            ) -> dict[str, list[Point]]:
    """Run both studies; returns every finished trial per method."""
    trials = {'sihd2': options.trials,
              'kalman': max(KALMAN_TRIALS, round(KALMAN_SHARE * options.trials))}
    jobs = [(tasks[0], options.study, trials['sihd2']),
            (tasks[1], f'{options.study}.kalman', trials['kalman'])]
    with tempfile.TemporaryDirectory(prefix='sihd_tune.') as scratch:
        journal = (Path(scratch) / 'journal.log'
                   if options.storage is None and options.jobs > 1 else None)
        spec = StorageSpec(url=options.storage, journal=journal)
        with progress_bar('trials', total=sum(trials.values()), unit='trial') as advance:
            studies = run_workers(jobs, spec, options.jobs, setup, options.seed,
                                         advance)
        return {m: points(s) for m, s in zip(('sihd2', 'kalman'), studies)}


def _choose(options: TuneOptions, every: dict[str, list[Point]],
            quantities: Sequence[str]) -> dict[str, Point]:
    """Return the chosen point per method; ValueError says the best reached if none is."""
    chosen = {}
    for method, found in every.items():
        point = choose_set(found, quantities, options.error_margin)
        if point is None:
            best = best_smoothing(found)
            reached = ('no trial' if best is None else
                       f'the smoothest non-degenerate trial reached {best:.3g}')
            limit = ('' if options.max_overshoot is None else
                     f', overshoot <= {options.max_overshoot:g} of the jump')
            raise ValueError(f'no {method} set of {len(found)} trials is feasible '
                             f'(smoothing ratio normalised to 1 kHz >= '
                             f'{options.min_smoothing:g}, inside share >= '
                             f'{MIN_INSIDE_SHARE:g}{limit}): {reached}; lower '
                             '--min-smoothing, raise --max-overshoot or give more --trials')
        chosen[method] = point
    return chosen


def _report_setup(options: TuneOptions, kinds: Sequence[str], quantities: Sequence[str]
                  ) -> dict[str, Any]:
    return {
        'tuning_bags': [str(b) for b in options.bags],
        'validation_bags': [str(b) for b in options.validate],
        'reference': '/'.join(kinds), 'objective': options.objective or '+'.join(quantities),
        'quantities': list(quantities), 'tuned_names': list(options.names),
        'min_smoothing': options.min_smoothing, 'min_inside_share': MIN_INSIDE_SHARE,
        'error_margin': options.error_margin, 'holdout': options.holdout,
        'max_overshoot': options.max_overshoot, 'study': options.study, 'seed': options.seed,
        'storage': options.storage and StorageSpec(options.storage).label,
        'date': datetime.now(timezone.utc).strftime('%Y-%m-%dT%H:%M:%SZ'),
    }


def _flags(options: TuneOptions, results: Sequence[BagResult], decision: Decision,
           searched: Sequence[Recording]) -> list[str]:
    flagged = warnings_of(results, decision)
    if options.max_overshoot is not None and not any(r.reference.step_rows.size
                                                     for r in searched):
        flagged.insert(0, 'max_overshoot_unused: the reference has no step, so '
                       '--max-overshoot constrained nothing')
    return flagged


def tune(options: TuneOptions, config: EstimatorConfig) -> Outcome:
    """Tune SIHD-2 and the Kalman baseline on the options' bags; nothing is written.

    Raises:
        BagError: A bag cannot be read or scored (named).
        ValueError: No feasible set, or a study made for another setup.
    """
    tuning, checking = read_recordings(options, config)
    config = _same_joints(config, tuning + checking)
    kinds = sorted({r.reference.kind for r in tuning + checking})
    print(f'sihd_tune: reference {"/".join(kinds)}'
          + (' (auto)' if options.reference == 'auto' else ''), file=sys.stderr)
    quantities = _quantities(options.objective, tuning + checking)
    searched = [part(r, held_out=False) for r in tuning]
    held = [part(r, held_out=True) for r in tuning] if options.holdout > 0 else []
    paper = evaluate(searched, config.params)
    variance = angle_variance(tuning)
    step = float(np.median([r.sample_step for r in tuning]))
    tasks = [Task(tuple(searched), method, options.names, config.params, variance,
                         quantities, paper.steady_rmse, options.min_smoothing, step,
                         options.max_overshoot if method == 'sihd2' else None)
             for method in ('sihd2', 'kalman')]
    setup = {'bags': [str(b.resolve()) for b in options.bags], 'reference': kinds,
             'quantities': list(quantities), 'tuned': list(options.names),
             'min_smoothing': options.min_smoothing, 'joints': list(config.joint_names),
             'holdout': options.holdout, 'max_overshoot': options.max_overshoot}
    every = _search(options, tasks, setup)
    chosen = _choose(options, every, quantities)
    params = {'paper': config.params, 'tuned': tasks[0].params(chosen['sihd2'].values),
              'kalman': tasks[1].params(chosen['kalman'].values)}
    decision = decide(held + checking, params, quantities)
    results = [compare(r, 'tuning', params) for r in searched]
    results += [compare(r, 'held out', params) for r in held]
    results += [compare(r, 'validation', params) for r in checking]
    fronts = {m: pareto_front(p) for m, p in every.items()}
    choice = choose_estimator(options.estimator, results, quantities, options.min_smoothing,
                              decision.keep_tuned)
    report = build_report(_report_setup(options, kinds, quantities), params, chosen, fronts,
                          {m: len(p) for m, p in every.items()}, results,
                          _flags(options, results, decision, searched), paper, decision,
                          choice)
    return Outcome(config, params, params['tuned'] if decision.keep_tuned else config.params,
                   report, every, fronts, chosen, _paper_point(tasks[0], paper), results,
                   choice)


def _paper_point(task: Task, paper: Summary) -> Point:
    error, noise = task.objectives(paper)[:2]
    return Point(-1, error, noise, True, paper.as_dict(), {})


def write_outputs(outcome: Outcome, folder: Path, min_smoothing: float, plots: bool) -> None:
    """Write ``tuned.yaml``, ``report.json``, ``report.md`` and (``plots``) ``figures/``."""
    report = outcome.report
    folder.mkdir()
    (folder / 'tuned.yaml').write_text(tuned_yaml(outcome.config, outcome.written,
                                                  outcome.params['kalman'], report,
                                                  outcome.choice))
    (folder / 'report.json').write_text(json.dumps(report, indent=2) + '\n')
    (folder / 'report.md').write_text(markdown(report))
    if plots:
        from sihd_ros.tune import plots as figures  # matplotlib only when drawing
        out = folder / 'figures'
        out.mkdir()
        marks = {'paper': outcome.paper_point, 'tuned': outcome.chosen['sihd2'],
                 'kalman': outcome.chosen['kalman']}
        figures.pareto(outcome.every, outcome.fronts, marks, min_smoothing, out)
        for result in outcome.results:
            figures.joint(result, out)
