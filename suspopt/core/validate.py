"""The checks every input table shares: numbers in range, known keys, [low, high] pairs.

Each raises :class:`~suspopt.errors.ProblemError` whose message starts with the dotted key, so the
caller only prefixes the file.
"""

from __future__ import annotations

import math
import re

from suspopt.errors import ProblemError

# control characters (C0 but newline and tab, DEL, C1): a terminal acts on them (escape sequences
# clear the screen or recolour it, NUL and BEL misbehave), so text read from a file never shows them raw
_CONTROL = re.compile(r"[\x00-\x08\x0b-\x1f\x7f-\x9f]")


def printable(text: str) -> str:
    """``text`` with every control character shown as its escape (``\\x1b``), safe to print."""
    return _CONTROL.sub(lambda m: repr(m.group())[1:-1], text)


def finite(key: str, value, *, low=None, high=None, low_open=False) -> float:
    """``value`` as a float if it is a finite number in [low, high] (``low_open``: > low)."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ProblemError(f"{key}: expected a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ProblemError(f"{key}: must be a finite number, got {value}")
    if low is not None and (value <= low if low_open else value < low):
        bound = f"> {low:g}" if low_open else f">= {low:g}"
        raise ProblemError(f"{key}: must be {bound}, got {value:g}")
    if high is not None and value > high:
        raise ProblemError(f"{key}: must be <= {high:g}, got {value:g}")
    return value


def check_keys(table: dict, allowed: set, where: str) -> None:
    """Every key of ``table`` must be in ``allowed``; an unknown one is named, with the closest."""
    import difflib

    for key in table:
        if key not in allowed:
            name = f"{where}.{key}" if where else key
            close = difflib.get_close_matches(str(key), sorted(allowed), n=1)
            hint = f"did you mean {close[0]!r}? " if close else ""
            raise ProblemError(f"{name}: unknown key ({hint}expected one of: {', '.join(sorted(allowed))})")


def pair(key: str, value) -> tuple[float, float]:
    """A ``[low, high]`` list of two finite numbers."""
    if not isinstance(value, list) or len(value) != 2:
        raise ProblemError(f"{key}: expected [low, high], got {value!r}")
    return (finite(f"{key}[0]", value[0]), finite(f"{key}[1]", value[1]))


def sub_table(parent: dict, key: str, where: str) -> dict:
    """The table ``parent[key]``; anything else is an error naming ``where``."""
    value = parent[key]
    if not isinstance(value, dict):
        raise ProblemError(f"{where}: expected a table [{where}]")
    return value
