"""ROS-free estimation core of sihd_ros.

The SIHD-2 cascade (streaming :class:`Cascade` and batch :func:`cascade`,
bit-identical), the Diop et al. observer and backward difference.
"""

from sihd_ros.estimation.backward import backward_difference
from sihd_ros.estimation.cascade import Cascade, cascade, Estimate
from sihd_ros.estimation.diop import diop, diop_taps
from sihd_ros.estimation.params import CascadeParams, PAPER_NAMES, StageParams

__all__ = [
    'backward_difference', 'Cascade', 'cascade', 'CascadeParams', 'diop',
    'diop_taps', 'Estimate', 'PAPER_NAMES', 'StageParams',
]
