"""The search space: how each tunable name is sampled, in units that mean the same at any rate.

:data:`SIHD_SPACE` and :data:`KALMAN_SPACE` give each name's kind and range;
:func:`dimensions` turns them into Optuna's dimensions at a recording's
median step; :func:`with_values` puts sampled values into a base set.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Iterable, Mapping, Optional, Sequence

from sihd_ros.analysis.quantities import QUANTITIES
from sihd_ros.estimation import CascadeParams
from sihd_ros.estimator.registry import KALMAN, Range, SIHD2
from sihd_ros.tune.choices import ALL

__all__ = ['changed_names', 'Dimension', 'dimensions', 'HAND_POINTS', 'KALMAN_SPACE',
           'MAX_ONE_MINUS_THETA', 'moved_by', 'MOVES', 'parse_tune', 'Range', 'searchable',
           'SIHD_SPACE', 'STAGE_2', 'with_values']


#: The names of differentiator 2 (the acceleration stage).
STAGE_2 = ('lambda_3', 'lambda_4', 'theta_2', 'theta_2b')
#: How each tunable name is sampled (:class:`~sihd_ros.estimator.registry.Range`): the
#: estimators' search spaces, in units that mean the same at every rate.
SIHD_SPACE = SIHD2.space
KALMAN_SPACE = KALMAN.space


#: The quantities each tunable name moves: stage 2 takes stage 1's velocity, so
#: a stage-1 name (and α, μ, shared by both stages) moves both, a stage-2 name
#: the acceleration only (the Kalman filter's q moves both).
MOVES = {name: ('acceleration',) if name in STAGE_2 else ('velocity', 'acceleration')
         for name in (*SIHD_SPACE, 'jerk_density')}


#: Largest 1 − θ sampled (θ ≥ 0.05).
MAX_ONE_MINUS_THETA = 0.95


#: Starting points tried first: eq. 32 itself and the one-number hand changes
#: of the design notes §8 (θ1 = 0.995, both of its projectors; θ2 = 0.99).
HAND_POINTS: tuple[dict[str, float], ...] = ({}, {'theta_1': 0.995},
                                             {'theta_1': 0.995, 'theta_2': 0.99})


#: Optuna's name of each kind's sampled quantity, from the parameter's name.
_KEYS = {'rate': '(1-{name})/h', 'bandwidth': 'bandwidth',
         'relative': '{name}*h/(1-{of})', 'ratio': '(1-{name})/(1-{of})'}


@dataclass(frozen=True)
class Dimension:
    """One sampled parameter: Optuna's name and range, and the map to the parameter.

    Attributes:
        name: The parameter.
        kind: See :class:`Range`.
        key: Optuna's name of the sampled quantity.
        low, high: Its range (rate bounds applied).
        of: The θ of a ``relative`` λ or a ``ratio`` θb.
    """

    name: str
    kind: str
    key: str
    low: float
    high: float
    of: Optional[str] = None

    @property
    def log(self) -> bool:
        """Whether the quantity is sampled log-uniformly."""
        return self.kind != 'linear'

    def value(self, sampled: float, step: float, angle_variance: float,
              theta: float = math.nan) -> float:
        """Return the parameter's value of a sampled quantity (``theta``: the θ of ``of``)."""
        if self.kind == 'rate':
            return 1.0 - sampled * step
        if self.kind == 'relative':
            return sampled * (1.0 - theta) / step
        if self.kind == 'ratio':
            return max(1.0 - sampled * (1.0 - theta), 1.0 - MAX_ONE_MINUS_THETA)
        if self.kind == 'bandwidth':
            return float(sampled ** 6 * angle_variance * step)
        return sampled

    def sampled(self, value: float, step: float, angle_variance: float,
                theta: float = math.nan) -> float:
        """Return the sampled quantity of a parameter value (the inverse of :meth:`value`)."""
        if self.kind == 'rate':
            return (1.0 - value) / step
        if self.kind == 'relative':
            return value * step / (1.0 - theta)
        if self.kind == 'ratio':
            return (1.0 - value) / (1.0 - theta)
        if self.kind == 'bandwidth':
            return float((value / (angle_variance * step)) ** (1.0 / 6.0))
        return value


def dimensions(space: Mapping[str, Range], step: float) -> tuple[Dimension, ...]:
    """Return the sampled dimensions of a space at a median sample step ``step`` (s).

    A ``relative`` λ or ``ratio`` θb comes after the θ it is sampled against.
    """
    caps = {'rate': MAX_ONE_MINUS_THETA / step, 'bandwidth': math.pi / step}
    out = []
    for name, spec in sorted(space.items(), key=lambda item: item[1].of is not None):
        high = min(spec.high, caps.get(spec.kind, math.inf))
        key = _KEYS.get(spec.kind, '{name}').format(name=name, of=spec.of)
        out.append(Dimension(name, spec.kind, key, min(spec.low, high), high, spec.of))
    return tuple(out)


def parse_tune(text: str) -> tuple[str, ...]:
    """``all`` or comma-separated parameter names; ValueError names an unknown one."""
    names = ALL if text.strip() == 'all' else tuple(
        n.strip() for n in text.split(',') if n.strip())
    unknown = [n for n in names if n not in SIHD_SPACE]
    if unknown or not names:
        raise ValueError(f'--tune {text!r}: unknown parameter(s) {unknown}; choose from '
                         f'{", ".join(SIHD_SPACE)} or all')
    return tuple(dict.fromkeys(names))


def with_values(base: CascadeParams, values: Mapping[str, float]) -> CascadeParams:
    """Return ``base`` with some values set; θb follows θ unless set apart in ``base``."""
    paper = base.to_paper()
    for stage in ('1', '2'):
        if (f'theta_{stage}b' not in values
                and paper[f'theta_{stage}b'] == paper[f'theta_{stage}']):
            del paper[f'theta_{stage}b']
    paper.update(values)
    return CascadeParams.paper(**paper)


def moved_by(names: Iterable[str]) -> tuple[str, ...]:
    """Return the quantities (in :data:`QUANTITIES` order) some of ``names`` move."""
    moved = {quantity for name in names for quantity in MOVES[name]}
    return tuple(key for key in QUANTITIES if key in moved)


def searchable(names: Sequence[str], quantities: Sequence[str]) -> tuple[str, ...]:
    """Return the ``names`` that move a scored quantity (the others keep their base values).

    A name that moves only quantities the search does not score would be
    written unjudged (stage 2 tuned on velocity alone flattened the
    acceleration: issue #26).
    """
    return tuple(name for name in names if set(MOVES[name]) & set(quantities))


def changed_names(base: CascadeParams, written: CascadeParams) -> tuple[str, ...]:
    """Return the paper's names whose values differ between two sets, in the paper's order."""
    before, after = base.to_paper(), written.to_paper()
    return tuple(name for name in after if after[name] != before[name])
