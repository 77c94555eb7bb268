"""Checks that a corner is a mechanism at all, before anything is solved.

The closure equations happily "converge" for shapes no real corner has (a strut top below the
ball joint gives castor 165°; a zero-length steering axis gives castor 0° and a 4 m roll centre),
so the design position is checked first, with plain NumPy on the hardpoints (left corner, suspopt
frame, metres). Each corner type lists its own checks (``CornerType.checks``, in its module);
this module runs them on rows of configurations. Some are plausibility bounds (their texts start
``implausible:``): shapes that are mechanisms but give numbers no corner has (a KPI of -77°, a
static camber of 79°, a damper that does not move); they fail the same way.

:func:`mechanism_faults` works on rows of many configurations at once (a sweep flags each row);
:func:`check_mechanism` raises for a single problem.
"""

from __future__ import annotations

import numpy as np

from suspopt import corners
from suspopt.corners.hardpoints import flat_m, suspension_of
from suspopt.errors import ProblemError

IMPLAUSIBLE = "implausible: "  # how a plausibility bound's text starts (a mechanism, but no real one)


def mechanism_faults(hp: np.ndarray, suspension: str = corners.DEFAULT) -> list[str]:
    """One text per row of ``hp`` (k, 3 x points) [m]: empty where the corner is a mechanism."""
    spec = corners.get(suspension)
    hp = np.atleast_2d(np.asarray(hp, dtype=float))
    with np.errstate(invalid="ignore", divide="ignore"):  # degenerate rows give NaN: a fault
        p = {h: hp[:, 3 * i : 3 * i + 3] for i, h in enumerate(spec.points)}
        checks = spec.checks(p)
    faults = [[] for _ in range(len(hp))]
    for ok, text in checks:
        for i in np.nonzero(~np.asarray(ok, dtype=bool))[0]:
            faults[i].append(text)
    return [_fault_text(f) for f in faults]


def _fault_text(found: list[str]) -> str:
    """'' or 'not a mechanism: ...' and/or 'implausible: ...' (the plausibility bounds)."""
    bounds = [t.removeprefix(IMPLAUSIBLE) for t in found if t.startswith(IMPLAUSIBLE)]
    broken = [t for t in found if not t.startswith(IMPLAUSIBLE)]
    parts = ["not a mechanism: " + "; ".join(broken)] if broken else []
    return "; ".join(parts + ([IMPLAUSIBLE + "; ".join(bounds)] if bounds else []))


def check_mechanism(hardpoints_mm: dict, where: str = "hardpoints") -> None:
    """Raise :class:`ProblemError` naming the points when the corner is no mechanism."""
    fault = mechanism_faults(flat_m(hardpoints_mm), suspension_of(hardpoints_mm))[0]
    if fault:
        raise ProblemError(f"{where}: {fault}")
