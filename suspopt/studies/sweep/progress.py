"""The progress bar of a sweep: tqdm on a terminal when asked for, else a bar nobody sees."""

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


def progress_bar(show: bool, total: int, parts: list, design: str):
    """A bar over ``total`` configurations that starts at the rows of the ``parts`` already done."""
    if not (show and sys.stderr.isatty()):
        return _NoBar()
    from tqdm import tqdm

    return tqdm(
        total=total, initial=sum(len(p) for p in parts if p is not None), unit="config",
        file=sys.stderr, desc=f"sweep {design}",
    )  # fmt: skip
