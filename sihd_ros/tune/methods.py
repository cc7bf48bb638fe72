"""The methods a tuning run compares, and their labels in the reports and figures."""

from __future__ import annotations

from sihd_ros.estimator.registry import KALMAN, SIHD2

__all__ = ['ESTIMATOR_METHODS', 'LABELS', 'METHODS']

#: Eq. 32 (the base set), the tuned SIHD-2 set and the tuned Kalman filter.
METHODS = ('paper', 'tuned', KALMAN.name)
LABELS = {'paper': f'{SIHD2.label} eq. 32', 'tuned': f'{SIHD2.label} tuned',
          KALMAN.name: f'{KALMAN.label} (tuned)'}
#: The report's method of each value of the node's ``estimator``.
ESTIMATOR_METHODS = {SIHD2.name: 'tuned', KALMAN.name: KALMAN.name}
