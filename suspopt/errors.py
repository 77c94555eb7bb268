"""Exceptions of suspopt.

Bad input raises :class:`ProblemError` (a ``ValueError``); the CLI turns it into exit code 2.
A model that cannot be solved for a given geometry or load is not an exception: results carry
``converged = False`` and an ``error`` text, and the CLI exits with code 1.
"""


class ProblemError(ValueError):
    """An input file or argument is wrong; the message names the file and the key."""
