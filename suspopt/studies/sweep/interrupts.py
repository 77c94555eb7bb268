"""SIGINT and SIGTERM during a sweep: noted while a chunk computes, acted on between chunks.

A signal must not land inside a CasADi call (it turns into a SWIG error there, or is lost), so
while a sweep runs the handlers only take note; the sweep calls :meth:`DeferredInterrupts.check`
between chunks, which raises :class:`~suspopt.errors.SweepInterrupted`.
"""

from __future__ import annotations

import signal
import threading

from suspopt.errors import SweepInterrupted

__all__ = ["INTERRUPTING", "DeferredInterrupts", "SweepInterrupted"]

INTERRUPTING = (signal.SIGINT, signal.SIGTERM)


class DeferredInterrupts:
    """Context in which SIGINT and SIGTERM are noted instead of acted on; :meth:`check` acts.

    Leaving the context restores the previous handlers and raises :class:`SweepInterrupted` if a
    signal arrived since the last check. Outside the main thread it does nothing (signals reach
    only the main thread). Nested use is fine: the inner context hands the outer one's handlers
    back on exit.
    """

    def __init__(self):
        self.signum: int | None = None
        self._previous: dict = {}

    def _note(self, signum, frame):
        if self.signum is None:
            self.signum = signum

    def __enter__(self) -> DeferredInterrupts:
        if threading.current_thread() is threading.main_thread():
            for s in INTERRUPTING:
                if signal.getsignal(s) is not signal.SIG_IGN:  # an ignored signal stays ignored
                    self._previous[s] = signal.signal(s, self._note)
        return self

    def __exit__(self, exc_type, exc, tb):
        for s, handler in self._previous.items():
            signal.signal(s, signal.SIG_DFL if handler is None else handler)  # None: set outside Python
        self._previous = {}
        if exc_type is None:
            self.check()  # a signal after the last check is not lost
        return False

    def check(self):
        """Raise :class:`SweepInterrupted` if a signal arrived."""
        if self.signum is not None:
            raise SweepInterrupted(self.signum)
