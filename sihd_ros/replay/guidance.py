"""Where the report's parameters come from, and what to run next.

The Kalman column runs ``kalman.*`` untuned defaults unless the parameters
give their own; SIHD-2 runs the paper's eq. 32, CRAFT's setting, unless the
parameters say otherwise. On another robot the next step is ``sihd_tune``,
given both as a colcon workspace runs it and as a pip install does.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
import shlex
from typing import Optional

from sihd_ros.estimation.params import CascadeParams
from sihd_ros.estimator.settings import BY_NAME, EstimatorConfig, KALMAN_NAMES
from sihd_ros.messages.names import JOINT_STATES

__all__ = ['kalman_source', 'KalmanSource', 'next_step', 'NextStep', 'PACKAGE']

#: The ROS 2 package that installs the executables (``ros2 run PACKAGE …``).
PACKAGE = 'sihd_ros'


@dataclass(frozen=True)
class KalmanSource:
    """Where the Kalman column's noise model comes from.

    Attributes:
        source: ``defaults`` (untuned) or ``parameters`` (given, e.g. by sihd_tune).
        file: The parameter file, when one was given.
        jerk_density: ``kalman.jerk_density`` used.
        angle_variance: ``kalman.angle_variance`` used.
        note: The same in a sentence (``report.md``).
    """

    source: str
    file: Optional[str]
    jerk_density: float
    angle_variance: float
    note: str


@dataclass(frozen=True)
class NextStep:
    """What to run next (``report.md``'s last line before the input).

    Attributes:
        message: Why.
        ros2_run: The command in a colcon workspace.
        pip: The command of a pip install (the bare executable).
    """

    message: str
    ros2_run: str
    pip: str


def kalman_source(config: EstimatorConfig, params_file: Optional[Path]) -> KalmanSource:
    """Say where ``config.kalman`` comes from: the defaults, or the parameters given.

    Values equal to the defaults count as the defaults (also when a file sets them).
    """
    kalman = config.kalman
    values = {'kalman.jerk_density': kalman.jerk_density,
              'kalman.angle_variance': kalman.angle_variance}
    assert set(values) == set(KALMAN_NAMES)
    shown = ', '.join(f'{name} {value:g}' for name, value in values.items())
    file = None if params_file is None else str(params_file)
    if all(value == BY_NAME[name].default for name, value in values.items()):
        note = (f'untuned defaults ({shown}), not fit to this robot: its σ and errors are '
                "not the Kalman filter's best; sihd_tune fits them (kalman: in tuned.yaml; "
                'replay with --params tuned.yaml)')
        return KalmanSource('defaults', file, kalman.jerk_density, kalman.angle_variance,
                            note)
    origin = f'from {file}' if file is not None else 'from the configuration given'
    return KalmanSource('parameters', file, kalman.jerk_density, kalman.angle_variance,
                        f'{shown}, {origin}')


def _tune_output(bag: str) -> str:
    """``sihd_tune``'s ``--out`` for a bag: ``<bag name>_tune``, in the working directory."""
    path = Path(bag)
    return f'{path.stem if path.suffix in (".mcap", ".bag") else path.name}_tune'


def _tune_arguments(bag: str, config: EstimatorConfig, topic: str,
                    params_file: Optional[Path]) -> list[str]:
    """``sihd_tune``'s arguments for this bag, with the joints and gear ratio replayed.

    Joints and gear ratio are given when they are not the defaults, also with
    ``--params``: they may have come from ``--joints`` or ``--gear-ratio``.
    """
    arguments = [bag, '--out', _tune_output(bag)]
    if topic != JOINT_STATES:
        arguments += ['--topic', topic]
    if params_file is not None:
        arguments += ['--params', str(params_file)]
    # The settings sihd_tune would not take from its defaults (or from --params).
    if tuple(config.joint_names) != tuple(BY_NAME['joint_names'].default):
        arguments += ['--joints', ','.join(config.joint_names)]
    if config.gear_ratio != BY_NAME['gear_ratio'].default:
        arguments += ['--gear-ratio', f'{config.gear_ratio:g}']
    if config.skip_stale:
        arguments.append('--skip-stale')
    return arguments


def next_step(bag: str, config: EstimatorConfig, topic: str = JOINT_STATES,
              params_file: Optional[Path] = None) -> NextStep:
    """Return the next step after this replay: ``sihd_tune`` on the same bag and joints."""
    arguments = shlex.join(_tune_arguments(bag, config, topic, params_file))
    if config.params == CascadeParams.paper():
        why = ("SIHD-2 ran eq. 32, the paper's parameters: CRAFT's setting (winches at "
               '1 kHz, gear ratio 8). On another robot, fit SIHD-2 and the Kalman filter to '
               'it with sihd_tune, then replay with --params '
               f'{_tune_output(bag)}/tuned.yaml:')
    else:
        why = ('SIHD-2 ran the parameters given' + (f' in {params_file}' if params_file
                                                    else '') + ', not eq. 32; to tune them '
               'again on this bag, run sihd_tune:')
    return NextStep(why, f'ros2 run {PACKAGE} sihd_tune {arguments}', f'sihd_tune {arguments}')
