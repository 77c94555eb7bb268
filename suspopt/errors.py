"""Exceptions of suspopt.

Bad input raises :class:`ProblemError` (a ``ValueError``); the CLI turns it into exit code 2.
A model that cannot be solved for a given geometry or load is not an exception in the normal
path: results carry ``converged = False`` and an ``error`` text. :class:`ModelError` exists for
the API calls that must return a number and cannot (the CLI maps it to exit code 1).
"""


class ProblemError(ValueError):
    """An input file or argument is wrong; the message names the file and the key."""


class ModelError(RuntimeError):
    """The model could not be solved for the requested geometry or load case."""
