"""SIGINT and SIGTERM that stop ``sihd_node`` cleanly, however many arrive and whenever.

Ctrl-C on ``ros2 launch`` reaches the node twice (the terminal signals the
whole process group, and launch forwards its own). Python's handler raises
KeyboardInterrupt wherever the main thread is: inside a callback that the C++
events executor dispatches, that aborts the process (``pybind11::
error_already_set``, exit -6) or ends it with a traceback (exit -2). This
handler replaces both Python's and rclpy's (``rclpy.init`` is then called with
``SignalHandlerOptions.NO``):

- before spinning (imports, numba loading or compiling the kernels, building
  the node), where no executor callback runs, the first signal raises
  :class:`Interrupted` so that a long compile stops at once. Should it land in a
  C library's callback into Python (llvmlite's object cache, while numba loads),
  Python swallows it there: it is then not printed ("Exception ignored …"), the
  next signal raises again, what fails after it because of it ends the start-up
  without a traceback (:meth:`StopSignals.interrupted_failure`), and the node
  stops before it spins in any case;
- once spinning, and for every later signal, it only records the request: the
  spin loop ends within its timeout and the node shuts down in order;
- when the exit code is known, later signals are ignored (:meth:`StopSignals.exiting`).

No import of ROS here: the entry point installs it before importing rclpy.
"""

from __future__ import annotations

import signal
import sys
from types import FrameType
from typing import Any, Optional

__all__ = ['Interrupted', 'StopSignals']

#: The signals that stop the node.
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Interrupted(BaseException):
    """A stop signal before the node spins (a BaseException, as KeyboardInterrupt is)."""


class StopSignals:
    """Records SIGINT/SIGTERM; raises :class:`Interrupted` for the first one before spinning."""

    def __init__(self) -> None:
        #: The first stop signal received, or None.
        self.received: Optional[signal.Signals] = None
        self._spinning = False
        self._raised = False  # an Interrupted is on its way to the entry point
        self._unraisable_hook = sys.unraisablehook

    def install(self) -> StopSignals:
        """Handle :data:`STOP_SIGNALS` in this process (main thread only); returns self."""
        for number in STOP_SIGNALS:
            signal.signal(number, self._handle)
        sys.unraisablehook = self._unraisable
        return self

    def spinning(self) -> None:
        """From now on callbacks may run: signals are only recorded."""
        self._spinning = True

    def exiting(self) -> None:
        """Ignore stop signals from now on: the process is about to exit with its code.

        The interpreter's finalization gives back the default action to a signal
        with a Python handler (not to an ignored one): a late second SIGINT would
        then kill the process (exit -2) after it shut down cleanly.
        """
        for number in STOP_SIGNALS:
            signal.signal(number, signal.SIG_IGN)

    def interrupted_failure(self, error: Exception) -> bool:
        """Whether ``error`` may come from an interruption: a stop signal was received.

        An :class:`Interrupted` that a C callback swallowed leaves what it
        interrupted half done (numba: "no compiled object yet"), which fails
        later. The start-up was being abandoned anyway: the entry point then
        exits 0, without the traceback, and the node never spins.
        """
        return self.received is not None

    @property
    def name(self) -> str:
        """Name of the signal received (``SIGINT``), or ``''``."""
        return '' if self.received is None else self.received.name

    def _handle(self, number: int, frame: Optional[FrameType]) -> None:
        if self.received is None:
            self.received = signal.Signals(number)
        if not (self._spinning or self._raised):  # once: not again in the entry's cleanup
            self._raised = True
            raise Interrupted(self.name)

    def _unraisable(self, unraisable: Any) -> None:
        """Swallowed in a C callback: say nothing, let the next signal raise again."""
        if isinstance(unraisable.exc_value, Interrupted):
            self._raised = False
            return
        self._unraisable_hook(unraisable)
