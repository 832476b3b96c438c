"""SIGINT and SIGTERM in the command line: a quiet exit during start-up, a clean stop during a run.

Two phases:

* start-up (the default, from :func:`bicycle_mb.cli.main.main`'s first line): a signal raises
  :class:`Interrupted` wherever the process is (reading files, importing Pinocchio and numba,
  compiling kernels), and ``main`` exits with :data:`EXIT_INTERRUPTED` (130) printing nothing.  A
  library may catch the exception on its way and raise another (numba's import once turned it into a
  ``RuntimeError``), so ``main`` treats any exception raised after a signal as the interrupt.
* :meth:`Interrupts.deferred` (a run and the writing of its results): a signal only sets a flag,
  which the stepper reads before every step (``should_stop``); the run stops there with status
  ``interrupted``, its results are written whole, summary last, and ``main`` exits with 130.

The handlers are installed for the call of ``main`` only and the previous ones restored afterwards
(``main`` may run inside another program, such as the tests).  In the ~0.15 s before ``main`` runs
(the interpreter and ``import bicycle_mb``) Python's own handling applies.
"""

from __future__ import annotations

import contextlib
import signal
import threading

from .registry import EXIT_INTERRUPTED

__all__ = ["EXIT_INTERRUPTED", "Interrupted", "Interrupts", "INTERRUPTS"]

_SIGNALS = tuple(s for s in (getattr(signal, "SIGINT", None), getattr(signal, "SIGTERM", None)) if s is not None)


class Interrupted(BaseException):
    """Raised by the start-up handler; a BaseException, so that ``except Exception`` lets it pass."""


class Interrupts:
    """The signal handling of one ``main`` call (see the module docstring)."""

    def __init__(self):
        self.received: str | None = None
        self._defer = 0

    def _handle(self, signum, frame) -> None:
        if self.received is None:
            self.received = signal.Signals(signum).name
        if not self._defer:
            raise Interrupted(self.received)

    def requested(self) -> str | None:
        """The name of the first signal received (``"SIGINT"``, ``"SIGTERM"``), or None."""
        return self.received

    @contextlib.contextmanager
    def installed(self):
        """Install the handlers for the block (only in the main thread; elsewhere nothing changes)."""
        if threading.current_thread() is not threading.main_thread():
            yield self
            return
        self.received, self._defer = None, 0
        previous = {s: signal.getsignal(s) for s in _SIGNALS}
        for s in _SIGNALS:
            signal.signal(s, self._handle)
        try:
            yield self
        finally:
            for s, handler in previous.items():
                signal.signal(s, handler if handler is not None else signal.SIG_DFL)

    @contextlib.contextmanager
    def deferred(self):
        """Within the block a signal only sets the flag (:meth:`requested`); one that arrived before
        the block raises at once."""
        if self.received is not None:
            raise Interrupted(self.received)
        self._defer += 1
        try:
            yield self
        finally:
            self._defer -= 1


#: The command line's instance.
INTERRUPTS = Interrupts()
