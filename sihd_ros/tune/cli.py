"""``sihd_tune``: tune the SIHD-2 parameters on recordings, beside a tuned Kalman baseline."""

from __future__ import annotations

import argparse
import dataclasses
from datetime import datetime, timezone
import json
from pathlib import Path
import sys
import tempfile
from typing import Optional, Sequence, TYPE_CHECKING

# Light imports only: ``--help`` and the argument checks load no numpy, numba or rosbags.
from sihd_ros.options import add_joint_options, add_topic_option, setting_overrides
from sihd_ros.replay.methods import QUANTITIES
from sihd_ros.tune.choices import ALL, REFERENCES

if TYPE_CHECKING:
    from sihd_ros.settings import EstimatorConfig

OBJECTIVES = {'velocity': ('velocity',), 'acceleration': ('acceleration',),
              'both': QUANTITIES}
#: ``--estimator``: the node's ``estimator`` values (``sihd_ros.settings.ESTIMATORS``,
#: spelled out so that parsing imports no numpy; a test checks they agree), or ``best``.
ESTIMATOR_CHOICES = ('sihd2', 'kalman', 'best')
#: Kalman trials per SIHD-2 trial (one parameter to search, against seven), and the least.
KALMAN_SHARE = 0.25
KALMAN_TRIALS = 30


def parse_args(argv: Optional[Sequence[str]]) -> argparse.Namespace:
    """Parse the command line."""
    parser = argparse.ArgumentParser(
        prog='sihd_tune', description='Search SIHD-2 parameters that trade error against '
        'noise on recordings (Optuna, multi-objective), tune a constant-acceleration '
        'Kalman filter the same way, and write tuned.yaml (both, and the estimator the '
        'node runs), a report and figures.')
    parser.add_argument('bags', nargs='+', type=Path, metavar='BAG',
                        help='rosbag2 directory, .mcap file or ROS 1 .bag to tune on')
    parser.add_argument('--out', type=Path, required=True, help='output directory')
    parser.add_argument('--params', type=Path, default=None,
                        help='base parameter YAML (joints, gear ratio, values not tuned; '
                        'default: the paper eq. 32)')
    add_topic_option(parser)
    add_joint_options(parser)
    parser.add_argument('--reference', choices=REFERENCES, default='auto',
                        help='truth (/craft/ground_truth), measured (JointState velocity), '
                        'smoother (RTS, noise fit to the bag), diop (centred Diop et al., '
                        '--diop-span); auto: truth, else measured, else smoother')
    parser.add_argument('--diop-span', type=float, default=2.0,
                        help='window span (s) of the diop reference (%(default)s: the '
                        "paper's 2000 samples at 1 kHz)")
    parser.add_argument('--holdout', type=float, default=0.25,
                        help='share of each bag held out of the search, in blocks '
                        '(%(default)s: the third of every four blocks of about 5 s); the '
                        'tuned set is written only if it beats eq. 32 there; 0: none')
    parser.add_argument('--objective', choices=sorted(OBJECTIVES), default=None,
                        help='quantities of the error (default: both, velocity when the '
                        'reference has no acceleration)')
    parser.add_argument('--tune', default='all',
                        help='comma-separated names to tune, or all (%(default)s: '
                        f'{",".join(ALL)})')
    parser.add_argument('--min-smoothing', type=float, default=0.0,
                        help='least smoothing ratio (backward difference noise / '
                        'estimate noise) of the chosen set, normalised to 1 kHz (times '
                        '(h/1 ms)^1.5 for velocity, ^2.5 for acceleration), so that it '
                        'means the same at any rate (default: none)')
    parser.add_argument('--max-overshoot', type=float, default=None,
                        help='largest velocity overshoot at an abrupt stop (the estimate '
                        'going past the new velocity), as a share of the jump, of the tuned '
                        'SIHD-2 set (e.g. 0.3; default: none; the report gives the Kalman '
                        "baseline's beside it); needs steps in the reference (truth or a "
                        'drive velocity)')
    parser.add_argument('--error-margin', type=float, default=0.1,
                        help='choose the smoothest set whose error is within this share '
                        'of the least (%(default)s)')
    parser.add_argument('--trials', type=int, default=200, help='SIHD-2 trials of this run')
    parser.add_argument('--jobs', type=int, default=1, help='local worker processes')
    parser.add_argument('--storage', default=None,
                        help='Optuna storage URL shared by several sihd_tune processes '
                        '(sqlite:///study.db, postgresql+psycopg://user:password@host/db)')
    parser.add_argument('--study', default='sihd_tune',
                        help='study name (its Kalman study is NAME.kalman)')
    parser.add_argument('--validate', nargs='+', type=Path, default=[], metavar='BAG',
                        help='bags to check the chosen sets on (not tuned on)')
    parser.add_argument('--estimator', choices=ESTIMATOR_CHOICES, default='sihd2',
                        help='estimator tuned.yaml runs in the node (default %(default)s); '
                        'best: the one of lower steady error on the --validate bags (else '
                        'the tuning bags) at the --min-smoothing floor')
    parser.add_argument('--seed', type=int, default=0, help='sampler seed')
    parser.add_argument('--no-plots', action='store_true', help='skip the PNG figures')
    parser.add_argument('--force', action='store_true', help='replace an existing --out')
    return parser.parse_args(argv)


def _check(args: argparse.Namespace) -> tuple[str, ...]:
    """Refuse bad options before any work; returns the tuned names."""
    from sihd_ros.tune import search
    names = search.parse_tune(args.tune)
    if args.trials < 1:
        raise ValueError(f'--trials {args.trials} must be >= 1')
    if args.jobs < 1:
        raise ValueError(f'--jobs {args.jobs} must be >= 1')
    if not args.min_smoothing >= 0:
        raise ValueError(f'--min-smoothing {args.min_smoothing:g} must be >= 0')
    if args.max_overshoot is not None and not args.max_overshoot > 0:
        raise ValueError(f'--max-overshoot {args.max_overshoot:g} must be > 0')
    if not 0 <= args.error_margin <= 1:
        raise ValueError(f'--error-margin {args.error_margin:g} must be in [0, 1]')
    if not 0 <= args.holdout <= 0.5:
        raise ValueError(f'--holdout {args.holdout:g} must be in [0, 0.5]')
    if not args.diop_span > 0:
        raise ValueError(f'--diop-span {args.diop_span:g} must be > 0')
    search.import_optuna()
    search.StorageSpec(url=args.storage).check()
    return names


def _same_joints(config: EstimatorConfig, recordings) -> EstimatorConfig:
    """Return ``config`` with the joints the bags have; BagError if they differ."""
    from sihd_ros.bags.reader import BagError
    first = recordings[0]
    for other in recordings[1:]:
        if other.joint_names != first.joint_names:
            raise BagError(f'{other.bag}: joints {", ".join(other.joint_names)} differ from '
                           f'those of {first.bag} ({", ".join(first.joint_names)}); give '
                           '--joints')
    return dataclasses.replace(config, joint_names=first.joint_names)


def _quantities(args: argparse.Namespace, recordings) -> tuple[str, ...]:
    """Return the objective's quantities, given what the references hold."""
    from sihd_ros.bags.reader import BagError
    without = [r.bag for r in recordings if 'acceleration' not in r.reference.values]
    if args.objective is None:
        return ('velocity',) if without else QUANTITIES
    wanted = OBJECTIVES[args.objective]
    if without and 'acceleration' in wanted:
        raise BagError(f'{without[0]}: --objective {args.objective}, but the '
                       f'{recordings[0].reference.kind} reference has no acceleration')
    return wanted


def run(args: argparse.Namespace) -> Path:
    """Tune and write every output; returns the output directory."""
    import numpy as np
    from sihd_ros.estimation.domains import MIN_INSIDE_SHARE
    from sihd_ros.output import atomic_output
    from sihd_ros.progress import progress_bar
    from sihd_ros.report_warnings import print_warnings
    from sihd_ros.settings import load_config
    from sihd_ros.tune import search

    from sihd_ros.tune.data import part, prepare
    from sihd_ros.tune.decision import decide
    from sihd_ros.tune.objectives import angle_variance, evaluate
    from sihd_ros.tune.report import (build_report, choose_estimator, compare, markdown,
                                      tuned_yaml, warnings_of)
    from sihd_ros.tune.usability import require_scorable

    names = _check(args)
    notes: list[str] = []
    config, unknown = load_config(args.params, setting_overrides(args), notes)
    for note in notes:
        print(f'sihd_tune: warning: {note}', file=sys.stderr)
    for name in unknown:
        print(f'sihd_tune: warning: {args.params}: {name} is not a sihd_node parameter '
              '(ignored)', file=sys.stderr)
    with atomic_output(args.out, args.force) as staging:
        with progress_bar('reading', unit='msg') as advance:
            tuning = [prepare(b, args.topic, config, args.reference, advance, args.joints,
                              args.diop_span, args.holdout) for b in args.bags]
            checking = [prepare(b, args.topic, config, args.reference, advance, args.joints,
                                args.diop_span, 0.0) for b in args.validate]
        config = _same_joints(config, tuning + checking)
        # Before any search: a bag nothing can be scored on stops here, naming it.
        for recording in tuning + checking:
            require_scorable(recording.bag, recording.usability)
        for recording in tuning + checking:
            print_warnings('sihd_tune', recording.usability.warnings)
        kinds = sorted({r.reference.kind for r in tuning + checking})
        print(f'sihd_tune: reference {"/".join(kinds)}'
              + (' (auto)' if args.reference == 'auto' else ''), file=sys.stderr)
        quantities = _quantities(args, tuning + checking)
        searched = [part(r, held_out=False) for r in tuning]
        held = [part(r, held_out=True) for r in tuning] if args.holdout > 0 else []
        paper = evaluate(searched, config.params)
        variance = angle_variance(tuning)
        step = float(np.median([r.sample_step for r in tuning]))
        tasks = [search.Task(tuple(searched), method, names, config.params, variance,
                             quantities, paper.steady_rmse, args.min_smoothing, step,
                             args.max_overshoot if method == 'sihd2' else None)
                 for method in ('sihd2', 'kalman')]
        trials = {'sihd2': args.trials,
                  'kalman': max(KALMAN_TRIALS, round(KALMAN_SHARE * args.trials))}
        setup = {'bags': [str(b.resolve()) for b in args.bags], 'reference': kinds,
                 'quantities': list(quantities), 'tuned': list(names),
                 'min_smoothing': args.min_smoothing, 'joints': list(config.joint_names),
                 'holdout': args.holdout, 'max_overshoot': args.max_overshoot}
        jobs = [(tasks[0], args.study, trials['sihd2']),
                (tasks[1], f'{args.study}.kalman', trials['kalman'])]
        with tempfile.TemporaryDirectory(prefix='sihd_tune.') as scratch:
            spec = search.StorageSpec(url=args.storage, journal=Path(scratch) / 'journal.log'
                                      if args.storage is None and args.jobs > 1 else None)
            with progress_bar('trials', total=sum(trials.values()), unit='trial') as advance:
                studies = search.run_workers(jobs, spec, args.jobs, setup, args.seed, advance)
            every = {m: search.points(s) for m, s in zip(('sihd2', 'kalman'), studies)}
        chosen = {m: search.choose(p, quantities, args.error_margin) for m, p in every.items()}
        for method, point in chosen.items():
            if point is None:
                best = search.best_smoothing(every[method])
                reached = ('no trial' if best is None else
                           f'the smoothest non-degenerate trial reached {best:.3g}')
                limit = ('' if args.max_overshoot is None else
                         f', overshoot <= {args.max_overshoot:g} of the jump')
                raise ValueError(f'no {method} set of {len(every[method])} trials is '
                                 f'feasible (smoothing ratio normalised to 1 kHz >= '
                                 f'{args.min_smoothing:g}, inside share >= '
                                 f'{MIN_INSIDE_SHARE:g}{limit}): {reached}; lower '
                                 '--min-smoothing, raise --max-overshoot or give more --trials')
        params = {'paper': config.params,
                  'tuned': tasks[0].params(chosen['sihd2'].values),
                  'kalman': tasks[1].params(chosen['kalman'].values)}
        decision = decide(held + checking, params, quantities)
        results = [compare(r, 'tuning', params) for r in searched]
        results += [compare(r, 'held out', params) for r in held]
        results += [compare(r, 'validation', params) for r in checking]
        fronts = {m: search.pareto_front(p) for m, p in every.items()}
        report_setup = {
            'tuning_bags': [str(b) for b in args.bags],
            'validation_bags': [str(b) for b in args.validate],
            'reference': '/'.join(kinds), 'objective': args.objective or '+'.join(quantities),
            'quantities': list(quantities), 'tuned_names': list(names),
            'min_smoothing': args.min_smoothing, 'min_inside_share': MIN_INSIDE_SHARE,
            'error_margin': args.error_margin, 'holdout': args.holdout,
            'max_overshoot': args.max_overshoot, 'study': args.study, 'seed': args.seed,
            'storage': args.storage and search.StorageSpec(args.storage).label,
            'date': datetime.now(timezone.utc).strftime('%Y-%m-%dT%H:%M:%SZ'),
        }
        counts = {m: len(p) for m, p in every.items()}
        flagged = warnings_of(results, decision)
        if args.max_overshoot is not None and not any(r.reference.step_rows.size
                                                      for r in searched):
            flagged.insert(0, 'max_overshoot_unused: the reference has no step, so '
                           '--max-overshoot constrained nothing')
        choice = choose_estimator(args.estimator, results, quantities, args.min_smoothing,
                                  decision.keep_tuned)
        report = build_report(report_setup, params, chosen, fronts, counts, results, flagged,
                              paper, decision, choice)
        staging.mkdir()
        written = params['tuned'] if decision.keep_tuned else config.params
        (staging / 'tuned.yaml').write_text(tuned_yaml(config, written, params['kalman'],
                                                       report, choice))
        (staging / 'report.json').write_text(json.dumps(report, indent=2) + '\n')
        (staging / 'report.md').write_text(markdown(report))
        if not args.no_plots:
            from sihd_ros.tune import plots
            figures = staging / 'figures'
            figures.mkdir()
            paper_point = search.Point(-1, *tasks[0].objectives(paper)[:2], True,
                                       paper.as_dict(), {})
            marks = {'paper': paper_point, 'tuned': chosen['sihd2'],
                     'kalman': chosen['kalman']}
            plots.pareto(every, fronts, marks, args.min_smoothing, figures)
            for result in results:
                plots.joint(result, figures)
    _print_summary(report, args.out, not args.no_plots)
    return args.out


def _print_summary(report: dict, out: Path, figures: bool) -> None:
    """Print each bag's steady errors and smoothing ratios of the three methods."""
    for bag in report['bags']:
        print(f'{bag["bag"]} ({bag["role"]}, {bag["reference"]}):')
        for method, s in bag['summary'].items():
            cells = [f'{k[0]} steady RMSE {s[f"{k}_steady_rmse"]:.3g} smoothing '
                     f'{_whole(s.get(f"{k}_smoothing"))}' for k in QUANTITIES
                     if s.get(f'{k}_steady_rmse') is not None]
            print(f'  {method:7s} ' + '; '.join(cells))
    for warning in report['warnings']:
        print(f'sihd_tune: warning: {warning}', file=sys.stderr)
    estimator = report['estimator']
    print(f'tuned.yaml runs estimator: {estimator["written"]} ({estimator["reason"]})')
    listed = 'tuned.yaml, report.md, report.json' + (', figures/' if figures else '')
    print(f'wrote {out}/: {listed}')


def _whole(value: Optional[float]) -> str:
    """Format a ratio to the unit, ``–`` when it means nothing (null in the report)."""
    return '–' if value is None else f'{value:.0f}'


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Run ``sihd_tune``; returns the exit code."""
    args = parse_args(argv)
    from sihd_ros.bags.reader import BagError
    from sihd_ros.output import OutputExistsError
    try:
        run(args)
    except ImportError as error:
        print(f'sihd_tune: error: {error}', file=sys.stderr)
        return 2
    except (BagError, ValueError, OutputExistsError, OSError, RuntimeError) as error:
        print(f'sihd_tune: error: {error}', file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
