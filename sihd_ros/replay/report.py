"""``report.json`` and ``report.md``: the paper's Table 1 and the comparisons."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from typing import Any, Optional, Sequence

import numpy as np

from sihd_ros.bags.reader import JointStates
from sihd_ros.estimation import timing
from sihd_ros.estimation.domains import inside_shares, MIN_INSIDE_SHARE
from sihd_ros.messages.names import NODE_ESTIMATES, NODE_STATES
from sihd_ros.replay.methods import cell, json_number, LABELS, QUANTITIES, UNITS
from sihd_ros.replay.pipeline import ReplayData, ReplayOptions
from sihd_ros.replay.windows import row_times_ns, stamp_span
from sihd_ros.report_warnings import (DEGENERATE_PROJECTOR, DIOP_NOT_COVERED, LAG_UNDEFINED,
                                      markdown_lines, ReportWarning, SIGMA_WINDOW_MOVED,
                                      STALE_SAMPLES, UNEVEN_SAMPLING)
from sihd_ros.settings import EstimatorConfig

#: A joint whose Diop velocity stays below this (rad/s) is at rest: no lag is defined.
REST_SPEED = 1e-3
#: Share of a joint's samples repeating the previous position above which the
#: report warns (a noisy, quantised encoder repeats by chance: 12–22 % in the
#: simulated CRAFT bags).
STALE_WARN_SHARE = 0.3


#: Fewest samples both series have, overall and at a shift, for a lag to be scored.
MIN_OVERLAP = 16


def fft_length(n: int) -> int:
    """Smallest 5-smooth integer (2^i 3^j 5^k) >= ``n``: a fast FFT size."""
    best = 1 << max(0, int(n - 1).bit_length())
    fives = 1
    while fives < best:
        threes = fives
        while threes < best:
            twos = threes
            while twos < n:
                twos *= 2
            best = min(best, twos)
            threes *= 3
        fives *= 5
    return best


def lag_limit(size: int, step: float, max_lag: float) -> int:
    """Largest shift (samples) the lag search tries: ``max_lag`` s, within the series."""
    return max(1, min(size - 1, int(round(max_lag / step))))


def estimate_lag(estimate: np.ndarray, reference: np.ndarray, step: float,
                 max_lag: float = 1.0) -> Optional[float]:
    """Delay (s) of ``estimate`` behind ``reference``, by cross-correlation.

    Both are sampled every ``step`` s; the peak of :func:`lag_correlation` is
    refined by a parabola through its neighbours. Positive: ``estimate`` lags.
    """
    limit = lag_limit(estimate.size, step, max_lag)
    values = lag_correlation(estimate, reference, limit)
    if values is None:
        return None
    peak = int(np.argmax(values))
    if not np.isfinite(values[peak]):
        return None
    shift = float(peak - limit)
    if 0 < peak < values.size - 1:
        left, right = values[peak - 1], values[peak + 1]
        curvature = left - 2 * values[peak] + right
        if np.isfinite(curvature) and curvature < 0:
            shift += 0.5 * (left - right) / curvature
    return shift * step


def lag_correlation(estimate: np.ndarray, reference: np.ndarray,
                    limit: int) -> Optional[np.ndarray]:
    """Correlation of ``estimate[t + lag]`` with ``reference[t]``, lag = -limit … limit.

    NaN samples are missing ones: the series keep their time axis (a NaN counts
    as zero) and each shift is normalised over the samples both series have at
    that shift, so gaps (``--skip-stale`` leaves SIHD-2 NaN at skipped samples)
    do not shorten the time between the others. Pearson without removing means:
    a shifted copy scores exactly 1 at its shift, whatever the record length and
    the gaps. -inf where a shift has fewer than ``MIN_OVERLAP`` common samples or
    no energy; None when the series have no common non-zero samples.
    """
    estimate, reference = (np.asarray(x, dtype=float) for x in (estimate, reference))
    has_a, has_b = np.isfinite(estimate), np.isfinite(reference)
    both = has_a & has_b
    if both.sum() < MIN_OVERLAP or not (estimate[both].any() and reference[both].any()):
        return None
    a, b = np.where(has_a, estimate, 0.0), np.where(has_b, reference, 0.0)
    n = a.size
    lags = np.arange(-limit, limit + 1)
    # n + limit points: the circular correlation equals the linear one at every lag here.
    size = fft_length(n + limit)
    series = {'a': a, 'b': b}
    spectra: dict[str, np.ndarray] = {}

    def at_lags(x: str, y: str) -> np.ndarray:
        """``sum_t x[t + lag] y[t]`` at each lag."""
        for name in (x, y):
            if name not in spectra:
                spectra[name] = np.fft.rfft(series[name], size)
        c = np.fft.irfft(spectra[x] * np.conj(spectra[y]), size)
        return np.r_[c[-limit:], c[:limit + 1]]

    correlation = at_lags('a', 'b')
    if both.all():  # no gap: the sums over each overlap are differences of running sums
        running_a, running_b = (np.r_[0.0, np.cumsum(x * x)] for x in (a, b))
        ahead = np.maximum(lags, 0)  # estimate[ahead:n - behind] meets reference[behind:…]
        behind = np.maximum(-lags, 0)
        energy_a = running_a[n - behind] - running_a[ahead]
        energy_b = running_b[n - ahead] - running_b[behind]
        overlap = n - np.abs(lags)
    else:
        series.update(aa=a * a, bb=b * b, ma=has_a.astype(float), mb=has_b.astype(float))
        energy_a, energy_b = at_lags('aa', 'mb'), at_lags('ma', 'bb')
        overlap = np.rint(at_lags('ma', 'mb'))
    # Round-off leaves ~1e-16 of the total where the overlap holds no energy.
    scored = ((overlap >= MIN_OVERLAP) & (energy_a > 1e-9 * energy_a.max())
              & (energy_b > 1e-9 * energy_b.max()))
    values = np.full(lags.size, -np.inf)
    values[scored] = correlation[scored] / np.sqrt(energy_a[scored] * energy_b[scored])
    return values


def lag_caveat(estimate: np.ndarray, reference: np.ndarray, lag: Optional[float],
               step: float, at_rest: bool, max_lag: float = 1.0) -> Optional[str]:
    """Why ``lag`` (from :func:`estimate_lag`) means nothing, or None when it holds."""
    if at_rest:
        return f'at rest (|Diop velocity| < {REST_SPEED:g} rad/s throughout)'
    if lag is None:
        return 'too few overlapping samples, or a zero signal'
    limit = lag_limit(estimate.size, step, max_lag) * step
    if abs(lag) >= limit - 1e-9 * step:
        return f'the correlation peaks at the search limit (±{limit:g} s)'
    return None


def input_summary(states: JointStates, data: ReplayData) -> dict[str, Any]:
    """Sample count, duration, rate, jitter, gaps and rejections of the input."""
    stamps = states.stamps_ns
    estimator = data.estimator
    # Steps on the time axis of the replay; duration and rate from the non-zero stamps.
    steps = np.diff(row_times_ns(stamps, estimator.config.sample_period)) * 1e-9
    positive = steps[steps > 0]
    median = float(np.median(positive)) if positive.size else None
    duration, spanned_rows = stamp_span(stamps)
    present = np.isfinite(states.motor_angles).sum(axis=0)
    status = estimator.status_count.sum(axis=0)
    rejected = dict(sorted(states.rejected.items()))
    rejected.update({k: v for k, v in estimator.rejected.items() if v})
    return {
        'messages': states.messages,
        'samples': int(stamps.size),
        'joint_samples': int(np.isfinite(states.motor_angles).sum()),
        'duration_s': json_number(duration),
        'rate_hz': json_number(spanned_rows / duration) if duration > 0 else None,
        'step_median_s': median,
        'step_mean_s': json_number(duration / spanned_rows) if duration > 0 else None,
        'step_range_s': [data.sampling.low, data.sampling.high] if median else None,
        'uniform_sampling': data.sampling.uniform,
        'stamp_jitter_s': json_number(float(np.std(positive - median))) if median else None,
        'gaps': int((steps > 1.5 * median).sum()) if median else 0,
        'longest_gap_s': json_number(float(steps.max())) if steps.size else None,
        'resets': estimator.resets(),
        'samples_by_status': {name: int(status[code])
                              for code, name in enumerate(timing.STATUS_NAMES)},
        'rejected': {k: int(v) for k, v in rejected.items()},
        'unknown_joint_names': int(states.unknown_names),
        'stale_samples': {name: {'count': int(count), 'share': json_number(count / max(n, 1))}
                          for name, count, n in zip(data.joint_names, estimator.stale_count,
                                                    present)},
        'skip_stale': estimator.config.skip_stale,
    }


def build_report(states: JointStates, data: ReplayData, config: EstimatorConfig,
                 options: ReplayOptions, bag: str, has_truth: bool,
                 warnings: Sequence[ReportWarning] = ()) -> dict[str, Any]:
    """Build the whole ``report.json`` document.

    Args:
        states: The input.
        data: What the replay gathered.
        config: The configuration used.
        options: The replay's options.
        bag: The bag's path, as given.
        has_truth: Whether the bag has ground truth.
        warnings: Warnings found before the replay (reading, joints); the
            report's own follow them.
    """
    joints: dict[str, Any] = {}
    seconds = data.series('seconds')
    # The series are every ``every``-th row: their mean step converts shifts in
    # rows to seconds (the median step is off by mean/median on uneven stamps).
    lag_step = (float(seconds[-1] - seconds[0]) / (seconds.size - 1) if seconds.size > 1
                and seconds[-1] > seconds[0] else data.diop_step * data.every)
    estimator = data.estimator
    shares = inside_shares(data.filters['sihd2'].inside_count, estimator.stepped_count)
    undefined_lags = []
    sihd2 = {key: data.series(f'sihd2.{key}') for key in QUANTITIES}
    diop = {key: data.series(f'diop.{key}') for key in QUANTITIES}
    pairs = [(key, j) for j in range(len(config.joint_names)) for key in QUANTITIES]
    with ThreadPoolExecutor(2) as pool:  # numpy's FFTs release the GIL
        lags = dict(zip(pairs, pool.map(lambda pair: estimate_lag(
            sihd2[pair[0]][:, pair[1]], diop[pair[0]][:, pair[1]], lag_step), pairs)))
    for j, name in enumerate(config.joint_names):
        entry: dict[str, Any] = {'sigma': {}, 'sihd2_vs_diop': {}, 'inside_first_domain': {
            f'stage_{stage + 1}': json_number(shares[j, stage]) for stage in (0, 1)}}
        speed = np.abs(diop['velocity'][:, j])
        speed = speed[np.isfinite(speed)]
        at_rest = bool(speed.size and speed.max() < REST_SPEED)
        for key in QUANTITIES:
            entry['sigma'][key] = {}
            for method in data.methods:
                values = np.concatenate(data.window_values[(key, method)])[:, j]
                values = values[np.isfinite(values)]
                entry['sigma'][key][method] = json_number(np.std(values)) if values.size > 1 \
                    else None
            sums = data.agreement[key]
            lag = lags[(key, j)]
            caveat = lag_caveat(sihd2[key][:, j], diop[key][:, j], lag, lag_step, at_rest)
            if caveat is not None:
                undefined_lags.append(f'{name} {key} ({caveat})')
            entry['sihd2_vs_diop'][key] = {
                'rmse': json_number(sums.rmse()[j]),
                'max_abs_difference': json_number(sums.largest[j]) if sums.count[j] else None,
                'lag_s': None if caveat is not None else json_number(lag),
            }
        if has_truth:
            entry['ground_truth_rmse'] = {
                key: {method: json_number(data.truth_error[(key, method)].rmse()[j])
                      for method in data.methods} for key in QUANTITIES}
        joints[name] = entry
    info = input_summary(states, data)
    found = list(warnings) + data.warnings + _findings(data, info, joints, shares,
                                                       undefined_lags)
    return {
        'bag': bag,
        'methods': list(data.methods),
        'node_estimator': data.node_method,
        'warnings': [w.as_dict() for w in found],
        'window_s': list(data.window),
        'window_chosen_by': 'option' if options.window is not None else (
            'quietest_span' if any(w.code == SIGMA_WINDOW_MOVED for w in data.warnings)
            else 'paper'),
        'window_samples': int(np.concatenate(
            data.window_values[('velocity', 'sihd2')]).shape[0]),
        'lag_resolution_s': lag_step,
        'duration_covered_s': json_number(seconds[-1] - seconds[0]) if seconds.size else None,
        'parameters': {
            **config.params.to_paper(), 'joint_names': list(config.joint_names),
            'gear_ratio': config.gear_ratio, 'sample_period': config.sample_period,
            'max_gap': config.max_gap, 'skip_stale': config.skip_stale,
            'estimator': config.estimator, 'kalman.jerk_density': config.kalman.jerk_density,
            'kalman.angle_variance': config.kalman.angle_variance,
            'diop_window': data.diop_window, 'diop_span_s': data.diop_window * data.diop_step,
            'diop_degree': options.diop_degree, 'diop_at': options.diop_at,
            'diop_step_s': data.diop_step,
        },
        'input': info,
        'joints': joints,
    }


def _findings(data: ReplayData, info: dict[str, Any], joints: dict[str, Any],
              shares: np.ndarray, undefined_lags: list[str]) -> list[ReportWarning]:
    """Return the warnings the replay's own figures call for."""
    found = []
    stale = {name: v for name, v in info['stale_samples'].items()
             if (v['share'] or 0.0) >= STALE_WARN_SHARE}
    if stale:
        what = ', '.join(f'{name} {v["share"]:.1%}' for name, v in stale.items())
        action = ('skipped (--skip-stale): the estimator stepped over the real update '
                  'interval' if info['skip_stale'] else 'used as new samples; --skip-stale '
                  'steps over them')
        found.append(ReportWarning(STALE_SAMPLES, (
            f'samples repeat the previous position exactly with a new stamp ({what}), as when '
            f'a driver publishes faster than its encoder updates; {action}')))
    sampling = data.sampling
    if not sampling.uniform:
        found.append(ReportWarning(UNEVEN_SAMPLING, (
            f'steps of {sampling.low * 1e3:.4g}–{sampling.high * 1e3:.4g} ms (median '
            f'{sampling.median * 1e3:.4g}, mean {sampling.mean * 1e3:.4g}): Diop is fit on '
            f'the real stamps (resampled every {data.diop_step * 1e3:.4g} ms); SIHD-2 and '
            'backward difference use each step')))
    rows = data.stamps_ns.size
    uncovered = [name for name, entry in joints.items()
                 if entry['sigma']['velocity']['diop'] is None]
    if rows <= data.diop_window:
        found.append(ReportWarning(DIOP_NOT_COVERED, (
            f'Diop needs {data.diop_window + 1} samples '
            f'({data.diop_window * data.diop_step:.3g} s) and the recording has {rows}: no '
            'Diop estimate, no SIHD-2 vs Diop comparison; shorten --diop-span')))
    elif uncovered:
        found.append(ReportWarning(DIOP_NOT_COVERED, (
            f'no Diop estimate in the σ window {data.window[0]:g}–{data.window[1]:g} s for '
            f'{", ".join(uncovered)}: its {data.diop_window * data.diop_step:.3g} s window '
            'does not fit there; move --window or shorten --diop-span')))
    if undefined_lags:
        found.append(ReportWarning(LAG_UNDEFINED, (
            'lag_s is null for ' + '; '.join(undefined_lags))))
    degenerate = [f'{name} stage {stage + 1} {shares[j, stage]:.1%}'
                  for j, name in enumerate(data.joint_names) for stage in (0, 1)
                  if shares[j, stage] < MIN_INSIDE_SHARE]
    if degenerate:
        found.append(ReportWarning(DEGENERATE_PROJECTOR, (
            f'share of steps inside the first projector domain (E = 1) under '
            f'{MIN_INSIDE_SHARE:.0%}: {", ".join(degenerate)}; z2 is then rarely updated and '
            'the estimate stays near its start (check θ and λ for this rate)')))
    return found


def table_1(report: dict[str, Any]) -> list[str]:
    """Markdown rows of Table 1: σ of velocity and acceleration per joint and method."""
    window = report['window_s']
    methods = report['methods']
    lines = [f'Standard deviation in {window[0]:g}–{window[1]:g} s '
             f'({report["window_samples"]} samples)', '',
             '| joint | ' + ' | '.join(
                 f'σ {LABELS[m]} ({UNITS[key]})' for key in QUANTITIES for m in methods) + ' |',
             '|---' * (1 + len(QUANTITIES) * len(methods)) + '|']
    for name, entry in report['joints'].items():
        cells = [cell(entry['sigma'][key][m]) for key in QUANTITIES for m in methods]
        lines.append(f'| {name} | ' + ' | '.join(cells) + ' |')
    return lines


def node_topics_line(report: dict[str, Any]) -> str:
    """Which estimator the node's topics of ``estimates/`` carry, in words."""
    method = report['node_estimator']
    return (f'`{NODE_STATES}` and `{NODE_ESTIMATES}` in `estimates/` carry the '
            f'**{LABELS[method]}** estimate (`estimator: {method}`), as sihd_node with these '
            'parameters publishes it.')


def markdown(report: dict[str, Any]) -> str:
    """``report.md``: the same content as readable tables, Table 1 first."""
    lines = [f'# sihd_replay report: {report["bag"]}', '', node_topics_line(report), '']
    lines += markdown_lines(ReportWarning(**w) for w in report['warnings'])
    lines += ['## Table 1', '']
    lines += table_1(report)
    lines += ['', '## SIHD-2 vs Diop et al.', '',
              '| joint | quantity | RMSE | max abs difference | lag (s) |',
              '|---|---|---|---|---|']
    for name, entry in report['joints'].items():
        for key in QUANTITIES:
            a = entry['sihd2_vs_diop'][key]
            lines.append(f'| {name} | {key} ({UNITS[key]}) | {cell(a["rmse"])} | '
                         f'{cell(a["max_abs_difference"])} | {cell(a["lag_s"])} |')
    if any('ground_truth_rmse' in e for e in report['joints'].values()):
        lines += ['', '## RMSE against ground truth', '',
                  '| joint | quantity | ' + ' | '.join(LABELS[m] for m in report['methods'])
                  + ' |', '|---' * (2 + len(report['methods'])) + '|']
        for name, entry in report['joints'].items():
            for key in QUANTITIES:
                r = entry['ground_truth_rmse'][key]
                lines.append(f'| {name} | {key} ({UNITS[key]}) | '
                             + ' | '.join(cell(r[m]) for m in report['methods']) + ' |')
    info = report['input']
    lines += ['', '## Input', '', '| item | value |', '|---|---|']
    for key in ('messages', 'samples', 'joint_samples', 'duration_s', 'rate_hz',
                'step_median_s', 'step_mean_s', 'stamp_jitter_s', 'gaps', 'longest_gap_s',
                'resets', 'unknown_joint_names'):
        value = info[key]
        lines.append(f'| {key} | {cell(value) if isinstance(value, float) else value} |')
    for reason, count in info['rejected'].items():
        lines.append(f'| rejected: {reason} | {count} |')
    for name, stale in info['stale_samples'].items():
        lines.append(f'| stale samples: {name} | {stale["count"]} ({cell(stale["share"])}) |')
    lines += ['', '## Parameters', '', '| name | value |', '|---|---|']
    lines += [f'| {k} | {v} |' for k, v in report['parameters'].items()]
    return '\n'.join(lines) + '\n'
