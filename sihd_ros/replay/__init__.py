"""Offline replay of bags with the paper's comparison (``sihd_replay``).

The public face is :func:`sihd_ros.replay.bag.replay_bag` (one bag, a typed
report) and :func:`sihd_ros.replay.batch.replay_many`; this package imports
neither, so that ``sihd_replay --help`` loads no numpy.
"""

from __future__ import annotations

__all__: list[str] = []
