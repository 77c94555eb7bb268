"""Exceptions of suspopt.

Bad input raises :class:`ProblemError` (a ``ValueError``); the CLI turns it into exit code 2.
A model that cannot be solved for a given geometry or load is not an exception: results carry
``converged = False`` and an ``error`` text, and the CLI exits with code 1.
"""

import contextlib
import numbers
import signal
import threading


class ProblemError(ValueError):
    """An input file or argument is wrong; the message names the file and the key."""


class ModelFailure(RuntimeError):
    """The forward model fails at the design to analyse, or no start gave a usable optimum (the
    CLI exits with 1)."""


def check_int(name: str, value, low: int, high: int | None = None) -> int:
    """``value`` as an int if it is a whole number in low..high, else a :class:`ProblemError`
    naming ``name`` (a keyword, or the option the CLI reads it from). NumPy integers count; bool
    does not."""
    is_int = isinstance(value, numbers.Integral) and not isinstance(value, bool)
    if not is_int or value < low or (high is not None and value > high):
        want = f"an integer >= {low}" if high is None else f"an integer in {low}..{high}"
        raise ProblemError(f"{name}: must be {want}, got {value if is_int else repr(value)}")
    return int(value)


class SweepInterrupted(KeyboardInterrupt):
    """A run stopped by a signal (a sweep after its last chunk was written, a solve at its next
    iteration); ``signum`` names the signal, and the CLI exits with 128 + it."""

    def __init__(self, signum: int):
        self.signum = signum
        super().__init__(f"sweep interrupted by {signal.Signals(signum).name}")


class WorkerMismatch(RuntimeError):
    """A worker runs another suspopt or model version than the client (raised on the worker)."""


class ChunkFailed(RuntimeError):
    """A chunk failed on the cluster on every attempt; the finished chunks are on disk."""


class ClusterLost(ChunkFailed):
    """The Dask cluster went away during a sweep (its scheduler, or every worker for good): the
    run failed, not its input (the CLI exits with 1); the finished chunks are on disk."""


# -- signals deferred while CasADi computes ------------------------------------------------------
# A SIGINT or SIGTERM must not land inside a CasADi call: Python's KeyboardInterrupt raised there
# turns into a SWIG error or is swallowed (CasADi's solvers catch it and go on). Inside
# :class:`DeferredInterrupts` the handlers only take note; the code acts between calls
# (:func:`check_interrupt`), and an IPOPT solve asks :func:`pending_signal` at every iteration.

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

    def __enter__(self) -> "DeferredInterrupts":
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
