"""One trial of the multi-objective search: a sampled set run over the recordings and scored.

Two objectives, both minimised and unit-free:

* **error**: the largest, over the objective's quantities, of the steady
  RMSE (step windows left out) divided by eq. 32's on the same bags;
* **noise**: the largest, over those quantities and every joint and bag, of
  1 / the smoothing ratio normalised to 1 kHz (backward difference's noise
  over the method's, times (h / 1 ms)^1.5 for velocity, ^2.5 for
  acceleration: the same figure for the same noise bandwidth at any rate).

The parameters are sampled in units that mean the same at any rate
(:mod:`sihd_ros.tune.space`). A trial is feasible when every normalised
smoothing ratio is at least ``min_smoothing`` (0 by default: against a
fitting reference the error already counts the noise), (SIHD-2) both stages
of every joint are inside the first projector domain for at least
:data:`~sihd_ros.estimation.domains.MIN_INSIDE_SHARE` of the steps, and its
overshoot is within ``max_overshoot``. Which feasible trial is chosen is
:func:`sihd_ros.tune.choose.choose_set`'s.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import functools
import math
from typing import Mapping, Optional, Sequence, TYPE_CHECKING

from sihd_ros.estimation import CascadeParams
from sihd_ros.estimation.domains import MIN_INSIDE_SHARE
from sihd_ros.estimation.kalman import KalmanParams
from sihd_ros.estimator.registry import ESTIMATORS, KALMAN, SIHD2
from sihd_ros.tune.objectives import evaluate, Params, relative_error, Summary
from sihd_ros.tune.recording import Recording
from sihd_ros.tune.space import Dimension, dimensions, HAND_POINTS, SIHD_SPACE, with_values

if TYPE_CHECKING:  # Optuna is imported when a search runs
    from optuna.trial import Trial

__all__ = ['Task']


@dataclass(frozen=True)
class Task:
    """Everything a trial needs; forked worker processes inherit it whole.

    Attributes:
        recordings: The tuning bags.
        method: ``sihd2`` or ``kalman``.
        names: Names tuned (SIHD-2), or the Kalman space's.
        base: Parameters of the names not tuned (SIHD-2).
        angle_variance: r of the Kalman baseline (rad²).
        quantities: The objective's quantities.
        paper_error: Eq. 32's steady RMSE per quantity (the error's unit).
        min_smoothing: Least smoothing ratio, normalised to 1 kHz
            (:func:`~sihd_ros.tune.objectives.normalised_smoothing`), of a feasible trial.
        step: Median sample step of the recordings (s), the unit of the rates.
        max_overshoot: Largest velocity overshoot at a step, over the jump, of a
            feasible trial (None: no limit).
        start_point: Trials are starting points (marked so in their attributes).
        base_point: The starting point is the base set itself.
    """

    recordings: tuple[Recording, ...]
    method: str
    names: tuple[str, ...]
    base: CascadeParams
    angle_variance: float
    quantities: tuple[str, ...]
    paper_error: dict[str, float]
    min_smoothing: float
    step: float
    max_overshoot: Optional[float] = None
    start_point: bool = False
    base_point: bool = False

    @functools.cached_property
    def space(self) -> tuple[Dimension, ...]:
        """The sampled dimensions, widened to hold the starting points.

        Eq. 32's θ1b = 0.9 sits on the top of its range at 1 kHz, and a base
        ``--params`` set may sit outside: a starting point must be a trial as given.
        """
        if self.method != SIHD2.name:
            return dimensions(ESTIMATORS[self.method].space, self.step)
        space = dimensions({name: SIHD_SPACE[name] for name in self.names}, self.step)
        starts = [self._sampled(space, point) for point in self.starting_points]
        return tuple(replace(
            d, low=min([d.low] + [s[d.key] for s in starts]),
            high=max([d.high] + [s[d.key] for s in starts])) for d in space)

    @property
    def starting_points(self) -> tuple[dict[str, float], ...]:
        """The :data:`HAND_POINTS` within the tuned names (SIHD-2), tried first."""
        if self.method != SIHD2.name:
            return ()
        return tuple(p for p in HAND_POINTS if set(p) <= set(self.names))

    def params(self, values: Mapping[str, float]) -> Params:
        """Parameters of a trial from its Optuna values."""
        paper = self.base.to_paper()
        plain: dict[str, float] = {}
        for d in self.space:  # a relative λ after its θ
            theta = plain.get(d.of, paper[d.of]) if d.of else math.nan
            plain[d.name] = d.value(values[d.key], self.step, self.angle_variance, theta)
        if self.method == KALMAN.name:
            return KalmanParams(jerk_density=plain['jerk_density'],
                                angle_variance=self.angle_variance)
        return with_values(self.base, plain)

    def optuna_values(self, point: Mapping[str, float]) -> dict[str, float]:
        """Optuna values of a point given in parameter names (for enqueued trials).

        A θb the point does not give follows its θ, as in :func:`with_values`.
        """
        return self._sampled(self.space, point)

    def _sampled(self, space: Sequence[Dimension], point: Mapping[str, float]
                 ) -> dict[str, float]:
        paper = self.base.to_paper()
        plain = {**paper, **point}
        for stage in ('1', '2'):
            if f'theta_{stage}' in point and f'theta_{stage}b' not in point:
                plain[f'theta_{stage}b'] = point[f'theta_{stage}']
        return {d.key: d.sampled(plain[d.name], self.step, self.angle_variance,
                                 plain[d.of] if d.of else math.nan) for d in space}

    def objectives(self, summary: Summary
                   ) -> tuple[float, float, dict[str, float], list[float]]:
        """(error, noise, named constraints ≤ 0 when feasible, error ratio per quantity)."""
        ratios = [summary.steady_rmse[k] / self.paper_error[k] for k in self.quantities]
        if not all(math.isfinite(r) for r in ratios):
            ratios = [math.inf] * len(ratios)
        error = relative_error(summary.steady_rmse, self.paper_error, self.quantities)
        smoothing = min(summary.normalised_smoothing[k] for k in self.quantities)
        noise = 1.0 / smoothing if smoothing > 0 else math.inf
        constraints = {'smoothing': self.min_smoothing * noise - 1.0}
        if summary.min_share is not None:
            constraints['inside_share'] = MIN_INSIDE_SHARE - summary.min_share
        if self.max_overshoot is not None:
            constraints['overshoot'] = (summary.max_peak or 0.0) - self.max_overshoot
        if not all(math.isfinite(v) for v in (error, noise, *constraints.values())):
            return (math.inf, math.inf, dict.fromkeys(constraints, math.inf),
                    [math.inf] * len(ratios))
        return error, noise, constraints, ratios

    def __call__(self, trial: Trial) -> tuple[float, ...]:
        """Run one trial (the Optuna objective): each quantity's error ratio, then noise.

        The search sees the quantities apart (so that it explores sets better in
        one without being worse in the other); the front and the choice use
        the worst of them, stored as the ``error`` attribute.
        """
        values = {d.key: trial.suggest_float(d.key, d.low, d.high, log=d.log)
                  for d in self.space}
        summary = evaluate(self.recordings, self.params(values))
        error, noise, constraints, ratios = self.objectives(summary)
        for key, value in {**summary.as_dict(), 'error': error,
                           'start_point': float(self.start_point),
                           'base_point': float(self.base_point)}.items():
            trial.set_user_attr(key, value if math.isfinite(value) else None)
        for key, value in constraints.items():
            trial.set_constraint(key, value)
        return (*ratios, noise)
