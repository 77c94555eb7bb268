"""Designs of experiments over hardpoint offsets (docs/model.md §7.1).

Each design is a function of the same shape: it takes the factor names and its settings and
returns a DataFrame with one row per configuration and one column per factor [mm] (plus
``phase`` for the thesis' design). Random designs are seeded, so a seed gives the same rows.

- ``thesis512``: h3 x,y,z, h4 x,y,z, h8 x,y; phase 1 every factor at -r or 0, phase 2 at 0 or +r
  (2 x 2^8 rows; the all-zero configuration is in both phases), in the order of the thesis' loops
  (h8x outermost, h3z innermost).
- ``factorial``: full factorial, K levels evenly over [-r, r] on every factor.
- ``lhs``: Latin hypercube of N points over [-r, r].
- ``sobol``: scrambled Sobol points over [-r, r] (N a power of two keeps their balance).

Errors are :class:`~suspopt.errors.ProblemError` whose message starts with the keyword argument
at fault (``"levels: ..."``), so a front end can name its own option instead.
"""

from __future__ import annotations

import itertools

import numpy as np
import pandas as pd

from suspopt import corners
from suspopt.corners.hardpoints import THESIS_FACTORS, parse_offset_name
from suspopt.errors import ProblemError, check_int

DESIGNS = ("thesis512", "factorial", "lhs", "sobol")
MAX_ROWS = 5_000_000


def thesis512(factors=THESIS_FACTORS, range_mm: float = 10.0) -> pd.DataFrame:
    """The thesis' design; on a double wishbone the same design over the analogous eight offsets
    (each thesis factor's place taken by its analogue in the type's ``default_factors``)."""
    spec = corners.find(lambda s: tuple(factors) == s.default_factors)
    if spec is None:
        allowed = " or ".join(",".join(s.default_factors) for s in corners.every())
        raise ProblemError(f"factors: thesis512 moves exactly {allowed}, got {','.join(factors)}")
    analogue = dict(zip(THESIS_FACTORS, spec.default_factors, strict=True))
    loop_order = tuple(analogue[f] for f in ("h8_dx_mm", "h8_dy_mm", "h4_dx_mm", "h4_dy_mm", "h4_dz_mm",
                                             "h3_dx_mm", "h3_dy_mm", "h3_dz_mm"))  # fmt: skip
    rows = []
    for phase, levels in ((1, (-range_mm, 0.0)), (2, (0.0, range_mm))):
        for combo in itertools.product(levels, repeat=len(loop_order)):
            rows.append((phase, *combo))
    return pd.DataFrame(rows, columns=["phase", *loop_order])[["phase", *factors]]


def factorial(factors, range_mm: float = 10.0, levels: int = 3) -> pd.DataFrame:
    check_int("levels", levels, 2)
    if levels ** len(factors) > MAX_ROWS:
        raise ProblemError(
            f"levels: {levels}^{len(factors)} = {levels ** len(factors)} configurations is more "
            f"than {MAX_ROWS}"
        )
    values = np.linspace(-range_mm, range_mm, levels)
    return pd.DataFrame(list(itertools.product(values, repeat=len(factors))), columns=list(factors))


def _scaled(unit: np.ndarray, factors, range_mm):
    return pd.DataFrame(-range_mm + 2 * range_mm * unit, columns=list(factors))


def lhs(factors, range_mm: float = 10.0, samples: int = 512, seed: int = 0) -> pd.DataFrame:
    from scipy.stats import qmc  # imported here: scipy.stats takes most of a second to load

    unit = qmc.LatinHypercube(d=len(factors), seed=np.random.default_rng(seed)).random(samples)
    return _scaled(unit, factors, range_mm)


def sobol(factors, range_mm: float = 10.0, samples: int = 512, seed: int = 0) -> pd.DataFrame:
    from scipy.stats import qmc

    engine = qmc.Sobol(d=len(factors), scramble=True, seed=np.random.default_rng(seed))
    m = int(np.log2(samples))
    unit = engine.random_base2(m) if 2**m == samples else engine.random(samples)
    return _scaled(unit, factors, range_mm)


def factor_names(factors, default=THESIS_FACTORS) -> tuple:
    """The offset names of ``factors`` (a sequence, or a comma-separated string), checked and
    stripped; ``default`` when there are none (None, empty, or only commas and blanks)."""
    if isinstance(factors, str):
        factors = [f for f in factors.split(",") if f.strip()]
    if factors is None or len(factors) == 0:
        factors = default
    factors = tuple(f.strip() if isinstance(f, str) else f for f in factors)
    for f in factors:
        if not isinstance(f, str):
            raise ProblemError(f"factors: {f!r} is not an offset name")
        try:
            parse_offset_name(f)
        except ProblemError as exc:
            raise ProblemError(f"factors: {exc}") from None
    if len(set(factors)) != len(factors):
        raise ProblemError(f"factors: a factor is named twice in {','.join(factors)}")
    return factors


def make_design(design: str, factors=None, *, range_mm=None, levels=3, samples=512, seed=0):
    """The offsets table of a named design (see the module docstring).

    Every setting is checked, also those the chosen design does not use (they are part of a
    sweep's plan): ``levels`` an integer >= 2, ``samples`` in 1..MAX_ROWS, ``seed`` >= 0,
    ``range_mm`` a positive number; ``factors`` a sequence (or comma-separated string) of
    distinct offset names, default the thesis' eight.
    """
    if design not in DESIGNS:
        raise ProblemError(f"design: {design!r} is not one of {', '.join(DESIGNS)}")
    factors = factor_names(factors)
    if range_mm is None:
        range_mm = 10.0
    number = isinstance(range_mm, int | float | np.integer | np.floating) and not isinstance(range_mm, bool)
    if not (number and np.isfinite(range_mm) and range_mm > 0):
        raise ProblemError(f"range_mm: must be a positive number of millimetres, got {range_mm!r}")
    check_int("levels", levels, 2)
    check_int("samples", samples, 1, MAX_ROWS)
    check_int("seed", seed, 0)  # numpy's generators take no negative seed
    if design == "thesis512":
        return thesis512(factors, range_mm)
    if design == "factorial":
        return factorial(factors, range_mm, levels)
    if design == "lhs":
        return lhs(factors, range_mm, samples, seed)
    return sobol(factors, range_mm, samples, seed)
