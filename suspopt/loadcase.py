"""Steady left turn on the front axle (numeric side of the load case).

- Roll angle phi = K ay / g, K the roll gradient; the body rolls toward the outside (right).
- Vertical loads (thesis eq. 4.6, 4.7): Fz_in = m (g/2 - ay h / w), Fz_out = m (g/2 + ay h / w);
  the inner wheel is the left one.
- Both tyres run the same slip angle alpha, the smallest non-negative root of
  Fy(Fz_in, alpha) + Fy(Fz_out, alpha) = m ay.

The slip angle does not depend on the suspension geometry, so a table of it over ay is made once
per problem; the graph refines it with Newton (and differentiates it) at any ay.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq, minimize_scalar

from .tyre import lateral_force

G = 9.81  # [m/s²]


def vertical_loads_n(problem, ay_mps2):
    """Inner (left) and outer (right) vertical loads [N]; ay a number, array or CasADi symbol."""
    v = problem.vehicle
    transfer = ay_mps2 * v.cog_height_m / v.track_width_m
    return v.front_axle_mass_kg * (G / 2 - transfer), v.front_axle_mass_kg * (G / 2 + transfer)


def axle_lateral_force_n(problem, ay_mps2, alpha_deg, xp=np):
    """Sum of both tyres' lateral forces at a common slip angle [N]."""
    fz_in, fz_out = vertical_loads_n(problem, ay_mps2)
    return lateral_force(fz_in / 1e3, alpha_deg, problem.lateral, xp) + lateral_force(
        fz_out / 1e3, alpha_deg, problem.lateral, xp
    )


def _first_peak_deg(problem, ay):
    """Slip angle of the first maximum of the axle's lateral force at this ay [deg]."""
    grid = np.linspace(0.0, 30.0, 601)
    s = axle_lateral_force_n(problem, ay, grid)
    falls = np.nonzero(np.diff(s) < 0)[0]
    k = falls[0] if len(falls) else len(grid) - 1
    lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]
    res = minimize_scalar(
        lambda a: -axle_lateral_force_n(problem, ay, a),
        bounds=(lo, hi),
        method="bounded",
        options={"xatol": 1e-10},
    )
    return float(res.x)


def grip_limit_mps2(problem) -> float:
    """The largest lateral acceleration the front axle's tyres can hold [m/s²]."""
    m = problem.vehicle.front_axle_mass_kg

    def margin(ay):
        return axle_lateral_force_n(problem, ay, _first_peak_deg(problem, ay)) - m * ay

    return float(brentq(margin, 1e-6, 50.0, xtol=1e-12))


@dataclass(frozen=True)
class SlipTable:
    """Slip angle over ay, with a lower-bound lookup used as Newton's starting point.

    Made by vectorised bisection on [0, first grid peak of the axle force], so every tabulated
    value is at or below the true root (Newton from below converges monotonically on the
    concave rising branch of the tyre curve).
    """

    ay_mps2: np.ndarray
    alpha_deg: np.ndarray
    grip_limit_mps2: float

    @classmethod
    def build(cls, problem, n: int = 801) -> SlipTable:
        limit = grip_limit_mps2(problem)
        top = min(problem.load_case.ay_max_mps2, limit * (1 - 1e-9))
        ay = np.linspace(0.0, top, n)
        need = problem.vehicle.front_axle_mass_kg * ay
        grid = np.linspace(0.0, 30.0, 301)
        s = axle_lateral_force_n(problem, ay[:, None], grid[None, :])
        rising = np.diff(s, axis=1) > 0
        first_fall = np.where(rising.all(axis=1), len(grid) - 1, np.argmin(rising, axis=1))
        lo, hi = np.zeros(n), grid[first_fall]
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            below = axle_lateral_force_n(problem, ay, mid) < need
            lo, hi = np.where(below, mid, lo), np.where(below, hi, mid)
        return cls(ay, lo, limit)

    def start(self, ay_mps2):
        """Largest tabulated slip at or below ay: below the root, where Newton is monotone."""
        ay = np.asarray(ay_mps2, dtype=float)
        k = np.clip(np.searchsorted(self.ay_mps2, ay, side="right") - 1, 0, len(self.ay_mps2) - 1)
        return self.alpha_deg[k]


def slip_angle_deg(problem, ay_mps2: float) -> float:
    """The common slip angle of both front tyres at ay [deg] (scalar, to 1e-12 deg)."""
    if ay_mps2 == 0:
        return 0.0
    m = problem.vehicle.front_axle_mass_kg
    peak = _first_peak_deg(problem, ay_mps2)
    if axle_lateral_force_n(problem, ay_mps2, peak) < m * ay_mps2:
        raise ValueError(f"ay = {ay_mps2:g} m/s² is beyond the axle's grip limit")
    return float(
        brentq(lambda a: axle_lateral_force_n(problem, ay_mps2, a) - m * ay_mps2, 0.0, peak, xtol=1e-13)
    )
