"""The replay's methods and quantities, and how its reports print figures.

A light module (no numpy): the command line, the report and the multi-bag
summary take these from one place, and ``sihd_replay --help`` stays quick.
"""

from __future__ import annotations

import math
from typing import Optional

METHODS = ('backward_difference', 'sihd2', 'diop', 'kalman')
#: Methods every replay computes (the node's estimate and the paper's references).
REQUIRED = ('backward_difference', 'sihd2', 'diop')
LABELS = {'backward_difference': 'BD', 'sihd2': 'SIHD-2', 'diop': 'Diop', 'kalman': 'Kalman'}
QUANTITIES = ('velocity', 'acceleration')
UNITS = {'velocity': 'rad/s', 'acceleration': 'rad/s²'}


def json_number(value: Optional[float]) -> Optional[float]:
    """JSON-safe float (None, NaN and inf become null)."""
    return float(value) if value is not None and math.isfinite(value) else None


def cell(value: Optional[float], digits: int = 4) -> str:
    """Format a figure for a Markdown table: ``digits`` significant digits, ``–`` for none."""
    return '–' if value is None else f'{value:.{digits}g}'
