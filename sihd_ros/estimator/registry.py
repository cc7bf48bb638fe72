"""The estimators the node can run: one entry each, which every other module reads.

An entry (:class:`Estimator`) is an estimator's value of the ``estimator``
setting, its label, its parameter type and the settings that fill it, the
tuner's search space, its streaming filter (which also runs whole arrays, bit
for bit the same) with the compiled one-call message path, and how a running
filter takes new parameters in place. Every filter gives and takes the common
:class:`~sihd_ros.estimation.motion.JointMotion`, which a run-time switch
carries into the next filter.

A light module: the command lines read the names without loading numpy; the
filters and their compiled paths are imported when first used. The replay's
offline comparisons (Diop et al., backward difference) are not filters the
node runs: they stay replay methods (:mod:`sihd_ros.replay.methods`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import (Any, Callable, Generic, Mapping, Optional, Protocol, TYPE_CHECKING,
                    TypeVar)

if TYPE_CHECKING:  # imported on first use (numpy, numba)
    from sihd_ros.estimation.arrays import Fields, IntArray
    from sihd_ros.estimation.cascade import Cascade
    from sihd_ros.estimation.inputs import ArrayLike, Estimate
    from sihd_ros.estimation.kalman import KalmanFilter
    from sihd_ros.estimation.kalman_params import KalmanParams
    from sihd_ros.estimation.motion import JointMotion
    from sihd_ros.estimation.params import CascadeParams

__all__ = ['DEFAULT', 'Estimator', 'estimator_of', 'ESTIMATORS', 'Filter', 'KALMAN', 'NAMES',
           'Range', 'SIHD2']


@dataclass(frozen=True)
class Range:
    """How the tuner samples one parameter: a kind, and the range of the sampled quantity.

    Attributes:
        kind: ``linear`` or ``log`` (the value itself); ``rate``: θ through
            (1 − θ)/h (1/s); ``ratio``: θb through (1 − θb)/(1 − θ) of the θ
            named by ``of`` (1 − θb at most the tuner's ``MAX_ONE_MINUS_THETA``);
            ``relative``: λ through λ·h/(1 − θ) of the θ named by ``of``;
            ``bandwidth``: the Kalman q through (q/(r·h))^(1/6) (rad/s).
        low, high: The sampled quantity's range (log-uniform but ``linear``).
        of: The θ a ``relative`` λ or a ``ratio`` θb is sampled against.
    """

    kind: str
    low: float
    high: float
    of: Optional[str] = None


class Filter(Protocol):
    """A streaming filter of the estimation core, as the estimator and the replay use it."""

    h: float
    kernel_state: Fields

    @property
    def initialised(self) -> Any:
        """(J,) bool, joints that have received their first input since the last reset."""

    def run(self, y: ArrayLike, h: Optional[ArrayLike] = None,
            reset: Optional[Any] = None) -> Estimate:
        """Filter a block of samples, continuing from the current state."""

    def motion(self) -> JointMotion:
        """Return every joint's state."""

    def start_from(self, motion: JointMotion) -> None:
        """Continue each known joint from ``motion``; the others wait for their next sample."""


class Configured(Protocol):
    """What an entry reads of an estimator configuration (:class:`EstimatorConfig`)."""

    @property
    def params(self) -> CascadeParams:
        """SIHD-2 parameters."""

    @property
    def kalman(self) -> KalmanParams:
        """Kalman noise model."""

    @property
    def sample_period(self) -> float:
        """Nominal step (s)."""


#: An entry's parameter type and filter type.
P = TypeVar('P')
F = TypeVar('F', bound=Filter)


@dataclass(frozen=True)
class Estimator(Generic[P, F]):
    """One estimator the node can run.

    Attributes:
        name: Its value of the ``estimator`` setting (and its key in reports).
        label: Its name in logs, diagnostics, reports and figures.
        settings: The settings it owns, each to the field of its parameters it sets.
        space: How the tuner samples each tunable parameter.
        params_type: Returns the class of its parameters (imported on first use).
        params_of: Its parameters in a configuration.
        build: Its streaming filter of (parameters, J joints, nominal step),
            every joint waiting for its first sample; ``run`` over whole arrays
            is the batch form.
        samples: Returns the compiled function of
            :mod:`~sihd_ros.estimation.sample` that classifies messages and
            steps the filter, its ``kernel_state`` last.
        retune: Give a running filter new parameters in place; False when it
            cannot (a switch then carries each joint's state into a new filter).
        inside_count: Its (J, 2) counts of samples inside each stage's first
            projector domain (SIHD-2), or None.
    """

    name: str
    label: str
    settings: Mapping[str, str]
    space: Mapping[str, Range]
    params_type: Callable[[], type[P]]
    params_of: Callable[[Configured], P]
    build: Callable[[P, int, float], F]
    samples: Callable[[], Callable[..., int]]
    retune: Callable[[F, P], bool]
    inside_count: Callable[[F], Optional[IntArray]]

    def configured(self, config: Configured, n_joints: int,
                   motion: Optional[JointMotion] = None) -> F:
        """Return the filter of ``config`` for ``n_joints``, started from ``motion`` if given."""
        built = self.build(self.params_of(config), n_joints, config.sample_period)
        if motion is not None:
            built.start_from(motion)
        return built


def _cascade_params() -> type[CascadeParams]:
    from sihd_ros.estimation.params import CascadeParams
    return CascadeParams


def _cascade(params: CascadeParams, n_joints: int, h: float) -> Cascade:
    from sihd_ros.estimation.cascade import Cascade
    return Cascade(params, n_joints, h)


def _cascade_samples() -> Callable[..., int]:
    from sihd_ros.estimation.sample import cascade_samples
    return cascade_samples


def _retune_cascade(cascade: Cascade, params: CascadeParams) -> bool:
    cascade.retune(params)  # from the next sample, each stage re-anchored (bumpless)
    return True


def _kalman_params() -> type[KalmanParams]:
    from sihd_ros.estimation.kalman_params import KalmanParams
    return KalmanParams


def _kalman(params: KalmanParams, n_joints: int, h: float) -> KalmanFilter:
    from sihd_ros.estimation.kalman import KalmanFilter
    return KalmanFilter(params, n_joints, h)


def _kalman_samples() -> Callable[..., int]:
    from sihd_ros.estimation.sample import kalman_samples
    return kalman_samples


#: How the tuner samples each SIHD-2 parameter, in units that mean the same at
#: every rate (a dense-search study at 30 Hz–1 kHz: docs/benchmarks.md):
#:
#: * θa through (1 − θa)/h: inside its first projector domain a stage corrects
#:   z1 by (1 − θa)·e per step, a gain per second of (1 − θa)/h; the velocity
#:   optima fall at 5–11 /s at every rate. 1 − θ stays ≤ the tuner's
#:   ``MAX_ONE_MINUS_THETA``; the range holds eq. 32 (θ2 = 0.999 is 0.03 /s at
#:   30 Hz).
#: * θ1b through (1 − θ1b)/(1 − θ1), log-uniform around 1 (θ1b = θ1): searched
#:   apart from θ1 (eq. 27 names two), since at 30 Hz the optimum wants
#:   1 − θ1b ≈ 1.9 (1 − θ1) and the velocity error falls 2.8×; near 1 elsewhere.
#:   As a ratio it leaves θ1's own optimum where it is (sampled absolutely, as
#:   (1 − θ1b)/h², it moved it and lost at 100 Hz).
#: * λ1, λ3 relative to their stage's (1 − θa)/h: at λ·h/(1 − θa) ≥ ≈1 the
#:   first domain holds and λ has no effect at all, below it the explicit branch
#:   acts; the same figure at every rate.
#: * λ2, λ4 absolute: they act as continuous-time gains (λ2 optima ≈ 1e3 at
#:   every rate).
SIHD2_SPACE = {
    'alpha': Range('linear', 0.5, 0.999),
    'mu': Range('log', 0.1, 10.0),
    'theta_1': Range('rate', 0.01, 1000.0),
    'theta_1b': Range('ratio', 0.2, 5.0, of='theta_1'),
    'lambda_1': Range('relative', 1.0, 1e5, of='theta_1'),
    'lambda_2': Range('log', 10.0, 1e6),
    'theta_2': Range('rate', 0.01, 1000.0),
    'theta_2b': Range('rate', 0.01, 1000.0),
    'lambda_3': Range('relative', 0.3, 1e5, of='theta_2'),
    'lambda_4': Range('log', 1.0, 1e5),
}
#: The Kalman filter's jerk density q (rad²/s⁵) through its bandwidth
#: ω = (q / (r·h))^(1/6) rad/s (the angle noise density r·h), log-uniform, at
#: most π/h; r is estimated from the data. The optima fall at 19–37 rad/s.
KALMAN_SPACE = {'jerk_density': Range('bandwidth', 3.0, 300.0)}

#: The SIHD-2 cascade of eq. 27 (the default). Every parameter is a setting of
#: its paper name (eq. 32's names), and every one is searchable.
SIHD2: Estimator[CascadeParams, Cascade] = Estimator(
    'sihd2', 'SIHD-2', {name: name for name in SIHD2_SPACE}, SIHD2_SPACE, _cascade_params,
    lambda config: config.params, _cascade, _cascade_samples, _retune_cascade,
    lambda cascade: cascade.inside_count)
#: The constant-acceleration Kalman filter. A new noise model cannot change in
#: place (the covariance belongs to the old one): the switch carries the state.
KALMAN: Estimator[KalmanParams, KalmanFilter] = Estimator(
    'kalman', 'Kalman', {'kalman.jerk_density': 'jerk_density',
                         'kalman.angle_variance': 'angle_variance'}, KALMAN_SPACE,
    _kalman_params, lambda config: config.kalman, _kalman, _kalman_samples,
    lambda kalman, params: kalman.params == params, lambda kalman: None)

#: The estimators, by the value of the ``estimator`` setting.
ESTIMATORS: dict[str, Estimator[Any, Any]] = {e.name: e for e in (SIHD2, KALMAN)}
#: The values of the ``estimator`` setting, the default first.
NAMES = tuple(ESTIMATORS)
#: The estimator of the ``estimator`` setting's default.
DEFAULT = SIHD2


def estimator_of(params: Any) -> Estimator[Any, Any]:
    """Return the entry whose parameters ``params`` are; ValueError if none."""
    for entry in ESTIMATORS.values():
        if isinstance(params, entry.params_type()):
            return entry
    raise ValueError(f'no estimator takes parameters of type {type(params).__name__}')
