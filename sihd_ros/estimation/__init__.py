"""ROS-free estimation core of sihd_ros.

The SIHD-2 cascade (streaming :class:`Cascade` and batch :func:`batch_cascade`,
bit-identical), the Diop et al. observer and backward difference.

Names are imported on first use (PEP 562): the live node needs the cascade
only, and ``sihd_node --help`` needs the parameter table without numba.
"""

from __future__ import annotations

from importlib import import_module
from typing import Any, TYPE_CHECKING

if TYPE_CHECKING:  # the names as the type checker sees them; imported on first use
    from sihd_ros.estimation.backward import backward_difference
    from sihd_ros.estimation.cascade import batch_cascade, Cascade
    from sihd_ros.estimation.diop import diop_taps, diop_uniform
    from sihd_ros.estimation.inputs import Estimate
    from sihd_ros.estimation.params import CascadeParams, PAPER_NAMES, StageParams

__all__ = ['backward_difference', 'batch_cascade', 'Cascade', 'CascadeParams', 'diop_taps',
           'diop_uniform', 'Estimate', 'PAPER_NAMES', 'StageParams']

#: Public name -> module of this package that defines it.
_MODULE_OF = {
    'backward_difference': 'backward',
    'batch_cascade': 'cascade',
    'Cascade': 'cascade',
    'Estimate': 'inputs',
    'diop_taps': 'diop',
    'diop_uniform': 'diop',
    'CascadeParams': 'params',
    'PAPER_NAMES': 'params',
    'StageParams': 'params',
}


def __getattr__(name: str) -> Any:
    """Import a public name's module when the name is first used."""
    module = _MODULE_OF.get(name)
    if module is None:
        raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
    value = getattr(import_module(f'{__name__}.{module}'), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    """List the public names with the module's own."""
    return sorted(set(globals()) | set(__all__))
