"""The replay's methods and their labels.

A light module (no numpy): the command line, the report and the multi-bag
summary take these from one place, and ``sihd_replay --help`` stays quick.
"""

from __future__ import annotations

__all__ = ['LABELS', 'METHODS', 'REQUIRED']

METHODS = ('backward_difference', 'sihd2', 'diop', 'kalman')
#: Methods every replay computes (the node's estimate and the paper's references).
REQUIRED = ('backward_difference', 'sihd2', 'diop')
LABELS = {'backward_difference': 'BD', 'sihd2': 'SIHD-2', 'diop': 'Diop', 'kalman': 'Kalman'}
