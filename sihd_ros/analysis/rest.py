"""Rest detection: where a joint's reference velocity says it does not move."""

from __future__ import annotations

import numpy as np

__all__ = ['at_rest', 'REST_SPEED']

#: A joint whose reference velocity stays below this (rad/s) is at rest: no lag is defined.
REST_SPEED = 1e-3


def at_rest(velocity: np.ndarray) -> bool:
    """Whether one joint's reference velocity stays under :data:`REST_SPEED` throughout.

    Its finite samples only; False when there is none (nothing says it rests).
    """
    speed = np.abs(velocity)
    speed = speed[np.isfinite(speed)]
    return bool(speed.size and speed.max() < REST_SPEED)
