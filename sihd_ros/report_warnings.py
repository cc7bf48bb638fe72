"""Warnings of a report: when a figure means nothing, say so (replay and tuner alike).

A warning is a stable ``code`` for programs and a ``message`` for people. The
tools list them in ``report.json`` (``warnings``), at the top of
``report.md`` and on stderr.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
import sys
from typing import Iterable, Optional, TextIO

JOINT_ABSENT = 'joint_absent'
STALE_SAMPLES = 'stale_samples'
SIGMA_WINDOW_MOVED = 'sigma_window_moved'
DIOP_NOT_COVERED = 'diop_not_covered'
LAG_UNDEFINED = 'lag_undefined'
DEGENERATE_PROJECTOR = 'degenerate_projector'
UNEVEN_SAMPLING = 'uneven_sampling'
TRUNCATED_BAG = 'truncated_bag'
MALFORMED_GROUND_TRUTH = 'malformed_ground_truth'
# A joint the tuner cannot score (``sihd_ros.tune.usability``).
NO_MOTION = 'no_motion'
TOO_SHORT = 'too_short'
FEW_UPDATES = 'few_updates'
NO_REFERENCE = 'no_reference'
# The angle noise (the Kalman baseline's r) came from the encoder resolution.
ANGLE_NOISE_FROM_RESOLUTION = 'angle_noise_from_resolution'
# A name in the parameter file that is no setting (a typo: the closest one is named).
UNKNOWN_PARAMETER = 'unknown_parameter'


@dataclass(frozen=True)
class ReportWarning:
    """One warning: a stable code and a sentence saying what and why."""

    code: str
    message: str

    def as_dict(self) -> dict[str, str]:
        """``{code, message}``, as ``report.json`` lists it."""
        return asdict(self)

    def __str__(self) -> str:
        """``code: message``."""
        return f'{self.code}: {self.message}'


def print_warnings(program: str, warnings: Iterable[ReportWarning],
                   stream: Optional[TextIO] = None) -> None:
    """Print each warning on its own line, prefixed with the program's name (to stderr)."""
    for warning in warnings:
        print(f'{program}: warning: {warning}', file=stream or sys.stderr)


def markdown_lines(warnings: Iterable[ReportWarning], heading: str = '## Warnings'
                   ) -> list[str]:
    """Return a Markdown section listing the warnings under ``heading`` (or no lines)."""
    items = [f'- **{w.code}**: {w.message}' for w in warnings]
    return [heading, '', *items, ''] if items else []
