"""The estimated quantities, their units, and how reports print a figure.

A light module (no numpy): the command lines take these for their ``--help``,
and the replay's and the tuner's reports print their figures alike.
"""

from __future__ import annotations

import math
from typing import Optional

__all__ = ['cell', 'json_number', 'QUANTITIES', 'UNITS']

QUANTITIES = ('velocity', 'acceleration')
UNITS = {'velocity': 'rad/s', 'acceleration': 'rad/s²'}


def json_number(value: Optional[float]) -> Optional[float]:
    """JSON-safe float (None, NaN and inf become null)."""
    return float(value) if value is not None and math.isfinite(value) else None


def cell(value: Optional[float], digits: int = 4) -> str:
    """Format a figure for a Markdown table: ``digits`` significant digits, ``–`` for none."""
    return '–' if value is None else f'{value:.{digits}g}'
