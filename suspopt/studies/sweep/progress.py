"""The progress bar of a sweep (and of a Monte Carlo): tqdm when asked for and stderr is a
terminal, else a bar nobody sees.

The CLI asks for it unless ``--quiet``; a terminal that reports a width of 0 gets 80 columns.
"""

from __future__ import annotations

import sys


class _NoBar:
    """A progress bar nobody sees, without importing tqdm for it."""

    def update(self, n: int = 1):
        pass

    def set_postfix_str(self, text: str = "", refresh: bool = True):
        pass

    def close(self):
        pass


def progress_bar(show: bool, total: int, parts: list, design: str, unit: str = "config"):
    """A bar over ``total`` configurations (or ``unit``) that starts at the rows of the ``parts``
    already done."""
    if not (show and sys.stderr.isatty()):
        return _NoBar()
    import os

    from tqdm import tqdm

    try:  # a terminal that reports no width (some containers' ttys) would get a bar of 0 columns
        columns = os.get_terminal_size(sys.stderr.fileno()).columns
    except OSError:
        columns = 0
    return tqdm(
        total=total, initial=sum(len(p) for p in parts if p is not None), unit=unit,
        file=sys.stderr, desc=f"sweep {design}" if unit == "config" else design,
        ncols=None if columns else 80,
    )  # fmt: skip
