"""What ``tuned.yaml`` carries: the searched set only if it beats eq. 32 on data it never saw.

The search sees the search rows of the tuning bags. The held-out rows of the
same bags (:func:`~sihd_ros.tune.data.part`) and every ``--validate`` bag
judge the chosen sets: pooled over them, each objective quantity's steady
RMSE relative to eq. 32's, the worst of them as the search's error (so the
searched set is written only if it beats eq. 32 in every quantity there).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping, Optional, Sequence

from sihd_ros.tune.data import Recording
from sihd_ros.tune.objectives import evaluate, relative_error

__all__ = ['Decision', 'decide']


@dataclass(frozen=True)
class Decision:
    """The held-out verdict.

    Attributes:
        errors: Per method (``paper``, ``tuned``, ``kalman``), its relative
            error on the held-out data (eq. 32: 1), or None without any.
        steady_rmse: Per method and quantity, the pooled steady RMSE there.
        keep_tuned: Whether ``tuned.yaml`` carries the searched set (else eq. 32).
    """

    errors: dict[str, Optional[float]]
    steady_rmse: dict[str, dict[str, float]]
    keep_tuned: bool

    @property
    def judged(self) -> bool:
        """Whether any held-out data judged the sets."""
        return self.errors.get('tuned') is not None


def decide(held_out: Sequence[Recording], params: Mapping[str, Any],
           quantities: Sequence[str]) -> Decision:
    """Score every method on the held-out recordings and decide what to write.

    Without held-out data (``--holdout 0`` and no ``--validate``) nothing is
    judged and the searched set is kept, as the report says.
    """
    if not held_out:
        return Decision(dict.fromkeys(params), {}, True)
    steady = {method: evaluate(held_out, chosen).steady_rmse
              for method, chosen in params.items()}
    errors: dict[str, Optional[float]] = {
        method: relative_error(steady[method], steady['paper'], quantities)
        for method in params}
    tuned = errors['tuned']
    return Decision(errors, steady, tuned is not None and tuned < 1.0)
