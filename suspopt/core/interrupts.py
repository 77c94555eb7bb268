"""SIGINT and SIGTERM while CasADi computes: noted, and acted on between calls.

A signal must not land inside a CasADi call: Python's KeyboardInterrupt raised there turns into a
SWIG error or is swallowed (CasADi's solvers catch it and go on). Inside
:class:`DeferredInterrupts` the handlers only take note; a sweep acts between chunks, the
kinematic sweeps after every solve (:func:`check_interrupt`), and an IPOPT solve asks
:func:`pending_signal` at every iteration. Acting raises
:class:`~suspopt.errors.SweepInterrupted`, which names the signal (exit 128 + its number).
"""

from __future__ import annotations

import contextlib
import signal
import threading

from suspopt.errors import SweepInterrupted

INTERRUPTING = (signal.SIGINT, signal.SIGTERM)
_ACTIVE: list = []  # the DeferredInterrupts contexts entered (in the main thread), innermost last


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
        if self._raise:  # in a phase of plain Python waiting (no CasADi call): act at once
            raise SweepInterrupted(signum)

    _raise = False

    @contextlib.contextmanager
    def acting(self):
        """A phase (waiting on other processes, no CasADi call) in which a signal is raised at
        once rather than noted."""
        self.check()
        self._raise = True
        try:
            yield
        finally:
            self._raise = False

    def __enter__(self) -> DeferredInterrupts:
        if threading.current_thread() is threading.main_thread():
            for s in INTERRUPTING:
                if signal.getsignal(s) is not signal.SIG_IGN:  # an ignored signal stays ignored
                    self._previous[s] = signal.signal(s, self._note)
            _ACTIVE.append(self)
        return self

    def __exit__(self, exc_type, exc, tb):
        for s, handler in self._previous.items():
            signal.signal(s, signal.SIG_DFL if handler is None else handler)  # None: set outside Python
        self._previous = {}
        if self in _ACTIVE:
            _ACTIVE.remove(self)
        if exc_type is None:
            self.check()  # a signal after the last check is not lost
        return False

    def check(self):
        """Raise :class:`SweepInterrupted` if a signal arrived."""
        if self.signum is not None:
            raise SweepInterrupted(self.signum)


def pending_signal() -> int | None:
    """The signal noted by any :class:`DeferredInterrupts` in force, or None."""
    for context in _ACTIVE:
        if context.signum is not None:
            return context.signum
    return None


def check_interrupt():
    """Raise :class:`SweepInterrupted` if a signal was noted (call it after each CasADi call)."""
    signum = pending_signal()
    if signum is not None:
        raise SweepInterrupted(signum)
