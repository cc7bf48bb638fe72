"""The tuner's outputs: ``tuned.yaml``, ``report.json`` and ``report.md``."""

from __future__ import annotations

import math
import textwrap
from typing import Any, Optional, Sequence

import numpy as np

from sihd_ros.analysis.quantities import cell, json_number, QUANTITIES, UNITS
from sihd_ros.analysis.transients import BAND, HORIZON
from sihd_ros.estimation import CascadeParams
from sihd_ros.estimation.domains import MIN_INSIDE_SHARE
from sihd_ros.estimation.kalman import KalmanParams
from sihd_ros.report_warnings import (CHANGED_NOT_JUDGED, DEGENERATE_PROJECTOR, DIOP_REFERENCE,
                                      LAG_UNDEFINED, markdown_lines, NO_INSIDE_SHARE,
                                      NOT_VALIDATED, ReportWarning, ROUGHNESS_NOISE,
                                      TUNED_NOT_BETTER)
from sihd_ros.settings import EstimatorConfig, KALMAN_NAMES, SAME_THETA
from sihd_ros.tune.choose import DEFAULT_CHOICE, Decision, EstimatorChoice
from sihd_ros.tune.compare import BagResult
from sihd_ros.tune.judgement import Judgement, QuantityTreatment
from sihd_ros.tune.methods import LABELS
from sihd_ros.tune.objectives import Summary
from sihd_ros.tune.points import Point
from sihd_ros.tune.rules import MIN_REST
from sihd_ros.tune.usability import scored_names
import yaml

def warnings_of(results: Sequence[BagResult], decision: Decision) -> list[ReportWarning]:
    """Figures that mean nothing or sets that misbehave, with their codes."""
    out = []
    if not decision.judged:
        out.append(ReportWarning(NOT_VALIDATED, 'no held-out rows (--holdout 0) and no '
                                 '--validate bag: the tuned set was judged only on the data '
                                 'that chose it'))
    elif decision.unjudged:
        out.append(ReportWarning(CHANGED_NOT_JUDGED, (
            f'the tuned set changes {", ".join(decision.unjudged)}, which the held-out '
            'references do not hold: tuned.yaml keeps eq. 32')))
    elif not decision.keep_tuned:
        out.append(ReportWarning(TUNED_NOT_BETTER, (
            f'the searched set does not beat eq. 32 on the held-out data in every judged '
            f'quantity ({", ".join(decision.quantities)}; error '
            f'{decision.errors["tuned"]:.3g}× eq. 32\'s): tuned.yaml keeps eq. 32; tune on a '
            'recording more like the one the node will see')))
    for result in results:
        out += _bag_warnings(result)
    return out


def _bag_warnings(result: BagResult) -> list[ReportWarning]:
    bag = (str(result.recording.bag) if result.role != 'held out'
           else f'{result.recording.bag} (held out)')
    reference = result.recording.reference
    out = []
    if reference.noise_kind == 'roughness':
        out.append(ReportWarning(ROUGHNESS_NOISE, f'some joint has less than {MIN_REST:g} s of '
                                 'settled rest: noise is the high-frequency roughness, not a '
                                 'σ at rest', bag))
    if reference.kind == 'diop' and result.role != 'held out':
        out.append(ReportWarning(DIOP_REFERENCE, 'Diop reference: it smooths over its window, '
                                 'so steps are not found and fast motion is biased', bag))
    for name, methods in result.joints.items():
        where = f'{bag}: {name}'
        for method, entry in methods.items():
            shares = entry.get('inside_share')
            known = [s for s in shares or () if s is not None]
            if shares and not known:
                out.append(ReportWarning(NO_INSIDE_SHARE, (
                    f'no inside-domain share for {LABELS[method]}: the estimator never '
                    'stepped (no accepted sample beyond the initialising ones)'), where))
            elif known and min(known) < MIN_INSIDE_SHARE:
                out.append(ReportWarning(DEGENERATE_PROJECTOR, (
                    f'{LABELS[method]} is inside the first projector domain for '
                    f'{min(known):.1%} of steps (< {MIN_INSIDE_SHARE:.0%}): frozen estimate'),
                    where))
            for key, figures in entry.items():
                if key in QUANTITIES and figures['lag_s'] is None:
                    out.append(ReportWarning(LAG_UNDEFINED, (
                        f'no {key} lag for {LABELS[method]} '
                        f'({figures["lag_caveat"] or "not a finite number"})'), where))
    return out


def _front(points: Sequence[Point]) -> list[dict[str, Any]]:
    return [{'trial': p.number, 'error': json_number(p.error),
             'smoothing': json_number(1.0 / p.noise if p.noise > 0 else math.inf),
             'feasible': p.feasible, 'figures': p.figures, 'values': p.values} for p in points]


def build_report(setup: dict[str, Any], params: dict[str, Any], chosen: dict[str, Point],
                 fronts: dict[str, list[Point]], trials: dict[str, int],
                 results: Sequence[BagResult], warnings: Sequence[ReportWarning],
                 paper: Summary, decision: Decision, choice: EstimatorChoice,
                 judgement: Judgement) -> dict[str, Any]:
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
            'judged_quantities': list(decision.quantities),
            'held_out_error': {m: json_number(v) for m, v in decision.errors.items()},
            'held_out_steady_rmse': {m: {k: json_number(v) for k, v in s.items()}
                                     for m, s in decision.steady_rmse.items()},
        },
        'chosen': {m: _front([p])[0] for m, p in chosen.items()},
        'paper_pooled': {k: json_number(v) for k, v in paper.as_dict().items()},
        'pareto_front': {m: _front(points) for m, points in fronts.items()},
        'judgement': judgement.as_json(),
        'bags': bags,
        'warnings': [w.as_dict() for w in warnings],
    }


def _held_out_lines(report: dict[str, Any]) -> list[str]:
    """Write the first section: the methods on data the search never saw, the verdict."""
    decision = report['decision']
    if not decision['judged']:
        return ['## Held-out check', '', 'None: no held-out rows (--holdout 0) and no '
                '--validate bag; tuned.yaml carries the searched set unjudged.', '']
    judged = decision['judged_quantities']
    lines = ['## Held-out check', '',
             f'On the {report["holdout"]:.0%} of each tuning bag held out of the search'
             + (' and the --validate bags' if report['validation_bags'] else '')
             + ' (steady RMSE pooled over joints; error: the worst quantity relative to eq. 32,'
             ' over every quantity the objective scores or the tuned set changes):',
             '', '| method | ' + ' | '.join(f'{k[0]} steady RMSE ({UNITS[k]})'
                                            for k in judged)
             + ' | error vs eq. 32 |', '|---|' + '---|' * (len(judged) + 1)]
    for method, steady in decision['held_out_steady_rmse'].items():
        lines.append(f'| {LABELS[method]} | '
                     + ' | '.join(cell(steady.get(k), 3) for k in judged)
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
    lines += markdown_lines([ReportWarning(**w) for w in report['warnings']])
    lines += ['## What was judged', '', *(f'- {line}' for line in _judgement_lines(report)), '']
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
    lines += [f'# {line}' for line in _judgement_lines(report)]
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
    lines += ['# Load with: sihd_node --ros-args --params-file tuned.yaml, or '
              'sihd_replay BAG --params tuned.yaml.',
              _yaml({'/**': {'ros__parameters': node}}), '']
    return '\n'.join(lines)


def _judgement_lines(report: dict[str, Any]) -> list[str]:
    """Per quantity tuned, judged or left as it was, and the names written or kept."""
    judgement = report['judgement']
    treatments = [QuantityTreatment(**q) for q in judgement['quantities']]
    return Judgement(tuple(treatments), tuple(judgement['searched_parameters']),
                     tuple(judgement['kept_parameters']),
                     tuple(judgement['changed_parameters']),
                     tuple(judgement['judged_quantities'])).lines()


def _yaml(document: dict[str, Any]) -> str:
    """Block YAML, strings quoted where YAML would read another type (on, 1, a: b)."""
    return yaml.safe_dump(document, sort_keys=False, default_flow_style=False).rstrip('\n')
