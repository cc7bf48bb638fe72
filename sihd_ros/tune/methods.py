"""The methods a tuning run compares, and their labels in the reports and figures."""

from __future__ import annotations

__all__ = ['ESTIMATOR_METHODS', 'LABELS', 'METHODS']

#: Eq. 32 (the base set), the tuned SIHD-2 set and the tuned Kalman filter.
METHODS = ('paper', 'tuned', 'kalman')
LABELS = {'paper': 'SIHD-2 eq. 32', 'tuned': 'SIHD-2 tuned', 'kalman': 'Kalman (tuned)',
          'backward_difference': 'backward diff.'}
#: The report's method of each value of the node's ``estimator``.
ESTIMATOR_METHODS = {'sihd2': 'tuned', 'kalman': 'kalman'}
