"""Offline analysis beneath the replay and the tuner: references and measures of estimates.

Nothing here runs live or imports ROS, nor any module of the replay or the
tuner. :mod:`~sihd_ros.analysis.sampling` is the row clock of a recording,
:mod:`~sihd_ros.analysis.windows` the σ and Diop windows,
:mod:`~sihd_ros.analysis.diop_reference` the Diop et al. reference on even
or uneven stamps (its defaults in the light
:mod:`~sihd_ros.analysis.diop_settings`), :mod:`~sihd_ros.analysis.lag`,
:mod:`~sihd_ros.analysis.rest`, :mod:`~sihd_ros.analysis.errors` and
:mod:`~sihd_ros.analysis.gaps` the shared measures, and
:mod:`~sihd_ros.analysis.quantities` the names, units and printing of
figures. :mod:`~sihd_ros.analysis.smoother` is the motion-fitted reference of
recordings that carry no ground truth and no drive velocity.
"""

from __future__ import annotations

__all__: list[str] = []
