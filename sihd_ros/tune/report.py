"""The tuner's outputs: ``tuned.yaml``, ``report.json`` and ``report.md``."""

from __future__ import annotations

from dataclasses import dataclass, field
import math
import textwrap
from typing import Any, Optional, Sequence

import numpy as np

from sihd_ros.analysis.quantities import cell, json_number, QUANTITIES, UNITS
from sihd_ros.analysis.transients import BAND, HORIZON
from sihd_ros.estimation import CascadeParams, Estimate
from sihd_ros.estimation.domains import MIN_INSIDE_SHARE
from sihd_ros.estimation.kalman import KalmanParams
from sihd_ros.report_warnings import markdown_lines, ReportWarning
from sihd_ros.settings import EstimatorConfig, KALMAN_NAMES, SAME_THETA
from sihd_ros.tune.data import MIN_REST, Recording
from sihd_ros.tune.decision import Decision
from sihd_ros.tune.objectives import (joint_lags, relative_error, run_method, score,
                                      step_transients, summarise, Summary)
from sihd_ros.tune.search import Point
from sihd_ros.tune.usability import scored_names
import yaml

METHODS = ('paper', 'tuned', 'kalman')
LABELS = {'paper': 'SIHD-2 eq. 32', 'tuned': 'SIHD-2 tuned', 'kalman': 'Kalman (tuned)',
          'backward_difference': 'backward diff.'}
#: The report's method of each value of the node's ``estimator``.
ESTIMATOR_METHODS = {'sihd2': 'tuned', 'kalman': 'kalman'}


@dataclass(frozen=True)
class BagResult:
    """The three methods on one bag (or one part of it): estimates and figures.

    Attributes:
        recording: The recording, as scored (the search or held-out part).
        role: ``tuning`` (search rows), ``held out`` or ``validation``.
        estimates: Per method, its estimate over the whole recording.
        joints: Per joint and method, its figures.
        summary: Per method, the figures pooled over the joints.
        steps: Per method, each step's peak error and settling time (velocity).
        reference_error: Per quantity, the reference's own estimated error
            (RMS over the scored rows, per joint), or None where unknown.
    """

    recording: Recording
    role: str
    estimates: dict[str, Estimate]
    joints: dict[str, Any]
    summary: dict[str, Summary]
    steps: dict[str, list[dict[str, Any]]]
    reference_error: dict[str, Optional[list[Optional[float]]]]


def _reference_error(recording: Recording) -> dict[str, Optional[list[Optional[float]]]]:
    """Per quantity, RMS over the scored rows of the reference's own standard error."""
    reference = recording.reference
    out: dict[str, Optional[list[Optional[float]]]] = {}
    for key in reference.values:
        own = reference.own_error.get(key)
        if own is None:
            out[key] = None
            continue
        chosen = reference.scored & np.isfinite(own)
        with np.errstate(invalid='ignore', divide='ignore'):
            rms = np.sqrt((np.where(chosen, own, 0.0) ** 2).sum(axis=0) / chosen.sum(axis=0))
        out[key] = [json_number(v) for v in rms]
    return out


def _steps(recording: Recording, estimate: Estimate) -> list[dict[str, Any]]:
    """List the velocity transients of the steps in this part, for the report."""
    return [{'seconds': s.seconds, 'joint': recording.joint_names[s.joint],
             'jump': s.jump, 'overshoot': s.overshoot,
             'relative_overshoot': s.relative_overshoot, 'settling_s': s.settling}
            for s in step_transients(recording, estimate)]


def compare(recording: Recording, role: str, params: dict[str, Any]) -> BagResult:
    """Run paper, tuned and Kalman over one bag and gather per-joint figures."""
    estimates: dict[str, Estimate] = {}
    joints: dict[str, dict[str, Any]] = {name: {} for name in recording.joint_names}
    summary: dict[str, Summary] = {}
    steps: dict[str, list[dict[str, Any]]] = {}
    for method, chosen in params.items():
        estimate, shares = run_method(recording, chosen)
        figures = score(recording, estimate, shares)
        summary[method] = summarise([figures])
        lags = joint_lags(recording, estimate)
        estimates[method] = estimate
        steps[method] = _steps(recording, estimate)
        for j, name in enumerate(recording.joint_names):
            entry: dict[str, Any] = {}
            for key in figures.squares:
                squares, counts = figures.squares[key][:, j], figures.counts[key][:, j]
                with np.errstate(invalid='ignore', divide='ignore'):
                    rmse = np.sqrt(squares / counts)
                lag = lags[key][j]
                entry[key] = {'rmse': json_number(rmse[0]), 'steady_rmse': json_number(rmse[1]),
                              'lag_s': json_number(lag.seconds), 'lag_caveat': lag.caveat,
                              'noise': json_number(figures.noise[key][j]),
                              'smoothing': json_number(figures.smoothing[key][j]),
                              'normalised_smoothing': json_number(figures.normalised[key][j])}
            if shares is not None:
                entry['inside_share'] = [json_number(v) for v in shares[j]]
            joints[name][method] = entry
    return BagResult(recording, role, estimates, joints, summary, steps,
                     _reference_error(recording))


def warnings_of(results: Sequence[BagResult], decision: Decision) -> list[str]:
    """Figures that mean nothing or sets that misbehave, in words."""
    out = []
    if not decision.judged:
        out.append('not_validated: no held-out rows (--holdout 0) and no --validate bag: the '
                   'tuned set was judged only on the data that chose it')
    elif not decision.keep_tuned:
        out.append(f'tuned_not_better: the searched set does not beat eq. 32 on the held-out '
                   f'data (error {decision.errors["tuned"]:.3g}× eq. 32\'s): tuned.yaml keeps '
                   'eq. 32; tune on a recording more like the one the node will see')
    for result in results:
        bag = (result.recording.bag if result.role != 'held out'
               else f'{result.recording.bag} (held out)')
        reference = result.recording.reference
        if reference.noise_kind == 'roughness':
            out.append(f'{bag}: some joint has less than {MIN_REST:g} s of settled rest: '
                       'noise is the high-frequency roughness, not a σ at rest')
        if reference.kind == 'diop' and result.role != 'held out':
            out.append(f'{bag}: Diop reference: it smooths over its window, so steps are not '
                       'found and fast motion is biased')
        for name, methods in result.joints.items():
            for method, entry in methods.items():
                shares = entry.get('inside_share')
                known = [s for s in shares or () if s is not None]
                if shares and not known:
                    out.append(f'{bag}: {name}: no inside-domain share for {LABELS[method]}: '
                               'the estimator never stepped (no accepted sample beyond the '
                               'initialising ones)')
                elif known and min(known) < MIN_INSIDE_SHARE:
                    out.append(f'{bag}: {name}: {LABELS[method]} is inside the first '
                               f'projector domain for {min(known):.1%} of steps (< '
                               f'{MIN_INSIDE_SHARE:.0%}): degenerate_projector, frozen estimate')
                for key, figures in entry.items():
                    if key in QUANTITIES and figures['lag_s'] is None:
                        out.append(f'{bag}: {name}: no {key} lag for {LABELS[method]} '
                                   f'({figures["lag_caveat"] or "not a finite number"})')
    return out


@dataclass(frozen=True)
class EstimatorChoice:
    """The ``estimator`` tuned.yaml sets, and why.

    Attributes:
        estimator: ``sihd2`` or ``kalman``.
        reason: Why, in a sentence (the report and tuned.yaml say it).
        compared_on: Role of the bags ``best`` compared on, else None.
        errors: With ``best``, the compared error of each estimator.
    """

    estimator: str
    reason: str
    compared_on: Optional[str] = None
    errors: dict[str, float] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        """JSON form, for report.json."""
        return {'written': self.estimator, 'reason': self.reason,
                'compared_on': self.compared_on,
                'errors': {k: json_number(v) for k, v in self.errors.items()}}


DEFAULT_CHOICE = EstimatorChoice('sihd2', 'the default (--estimator sihd2): SIHD-2 is the '
                                 "package's reference; the tuned Kalman filter is written "
                                 'beside it for comparison')


def choose_estimator(option: str, results: Sequence[BagResult], quantities: Sequence[str],
                     min_smoothing: float, keep_tuned: bool = True) -> EstimatorChoice:
    """Choose the estimator tuned.yaml runs: ``--estimator``, or for ``best`` the lower error.

    ``best`` compares the SIHD-2 set tuned.yaml carries (eq. 32 when the tuned
    set lost the held-out check, ``keep_tuned`` false) with the tuned Kalman
    filter on the data the search never saw: the held-out rows of the tuning
    bags and the ``--validate`` bags, else (``--holdout 0``, no ``--validate``)
    the tuning bags. The error is the search's, the worst over the objective's
    quantities of the steady RMSE over eq. 32's, in a geometric mean over the bags; a
    method whose worst normalised smoothing ratio there falls under
    ``min_smoothing`` (the noise criterion both sets were chosen at) is chosen
    only when neither meets it.
    """
    if option != 'best':
        if option == DEFAULT_CHOICE.estimator:
            return DEFAULT_CHOICE
        return EstimatorChoice(option, f'--estimator {option}')
    unseen = [r for r in results if r.role in ('held out', 'validation')]
    role = 'held out' if unseen else 'tuning'
    held_out = unseen or [r for r in results if r.role == 'tuning']
    methods = dict(ESTIMATOR_METHODS, **({} if keep_tuned else {'sihd2': 'paper'}))
    errors, smoothing = {}, {}
    for estimator, method in methods.items():
        ratios = [relative_error(r.summary[method].steady_rmse, r.summary['paper'].steady_rmse,
                                 quantities) for r in held_out]
        errors[estimator] = (math.exp(sum(math.log(x) for x in ratios) / len(ratios))
                             if all(math.isfinite(x) for x in ratios) else math.inf)
        # The worst ratio; NaN (no noise figure) does not meet the floor.
        smoothing[estimator] = min(-math.inf if math.isnan(x) else x for x in (
            r.summary[method].normalised_smoothing[k] for r in held_out for k in quantities))
    where = ('the held-out rows and --validate bags (not tuned on)' if unseen else
             'the tuning bags (--holdout 0 and no --validate bag: nothing was held out; '
             'keep a share out for a fair choice)')
    figures = '; '.join(f'{LABELS[methods[e]]} {cell(errors[e])}, smoothing '
                        f'{cell(smoothing[e])}' for e in errors)
    eligible = [e for e in errors if smoothing[e] >= min_smoothing]
    floor = '' if len(eligible) == len(errors) else (
        f'; only {eligible[0]} reaches the smoothing floor {min_smoothing:g} there' if eligible
        else f'; neither reaches the smoothing floor {min_smoothing:g} there')
    chosen = min(eligible or errors, key=lambda e: (errors[e], e != DEFAULT_CHOICE.estimator))
    if not math.isfinite(errors[chosen]):
        return EstimatorChoice(DEFAULT_CHOICE.estimator, f'--estimator best: no finite error '
                               f'on {where} ({figures}); kept sihd2', role, errors)
    return EstimatorChoice(chosen, (
        f'--estimator best: {LABELS[methods[chosen]]} has the lower steady error '
        f'on {where}, relative to eq. 32 (worst of {", ".join(quantities)}, geometric '
        'mean over the bags): '
        f'{figures}{floor}'), role, errors)


def _front(points: Sequence[Point]) -> list[dict[str, Any]]:
    return [{'trial': p.number, 'error': json_number(p.error),
             'smoothing': json_number(1.0 / p.noise if p.noise > 0 else math.inf),
             'feasible': p.feasible, 'figures': p.figures, 'values': p.values} for p in points]


def build_report(setup: dict[str, Any], params: dict[str, Any], chosen: dict[str, Point],
                 fronts: dict[str, list[Point]], trials: dict[str, int],
                 results: Sequence[BagResult], warnings: list[str], paper: Summary,
                 decision: Decision, choice: EstimatorChoice = DEFAULT_CHOICE
                 ) -> dict[str, Any]:
    """Build the whole ``report.json`` document (``paper``: eq. 32 pooled over the tuning bags)."""
    bags = []
    for result in results:
        reference = result.recording.reference
        bags.append({
            'bag': str(result.recording.bag), 'role': result.role,
            'reference': reference.kind, 'noise_kind': reference.noise_kind,
            'step_seconds': [float(s) for s in reference.step_seconds],
            'duration_s': float(result.recording.seconds[-1]),
            'scored_joints': scored_names(result.recording.joint_names,
                                          result.recording.usability),
            'warnings': [w.as_dict() for w in result.recording.usability.warnings],
            'summary': {m: {k: json_number(v) for k, v in s.as_dict().items()}
                        for m, s in result.summary.items()},
            'reference_error': result.reference_error,
            'steps': result.steps,
            'joints': result.joints,
        })
    return {
        **setup,
        'parameters': {
            'paper': params['paper'].to_paper(), 'tuned': params['tuned'].to_paper(),
            'kalman': {'jerk_density': params['kalman'].jerk_density,
                       'angle_variance': params['kalman'].angle_variance},
        },
        'estimator': choice.as_dict(),
        'trials': trials,
        'decision': {
            'written': 'tuned' if decision.keep_tuned else 'paper',
            'judged': decision.judged,
            'held_out_error': {m: json_number(v) for m, v in decision.errors.items()},
            'held_out_steady_rmse': {m: {k: json_number(v) for k, v in s.items()}
                                     for m, s in decision.steady_rmse.items()},
        },
        'chosen': {m: _front([p])[0] for m, p in chosen.items()},
        'paper_pooled': {k: json_number(v) for k, v in paper.as_dict().items()},
        'pareto_front': {m: _front(points) for m, points in fronts.items()},
        'bags': bags,
        'warnings': warnings,
    }


def _held_out_lines(report: dict[str, Any]) -> list[str]:
    """Write the first section: the methods on data the search never saw, the verdict."""
    decision = report['decision']
    if not decision['judged']:
        return ['## Held-out check', '', 'None: no held-out rows (--holdout 0) and no '
                '--validate bag; tuned.yaml carries the searched set unjudged.', '']
    lines = ['## Held-out check', '',
             f'On the {report["holdout"]:.0%} of each tuning bag held out of the search'
             + (' and the --validate bags' if report['validation_bags'] else '')
             + ' (steady RMSE pooled over joints; error: the worst quantity relative to eq. 32):',
             '', '| method | ' + ' | '.join(f'{k[0]} steady RMSE ({UNITS[k]})'
                                            for k in report['quantities'])
             + ' | error vs eq. 32 |', '|---|' + '---|' * (len(report['quantities']) + 1)]
    for method, steady in decision['held_out_steady_rmse'].items():
        lines.append(f'| {LABELS[method]} | '
                     + ' | '.join(cell(steady.get(k), 3) for k in report['quantities'])
                     + f' | {cell(decision["held_out_error"][method], 3)} |')
    verdict = ('tuned.yaml carries the tuned set: it beats eq. 32 there.'
               if decision['written'] == 'tuned' else
               'tuned.yaml keeps eq. 32: the tuned set does not beat it there.')
    return lines + ['', verdict, '']


def _bag_lines(bag: dict[str, Any]) -> list[str]:
    """One bag's (or part's) summary, reference error, steps and per-joint tables."""
    lines = [f'## {bag["bag"]} ({bag["role"]}, {bag["reference"]} reference, noise: '
             f'{bag["noise_kind"]}, steps at '
             f'{", ".join(f"{s:.2f}" for s in bag["step_seconds"]) or "none"} s)', '',
             f'Scored joints (in the objective): {", ".join(bag["scored_joints"])}.', '',
             *markdown_lines([ReportWarning(**w) for w in bag['warnings']], '### Warnings')]
    own = bag['reference_error']
    lines.append("Reference's own estimated error (RMS over joints): " + '; '.join(
        f'{k} ' + ('not estimated' if v is None else
                   f'{cell(float(np.sqrt(np.nanmean(np.square(np.array(v, float))))), 3)} '
                   f'{UNITS[k]}') for k, v in own.items()) + '.')
    lines += ['', '| method | v RMSE | v steady RMSE | v smoothing (at 1 kHz) | a RMSE '
              '| a steady RMSE | a smoothing (at 1 kHz) | min inside share |',
              '|---|---|---|---|---|---|---|---|']
    for method, s in bag['summary'].items():
        lines.append(
            f'| {LABELS[method]} | {cell(s.get("velocity_rmse"), 3)} | '
            f'{cell(s.get("velocity_steady_rmse"), 3)} | '
            f'{cell(s.get("velocity_smoothing"), 3)} '
            f'({cell(s.get("velocity_normalised_smoothing"), 3)}) | '
            f'{cell(s.get("acceleration_rmse"), 3)} | '
            f'{cell(s.get("acceleration_steady_rmse"), 3)} | '
            f'{cell(s.get("acceleration_smoothing"), 3)} '
            f'({cell(s.get("acceleration_normalised_smoothing"), 3)}) | '
            f'{cell(s.get("min_share"), 3)} |')
    if any(bag['steps'].values()):
        lines += ['', f'Steps (velocity): overshoot past the new velocity within {HORIZON:g} '
                  f's, settling time until the error stays within {BAND:.0%} of the jump '
                  '(– : not within the horizon).', '', '| step (s) | joint | jump (rad/s) | '
                  + ' | '.join(f'{LABELS[m]} overshoot, settling' for m in bag['steps'])
                  + ' |',
                  '|---|---|---|' + '---|' * len(bag['steps'])]
        first = next(iter(bag['steps'].values()))
        for i, step in enumerate(first):
            cells = [f'{cell(bag["steps"][m][i]["overshoot"], 3)}, '
                     + _seconds(bag['steps'][m][i]['settling_s']) for m in bag['steps']]
            lines.append(f'| {step["seconds"]:.2f} | {step["joint"]} | '
                         f'{cell(step["jump"], 3)} | ' + ' | '.join(cells) + ' |')
    lines += ['', '| joint | method | v steady RMSE (rad/s) | v lag (s) | v noise | '
              'v smoothing | a steady RMSE (rad/s²) | a lag (s) | a smoothing | inside '
              'share (stage 1, 2) |', '|---|---|---|---|---|---|---|---|---|---|']
    for name, methods in bag['joints'].items():
        for method, entry in methods.items():
            v, a = entry['velocity'], entry.get('acceleration', {})
            shares = entry.get('inside_share')
            lines.append(
                f'| {name} | {LABELS[method]} | {cell(v["steady_rmse"], 3)} | '
                f'{cell(v["lag_s"], 3)} | {cell(v["noise"], 3)} | '
                f'{cell(v["smoothing"], 3)} | '
                f'{cell(a.get("steady_rmse"), 3)} | {cell(a.get("lag_s"), 3)} | '
                f'{cell(a.get("smoothing"), 3)} | '
                + (', '.join(cell(x, 3) for x in shares) if shares else '–') + ' |')
    return lines + ['']


def _seconds(value: Optional[float]) -> str:
    return '–' if value is None else f'{value:.3g} s'


def markdown(report: dict[str, Any]) -> str:
    """``report.md``: the held-out check, parameters, then each bag and joint."""
    lines = ['# sihd_tune report', '',
             f'Tuned on {", ".join(report["tuning_bags"])} against the '
             f'{report["reference"]} reference, objective {report["objective"]} '
             f'(steady error: step windows left out), {report["trials"]["sihd2"]} SIHD-2 '
             f'and {report["trials"]["kalman"]} Kalman trials in study '
             f'`{report["study"]}`; chosen: the smoothest set within '
             f'{report["error_margin"]:.0%} of the least error, with smoothing ratio '
             f'normalised to 1 kHz ≥ {report["min_smoothing"]:g} and inside share ≥ '
             f'{report["min_inside_share"]:g}. {report["date"]}.', '']
    if report['warnings']:
        lines += ['## Warnings', ''] + [f'- {w}' for w in report['warnings']] + ['']
    lines += _held_out_lines(report)
    lines += ['## Parameters', '', '| name | eq. 32 | tuned |', '|---|---|---|']
    paper, tuned = report['parameters']['paper'], report['parameters']['tuned']
    lines += [f'| {k} | {paper[k]:.6g} | {tuned[k]:.6g} |' for k in paper]
    kalman = report['parameters']['kalman']
    estimator = report['estimator']
    lines += ['', f'Kalman filter: jerk density q = {kalman["jerk_density"]:.4g} rad²/s⁵ '
              f'(tuned), angle variance r = {kalman["angle_variance"]:.4g} rad² (from the '
              'data); tuned.yaml gives them as kalman.jerk_density and '
              'kalman.angle_variance.', '',
              f'**tuned.yaml runs `estimator: {estimator["written"]}`**: {estimator["reason"]}.',
              '']
    for bag in report['bags']:
        lines += _bag_lines(bag)
    return '\n'.join(lines)


def tuned_yaml(config: EstimatorConfig, tuned: CascadeParams, kalman: KalmanParams,
               report: dict[str, Any], choice: EstimatorChoice = DEFAULT_CHOICE) -> str:
    """Return a ROS 2 parameter file keyed ``/**`` (any node name) with the tuned sets.

    Both estimators' tuned parameters, under the node's names (the Kalman
    filter's nested as ``kalman:``, as ROS 2 reads ``kalman.jerk_density``);
    ``estimator`` is ``choice``'s.
    """
    chosen = report['chosen']['sihd2']['figures']
    paper = report['paper_pooled']  # pooled over the tuning bags, as the chosen figures
    lines = [f'# Made by sihd_tune on {report["date"]}.',
             f'# Bags: {", ".join(report["tuning_bags"])}; reference: {report["reference"]};'
             f' objective: {report["objective"]}; tuned: {", ".join(report["tuned_names"])}.']
    for key in report['quantities']:
        lines.append(f'# {key}: steady RMSE {cell(chosen[f"{key}_steady_rmse"])} '
                     f'{UNITS[key]} (eq. 32: {cell(paper[f"{key}_steady_rmse"])}), smoothing '
                     f'ratio {cell(chosen[f"{key}_smoothing"])} (eq. 32: '
                     f'{cell(paper[f"{key}_smoothing"])})')
    decision = report['decision']
    if decision['judged']:
        lines.append(f'# Held out of the search: tuned {cell(decision["held_out_error"]["tuned"])}'
                     f"× eq. 32's error; written: "
                     + ('the tuned set.' if decision['written'] == 'tuned' else
                        "eq. 32's values (the tuned set did not beat it)."))
    values = tuned.to_paper()
    for stage in ('1', '2'):
        if values[f'theta_{stage}b'] == values[f'theta_{stage}']:
            values[f'theta_{stage}b'] = SAME_THETA
    node = {'joint_names': list(config.joint_names), 'gear_ratio': float(config.gear_ratio),
            'sample_period': float(config.sample_period), 'max_gap': float(config.max_gap),
            'skip_stale': bool(config.skip_stale), 'estimator': choice.estimator,
            **{name: float(value) for name, value in values.items()},
            'kalman': {field: float(getattr(kalman, field)) for field in KALMAN_NAMES.values()}}
    lines += textwrap.wrap(f'estimator: {choice.estimator}, {choice.reason}.', 97,
                           initial_indent='# ', subsequent_indent='#   ')
    lines += [f'# Load with: {LOAD_WITH[0]}', f'#   (pip install: {LOAD_WITH[1]});',
              '# replay a bag with it: ros2 run sihd_ros sihd_replay BAG --params tuned.yaml',
              '#   (pip install: sihd_replay BAG --params tuned.yaml).',
              _yaml({'/**': {'ros__parameters': node}}), '']
    return '\n'.join(lines)


#: The commands that start the node with ``tuned.yaml``: colcon workspace, pip install.
LOAD_WITH = ('ros2 run sihd_ros sihd_node --ros-args --params-file tuned.yaml',
             'sihd_node --ros-args --params-file tuned.yaml')


def _yaml(document: dict[str, Any]) -> str:
    """Block YAML, strings quoted where YAML would read another type (on, 1, a: b)."""
    return yaml.safe_dump(document, sort_keys=False, default_flow_style=False).rstrip('\n')
