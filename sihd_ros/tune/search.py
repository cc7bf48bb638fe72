"""The multi-objective search (Optuna): parameter spaces, trials, workers, the Pareto front.

Two objectives, both minimised and unit-free:

* **error**: the largest, over the objective's quantities, of the steady
  RMSE (step windows left out) divided by eq. 32's on the same bags;
* **noise**: the largest, over those quantities and every joint and bag, of
  1 / the smoothing ratio normalised to 1 kHz (backward difference's noise
  over the method's, times (h / 1 ms)^1.5 for velocity, ^2.5 for
  acceleration: the same figure for the same noise bandwidth at any rate).

The parameters are sampled in units that mean the same at any rate
(:data:`SIHD_SPACE`, :data:`KALMAN_SPACE`).

A trial is feasible when every normalised smoothing ratio is at least
``min_smoothing`` (0 by default: against a fitting reference the error already
counts the noise) and (SIHD-2) both stages of every joint are inside the first
projector domain for at least
:data:`~sihd_ros.estimation.domains.MIN_INSIDE_SHARE` of the steps. Admissible
are the feasible trials at least as good, in every objective quantity, as the
base set (eq. 32 unless ``--params`` says otherwise) and as the best feasible
starting point (the base and the hand changes of :data:`HAND_POINTS`, tried
first): the search may not trade one quantity's accuracy for the other's
against a set already known. The chosen set is the least noisy admissible
trial whose error is within ``margin`` of the least.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import functools
import math
import multiprocessing
from pathlib import Path
import time
from types import ModuleType
from typing import Any, Callable, Mapping, Optional, Sequence, TYPE_CHECKING
import warnings

from sihd_ros.estimation import CascadeParams
from sihd_ros.estimation.domains import MIN_INSIDE_SHARE
from sihd_ros.estimation.kalman import KalmanParams
from sihd_ros.tune.choices import ALL
from sihd_ros.tune.data import Recording
from sihd_ros.tune.objectives import evaluate, Params, relative_error, Summary

if TYPE_CHECKING:  # Optuna is imported when a search runs
    from optuna.storages import BaseStorage
    from optuna.study import Study
    from optuna.trial import FrozenTrial, Trial

#: One requirement everywhere: setup.py's range (Ubuntu's python3-optuna 3.5 is older).
OPTUNA_HINT = ("sihd_tune needs Optuna 5: python3 -m pip install 'optuna>=5,<6' (in a "
               "virtual environment, or with --user); Ubuntu's python3-optuna (3.5) is too old")


@dataclass(frozen=True)
class Range:
    """How one tunable name is sampled: a kind, and the range of the sampled quantity.

    Attributes:
        kind: ``linear`` or ``log`` (the value itself); ``rate``: θ through
            (1 − θ)/h (1/s); ``ratio``: θb through (1 − θb)/(1 − θ) of the θ
            named by ``of`` (1 − θb at most :data:`MAX_ONE_MINUS_THETA`);
            ``relative``: λ through λ·h/(1 − θ) of the θ named by ``of``;
            ``bandwidth``: the Kalman q through (q/(r·h))^(1/6) (rad/s).
        low, high: The sampled quantity's range (log-uniform but ``linear``).
        of: The θ a ``relative`` λ or a ``ratio`` θb is sampled against.
    """

    kind: str
    low: float
    high: float
    of: Optional[str] = None


#: How each tunable name is sampled, in units that mean the same at every rate
#: (a dense-search study at 30 Hz–1 kHz: README, Tuning):
#:
#: * θa through (1 − θa)/h: inside its first projector domain a stage corrects
#:   z1 by (1 − θa)·e per step, a gain per second of (1 − θa)/h; the velocity
#:   optima fall at 5–11 /s at every rate. 1 − θ stays ≤
#:   :data:`MAX_ONE_MINUS_THETA`; the range holds eq. 32 (θ2 = 0.999 is
#:   0.03 /s at 30 Hz).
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
SIHD_SPACE = {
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
#: The Kalman baseline's jerk density q (rad²/s⁵) through its bandwidth
#: ω = (q / (r·h))^(1/6) rad/s (the angle noise density r·h), log-uniform, at
#: most π/h; r is estimated from the data. The optima fall at 19–37 rad/s.
KALMAN_SPACE = {'jerk_density': Range('bandwidth', 3.0, 300.0)}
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


def import_optuna() -> ModuleType:
    """Import Optuna, or raise ImportError saying what to install."""
    try:
        import optuna
    except ImportError:
        raise ImportError(OPTUNA_HINT) from None
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    # PartialFixedSampler (the starting points) is marked experimental since v2.4.
    warnings.filterwarnings('ignore', category=optuna.exceptions.ExperimentalWarning)
    return optuna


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
        if self.method == 'kalman':
            return dimensions(KALMAN_SPACE, self.step)
        space = dimensions({name: SIHD_SPACE[name] for name in self.names}, self.step)
        starts = [self._sampled(space, point) for point in self.starting_points]
        return tuple(replace(
            d, low=min([d.low] + [s[d.key] for s in starts]),
            high=max([d.high] + [s[d.key] for s in starts])) for d in space)

    @property
    def starting_points(self) -> tuple[dict[str, float], ...]:
        """The :data:`HAND_POINTS` within the tuned names (SIHD-2), tried first."""
        if self.method != 'sihd2':
            return ()
        return tuple(p for p in HAND_POINTS if set(p) <= set(self.names))

    def params(self, values: Mapping[str, float]) -> Params:
        """Parameters of a trial from its Optuna values."""
        paper = self.base.to_paper()
        plain: dict[str, float] = {}
        for d in self.space:  # a relative λ after its θ
            theta = plain.get(d.of, paper[d.of]) if d.of else math.nan
            plain[d.name] = d.value(values[d.key], self.step, self.angle_variance, theta)
        if self.method == 'kalman':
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


#: pip packages of the SQLAlchemy drivers that sihd_tune names when one is missing.
DRIVER_PACKAGES = {'psycopg': "'psycopg[binary]' (sihd_ros's extra distributed: pip install -e "
                              "'.[distributed]' in its checkout, which make setup does)",
                   'psycopg2': 'psycopg2-binary', 'pymysql': 'PyMySQL',
                   'mysqldb': 'mysqlclient'}


class StorageError(RuntimeError):
    """The storage URL names a database that cannot be opened (the message says why)."""


@dataclass(frozen=True)
class StorageSpec:
    """Where the studies live: an Optuna URL, a journal file, or memory (None, None)."""

    url: Optional[str] = None
    journal: Optional[Path] = None

    @property
    def label(self) -> str:
        """The URL with its password hidden, or the journal file: for messages and reports."""
        if self.url is None:
            return str(self.journal)
        from sqlalchemy.engine import make_url
        from sqlalchemy.exc import ArgumentError
        try:
            return make_url(self.url).render_as_string(hide_password=True)
        except ArgumentError:
            return self.url

    def _engine_kwargs(self) -> dict[str, Any]:
        # SQLite: wait for another process's write lock instead of failing at once.
        return {'connect_args': {'timeout': 60}} if (self.url or '').startswith('sqlite') else {}

    def check(self) -> None:
        """Refuse, before any work, a URL that cannot work; the message says what to do.

        Raises:
            ValueError: Not a database URL, or a database SQLAlchemy does not know.
            ImportError: The database's driver is not installed (names its package).
            StorageError: The database does not answer or refuses the connection.
        """
        if self.url is None:
            return
        import sqlalchemy
        from sqlalchemy.exc import ArgumentError, NoSuchModuleError
        try:
            url = sqlalchemy.engine.make_url(self.url)
            dialect = url.get_dialect()
        except NoSuchModuleError:  # an ArgumentError too
            raise ValueError(f'--storage {self.label}: SQLAlchemy {sqlalchemy.__version__} '
                             f'knows no database {url.drivername!r}') from None
        except ArgumentError:
            raise ValueError(f'--storage {self.url!r} is not a database URL (e.g. '
                             'sqlite:///study.db, postgresql+psycopg://user:password@host/db)'
                             ) from None
        try:
            dialect.import_dbapi()
        except ImportError:
            package = DRIVER_PACKAGES.get(dialect.driver, dialect.driver)
            other = (" (or write postgresql+psycopg:// and pip install 'psycopg[binary]')"
                     if url.get_backend_name() == 'postgresql' and dialect.driver != 'psycopg'
                     else '')
            raise ImportError(
                f'--storage {self.label}: SQLAlchemy {sqlalchemy.__version__} reaches '
                f'{url.get_backend_name()} through the {dialect.driver} driver, which is not '
                f'installed: pip install {package}{other}') from None
        if url.get_backend_name() == 'sqlite':  # connecting would create the file already
            folder = Path(url.database or '.').parent
            if not folder.is_dir():
                raise StorageError(f'--storage {self.label}: no directory {folder}')
            return
        engine = sqlalchemy.create_engine(url, **self._engine_kwargs())
        try:
            with engine.connect():
                pass
        except sqlalchemy.exc.SQLAlchemyError as error:
            reason = str(getattr(error, 'orig', None) or error).strip().splitlines()[0]
            raise StorageError(f'--storage {self.label}: cannot connect: {reason}') from None
        finally:
            engine.dispose()

    def connect(self, attempts: int = 10) -> Optional[BaseStorage]:
        """Return the storage argument of ``optuna.create_study``.

        Processes starting together race to create a new database's tables;
        the loser retries (the tables are there by then).
        """
        import_optuna()
        from optuna.storages import JournalStorage, RDBStorage
        from optuna.storages.journal import JournalFileBackend
        if self.journal is not None:
            return JournalStorage(JournalFileBackend(str(self.journal)))
        if self.url is None:
            return None
        for attempt in range(attempts - 1):
            try:
                return RDBStorage(self.url, engine_kwargs=self._engine_kwargs())
            except Exception:  # noqa: B902 - SQLAlchemy's errors of a concurrent creation
                time.sleep(0.2 * (attempt + 1))
        return RDBStorage(self.url, engine_kwargs=self._engine_kwargs())


def open_study(task: Task, spec: StorageSpec, name: str, setup: Mapping[str, Any],
               seed: Optional[int], storage: Optional[BaseStorage] = None,
               advance: Optional[Callable[[int], None]] = None) -> tuple[Study, int]:
    """Create or join a study; a joined one must have been made for the same setup.

    The process that creates a SIHD-2 study first runs the starting points
    (:data:`HAND_POINTS`) itself, each as one trial with its values fixed:
    no trial waits in the study's queue, which processes sharing an SQLite
    file could both take.

    Returns:
        The study, and the number of starting-point trials run here.

    Raises:
        ValueError: The study exists with another setup (bags, reference, objective, names).
    """
    optuna = import_optuna()
    sampler = optuna.samplers.TPESampler(seed=seed, multivariate=True)
    study = optuna.create_study(storage=storage if storage is not None else spec.connect(),
                                study_name=name, sampler=sampler, load_if_exists=True,
                                directions=['minimize'] * (len(task.quantities) + 1))
    known = study.user_attrs.get('setup')
    started = 0
    if known is None:
        study.set_user_attr('setup', dict(setup))
        for point in task.starting_points:
            study.sampler = optuna.samplers.PartialFixedSampler(task.optuna_values(point),
                                                                sampler)
            study.optimize(replace(task, start_point=True, base_point=not point), n_trials=1,
                           callbacks=_callbacks(advance))
            started += 1
        study.sampler = sampler
    elif known != dict(setup):
        raise ValueError(f'study {name!r} in {spec.label} was made for '
                         f'{known}, not {dict(setup)}; choose another --study')
    return study, started


def _callbacks(advance: Optional[Callable[[int], None]]
               ) -> Optional[list[Callable[[Study, FrozenTrial], None]]]:
    return None if advance is None else [lambda study, trial: advance(1)]


def work(jobs: Sequence[tuple[Task, str, int]], spec: StorageSpec,
         setup: Mapping[str, Any], seed: Optional[int],
         advance: Optional[Callable[[int], None]] = None,
         storage: Optional[BaseStorage] = None) -> list[Study]:
    """Run ``(task, study name, trials)`` in turn; returns the studies."""
    studies = []
    for task, name, trials in jobs:
        study, started = open_study(task, spec, name, {**setup, 'method': task.method}, seed,
                                    storage, advance)
        study.optimize(task, n_trials=max(0, trials - started), callbacks=_callbacks(advance))
        studies.append(study)
    return studies


def split(total: int, parts: int) -> list[int]:
    """Share ``total`` trials among ``parts`` workers."""
    return [total // parts + (i < total % parts) for i in range(parts)]


def run_workers(jobs: Sequence[tuple[Task, str, int]], spec: StorageSpec, processes: int,
                setup: Mapping[str, Any], seed: Optional[int],
                advance: Callable[[int], None]) -> list[Study]:
    """Run the jobs in ``processes`` local worker processes sharing ``spec``'s storage.

    Returns:
        The studies, loaded from the storage when every worker is done.

    Raises:
        RuntimeError: A worker failed.
    """
    if processes == 1:
        return work(jobs, spec, setup, seed, advance, spec.connect())
    optuna = import_optuna()
    storage = spec.connect()
    # Here, so that a setup mismatch is reported before any work and the starting
    # points run once.
    jobs = [(task, name, trials - open_study(task, spec, name, {**setup, 'method': task.method},
                                             seed, storage, advance)[1])
            for task, name, trials in jobs]
    context = multiprocessing.get_context('fork')
    shares = [split(max(0, trials), processes) for _, _, trials in jobs]
    names = [name for _, name, _ in jobs]
    done = _finished(optuna, storage, names)
    workers = []
    for i in range(processes):
        mine = [(task, name, share[i]) for (task, name, _), share in zip(jobs, shares)]
        worker = context.Process(target=work, args=(
            mine, spec, setup, None if seed is None else seed + i))
        worker.start()
        workers.append(worker)
    while any(w.is_alive() for w in workers):
        time.sleep(0.5)
        now = _finished(optuna, storage, names)
        advance(max(0, now - done))
        done = max(done, now)
    failed = [w.exitcode for w in workers if w.exitcode != 0]
    if failed:
        raise RuntimeError(f'{len(failed)} of {processes} worker processes failed '
                           f'(exit codes {failed})')
    return [optuna.load_study(study_name=name, storage=storage) for _, name, _ in jobs]


def _finished(optuna: ModuleType, storage: Optional[BaseStorage], names: Sequence[str]) -> int:
    """Count the finished trials of the named studies."""
    return sum(sum(t.state.is_finished() for t in optuna.load_study(
        study_name=name, storage=storage).get_trials(deepcopy=False)) for name in names)


@dataclass(frozen=True)
class Point:
    """One finished trial: its objectives, figures and parameters."""

    number: int
    error: float
    noise: float
    feasible: bool
    figures: dict[str, Any]
    values: dict[str, float]

    @property
    def frozen(self) -> bool:
        """Whether the set is degenerate (a stage rarely inside its first domain)."""
        share = self.figures.get('min_share')
        return share is not None and share < MIN_INSIDE_SHARE


def points(study: Study) -> list[Point]:
    """Return the finished trials of a study."""
    out = []
    for trial in study.get_trials(deepcopy=False):
        if not trial.state.is_finished() or trial.values is None:
            continue
        error = trial.user_attrs.get('error')
        error, noise = math.inf if error is None else error, trial.values[-1]
        constraints = trial.constraints.values()
        out.append(Point(trial.number, error, noise,
                         bool(constraints) and all(c <= 0 for c in constraints)
                         and math.isfinite(error),
                         dict(trial.user_attrs), dict(trial.params)))
    return out


def pareto_front(candidates: Sequence[Point]) -> list[Point]:
    """Non-dominated points (lower error and lower noise), by increasing noise.

    Degenerate sets (inside share below the floor: a frozen estimate is
    smooth but says nothing) are left out.
    """
    front: list[Point] = []
    usable = [p for p in candidates if not p.frozen]
    for p in sorted(usable, key=lambda p: (p.noise, p.error)):
        if math.isfinite(p.error) and (not front or p.error < front[-1].error):
            front.append(p)
    return front


def choose(candidates: Sequence[Point], quantities: Sequence[str], margin: float = 0.0
           ) -> Optional[Point]:
    """Return the chosen point (see the module docstring), or None if none is feasible.

    Among the admissible points, the least noisy of those whose error is
    within ``margin`` (a share) of the least error: smoothness bought for
    little error, by a rule that reads the same at any rate.
    """
    feasible = [p for p in candidates if p.feasible and not p.frozen]
    starts = [p for p in feasible if p.figures.get('start_point')]
    if starts:
        known = [min(starts, key=lambda p: (p.error, p.noise))]
        known += [p for p in starts if p.figures.get('base_point')]
        feasible = [p for p in feasible
                    if all(_steady(p, k) <= _steady(s, k) for s in known for k in quantities)]
    if not feasible:
        return None
    least = min(p.error for p in feasible)
    return min((p for p in feasible if p.error <= least * (1.0 + margin)),
               key=lambda p: (p.noise, p.error))


def _steady(point: Point, quantity: str) -> float:
    value = point.figures.get(f'{quantity}_steady_rmse')
    return math.inf if value is None else value


def best_smoothing(candidates: Sequence[Point]) -> Optional[float]:
    """Return the largest normalised smoothing ratio of non-degenerate trials, if any."""
    ratios = [1.0 / p.noise for p in candidates
              if not p.frozen and p.noise > 0 and math.isfinite(p.noise)]
    return max(ratios) if ratios else None
