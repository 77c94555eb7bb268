"""Exceptions of suspopt.

Bad input raises :class:`ProblemError` (a ``ValueError``); the CLI turns it into exit code 2.
A model that cannot be solved for a given geometry or load is not an exception: results carry
``converged = False`` and an ``error`` text, and the CLI exits with code 1.
"""

import numbers
import signal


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
