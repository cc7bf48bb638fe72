"""Diop et al.'s default settings as the offline reference (the paper's at 1 kHz).

A light module (no numpy): the command lines show these in ``--help``, and
the replay's options and the tuner's reference both default to them.
"""

from __future__ import annotations

__all__ = ['DIOP_AT', 'DIOP_DEGREE', 'DIOP_SPAN']

#: Window span (s): the paper's 2000 samples at 1 kHz.
DIOP_SPAN = 2.0
#: Degree N of the fitted polynomial (the paper's).
DIOP_DEGREE = 4
#: Evaluation point: ``'center'``, the zero-lag offline reference (``'end'``: causal).
DIOP_AT = 'center'
