"""The three methods (eq. 32, tuned SIHD-2, tuned Kalman) on one bag: estimates and figures."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Optional

import numpy as np

from sihd_ros.analysis.quantities import json_number
from sihd_ros.estimation import Estimate
from sihd_ros.tune.objectives import (joint_lags, run_method, score, step_transients, summarise,
                                      Summary)
from sihd_ros.tune.recording import Recording

__all__ = ['BagResult', 'compare']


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
            for key, sums in figures.errors.items():
                rmse = [s.rmse()[j] for s in sums]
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
