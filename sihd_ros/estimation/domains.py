"""How often each SIHD-2 stage works inside its first projector domain (E = 1).

Outside that domain z2 is not updated (docs/architecture.md §2), so a parameter set
whose error rarely falls inside it freezes the estimate near its initial value
(docs/architecture.md §6: θ1 = 0.5 with λ1 = 210 is inside for 0.3 % of samples).
The replay warns about such a set and the tuner never picks one.
"""

from __future__ import annotations

import numpy as np

#: Least share of a stage's steps inside the first projector domain for an
#: estimate to be trusted; below it the report warns ``degenerate_projector``.
MIN_INSIDE_SHARE = 0.5


def inside_shares(inside_count: np.ndarray, stepped: np.ndarray) -> np.ndarray:
    """Return the (J, 2) share of each joint's steps inside the first domain, per stage.

    Args:
        inside_count: (J, 2) counts of E = 1 per joint and stage (as the
            cascade kernel keeps them, :attr:`Cascade.inside_count`).
        stepped: (J,) number of samples each joint's cascade stepped over
            (its accepted samples but the initialising ones).

    Returns:
        Float (J, 2) array, NaN for a joint that never stepped.
    """
    counts = np.asarray(inside_count, dtype=np.float64)
    steps = np.asarray(stepped, dtype=np.float64)[:, None]
    with np.errstate(invalid='ignore', divide='ignore'):
        return np.where(steps > 0, counts / steps, np.nan)
