"""Platform motions of the simulator: ``paper``, ``static`` and ``reversals``."""

from __future__ import annotations

import numpy as np

from sihd_ros.sim.trajectory import moves, Step, Trajectory

HOME = (0.0, 0.0, 1.2, 0.0, 0.0, 0.0)
DEG = np.pi / 180


#: The paper-like run's plan (see :func:`paper`); its first nine items end at the stop.
PAPER_PLAN = [
    ('hold', 3.0),
    ('move', 7.0, (0.8, 0.5, 1.4, 0.0, 0.0, 10 * DEG)),
    ('hold', 3.0),
    ('move', 7.0, (-0.8, 0.6, 1.7, 5 * DEG, 0.0, 0.0)),
    ('move', 5.0, (-0.5, -0.7, 1.0, 0.0, -3 * DEG, -8 * DEG)),
    ('hold', 10.0),  # 25–35 s: the Table 1 window 29–31 s is at rest
    ('move', 10.0, (0.6, -0.4, 1.5, 0.0, -5 * DEG, 0.0)),
    ('hold', 5.0),
    ('cruise', 2.0, 10.0, (-0.12, 0.08, 0.03, 0.0, 0.0, 2 * DEG)),  # stops at 60 s
    ('hold', 10.0),
    ('move', 10.0, HOME),
    ('hold', 10.0),
]


def paper() -> Trajectory:
    """90 s like the paper's run: moves and pauses, at rest over 29–31 s, abrupt stop at 60 s."""
    return moves(PAPER_PLAN, HOME)


def static() -> Trajectory:
    """30 s at rest: noise only, for Table 1 style standard deviations."""
    return moves([('hold', 30.0)], HOME)


def reversals() -> Trajectory:
    """20 s of fast back-and-forth moves (0.4 s each) that stress the estimators."""
    plan: list[Step] = [('hold', 1.0)]
    for k in range(23):
        sign = 1 if k % 2 == 0 else -1
        plan.append(('move', 0.4, (sign * 0.35, 0.2 * sign, 1.2 + 0.1 * sign,
                                   0.0, 0.0, sign * 8 * DEG)))
        plan.append(('hold', 0.4))
    plan.append(('move', 0.4, HOME))
    plan.append(('hold', 0.2))  # 1 + 23 × 0.8 + 0.4 + 0.2 = 20 s
    return moves(plan, HOME)


SCENARIOS = {'paper': paper, 'static': static, 'reversals': reversals}
