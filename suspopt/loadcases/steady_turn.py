"""Steady left turn on the front axle (numeric side of the load case).

- Roll angle phi = K ay / g, K the roll gradient; the body rolls toward the outside (right).
- Vertical loads (thesis eq. 4.6, 4.7): Fz_in = m (g/2 - ay h / w), Fz_out = m (g/2 + ay h / w);
  the inner wheel is the left one.
- Both tyres run the same slip angle alpha, the smallest non-negative root of
  Fy(Fz_in, alpha) + Fy(Fz_out, alpha) = m ay.

With the Pacejka '87 tables the slip angle does not depend on the suspension geometry, so a table
of it over ay is made once per problem; the graph refines it with Newton (and differentiates it)
at any ay. An MF 6.1 tyre feels each wheel's camber, so there the slip root moves with the
geometry; the table (made at zero inclination) is only Newton's start, and the residual of every
solution is checked (docs/model.md §4.2).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from suspopt.errors import ProblemError
from suspopt.tyres.pacejka87 import aligning_moment, lateral_force

G = 9.81  # [m/s²]
SLIP_SPAN_DEG = 30.0  # slip angles searched for the tyre's peak; road tyres peak below 15°
PEAK_GRID = 601  # slip grid of the peak search (0.05° steps)
TABLE_GRID = 301  # slip grid that brackets each root of the slip table (0.1° steps)
TABLE_POINTS = 801  # ay points of the slip table
BISECTIONS = 60  # halvings of a 30° bracket: below 1e-16°
AY_LOW_MPS2 = 1e-6  # the grip-limit search starts just above a straight line
AY_HIGH_MPS2 = 50.0  # ... and ends at 5 g, or where the inner wheel lifts, if that comes first
PEAK_TOL_DEG = 1e-10  # the peak's slip angle; the peak force is flat there, so this is ample
GRIP_TOL_MPS2 = 1e-12  # the grip limit
SLIP_TOL_DEG = 1e-13  # the scalar slip root of :func:`slip_angle_deg`


def vertical_loads_n(problem, ay_mps2):
    """Inner (left) and outer (right) vertical loads [N]; ay a number, array or CasADi symbol."""
    v = problem.vehicle
    transfer = ay_mps2 * v.cog_height_m / v.track_width_m
    return v.front_axle_mass_kg * (G / 2 - transfer), v.front_axle_mass_kg * (G / 2 + transfer)


def wheel_loads(problem, fz_n, slip_deg, gamma_rad, wheel: str, xp=np, moment: bool = True):
    """(Fy toward the turn centre [N], Mz about the ground normal, up [N m]) of one wheel.

    ``slip_deg`` is the axle's slip angle as suspopt reports it, positive in the left turn;
    ``wheel`` is ``"inner"`` (left) or ``"outer"`` (right). The Pacejka '87 tables take neither
    camber nor side. An MF 6.1 file is evaluated in its ISO-W axes (docs/model.md §4.2): the ISO
    slip angle is -slip, Fy along +y_W points to the wheel's left, toward the centre of a left
    turn, for both wheels; the file describes the tyre on the side its TYRESIDE names and the
    other side's tyre is its mirror image, Fy(a, g) = -Fy_file(-a, -g), Mz(a, g) = -Mz_file(-a, -g).
    With ``moment=False`` the Pacejka '87 path leaves Mz out (None), for the slip solves.
    """
    if problem.tyre_file is None:
        fy = lateral_force(fz_n / 1e3, slip_deg, problem.lateral, xp)
        return fy, aligning_moment(fz_n / 1e3, slip_deg, problem.aligning, xp) if moment else None
    from suspopt.tyres.mf61 import steady_state

    alpha = -slip_deg * (np.pi / 180.0)
    side = "inner" if problem.tyre_file.tyreside == "LEFT" else "outer"
    pressure = problem.inflation_pressure_pa
    if wheel == side:
        out = steady_state(problem.tyre_file, fz_n, alpha, gamma_rad, pressure, xp=xp)
        return out.fy, out.mz
    out = steady_state(problem.tyre_file, fz_n, -alpha, -gamma_rad, pressure, xp=xp)
    return -out.fy, -out.mz


def axle_lateral_force_n(problem, ay_mps2, alpha_deg, xp=np, gammas_rad=(0.0, 0.0)):
    """Sum of both tyres' lateral forces at a common slip angle [N] (inclinations inner, outer)."""
    fz_in, fz_out = vertical_loads_n(problem, ay_mps2)
    fy_in = wheel_loads(problem, fz_in, alpha_deg, gammas_rad[0], "inner", xp, moment=False)[0]
    return fy_in + wheel_loads(problem, fz_out, alpha_deg, gammas_rad[1], "outer", xp, moment=False)[0]


def _golden_max(f, lo: float, hi: float, tol: float) -> float:
    """Maximiser of a unimodal f on [lo, hi] by golden-section search, to ``tol``.

    Plain NumPy, so that building a graph does not import scipy.optimize (a quarter of a second).
    """
    ratio = (np.sqrt(5.0) - 1.0) / 2.0
    a, b = lo, hi
    c, d = b - ratio * (b - a), a + ratio * (b - a)
    fc, fd = f(c), f(d)
    while b - a > tol:
        if fc >= fd:
            b, d, fd = d, c, fc
            c = b - ratio * (b - a)
            fc = f(c)
        else:
            a, c, fc = c, d, fd
            d = a + ratio * (b - a)
            fd = f(d)
    return 0.5 * (a + b)


def _bisect_root(f, lo: float, hi: float, tol: float) -> float:
    """Root of f on [lo, hi] (f(lo) > 0 > f(hi)) by bisection, to ``tol``."""
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if f(mid) > 0:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def _first_peak_deg(problem, ay):
    """Slip angle of the first maximum of the axle's lateral force at this ay [deg]."""
    grid = np.linspace(0.0, SLIP_SPAN_DEG, PEAK_GRID)
    s = axle_lateral_force_n(problem, ay, grid)
    falls = np.nonzero(np.diff(s) < 0)[0]
    k = falls[0] if len(falls) else len(grid) - 1
    lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]
    return float(_golden_max(lambda a: axle_lateral_force_n(problem, ay, a), lo, hi, PEAK_TOL_DEG))


def _tyre_key(problem) -> str:
    return "tyre.lateral" if problem.tyre_file is None else f"tyre.file ({problem.tyre_file.source})"


def wheel_lift_mps2(problem) -> float:
    """The ay at which the inner wheel's vertical load reaches zero [m/s²]."""
    v = problem.vehicle
    return G * v.track_width_m / (2 * v.cog_height_m)


def grip_limit_mps2(problem) -> float:
    """The largest lateral acceleration the front axle's tyres can hold [m/s²].

    Capped just below the inner wheel's lift-off (beyond it the half-car load case has no
    meaning). Raises :class:`ProblemError` when the tyre coefficients give no usable lateral
    force at all, since then no steady turn has a slip angle.
    """
    mass_kg = problem.vehicle.front_axle_mass_kg

    def margin(ay):
        return axle_lateral_force_n(problem, ay, _first_peak_deg(problem, ay)) - mass_kg * ay

    low, high = AY_LOW_MPS2, min(AY_HIGH_MPS2, wheel_lift_mps2(problem) * (1 - 1e-9))
    with np.errstate(all="ignore"):  # a bad tyre gives NaN here; it is reported below
        at_low, at_high = margin(low), margin(high)
    if not (np.isfinite(at_low) and at_low > 0):
        raise ProblemError(
            f"{problem.source}: {_tyre_key(problem)}: these coefficients give the front tyres no lateral "
            f"force to hold a turn (axle force at its peak minus m·ay = {at_low:.4g} N at "
            f"ay = {low:g} m/s²), so no slip angle solves the load case"
        )
    if not np.isfinite(at_high):
        raise ProblemError(
            f"{problem.source}: {_tyre_key(problem)}: the tyre formula gives no number (NaN) at "
            f"ay = {high:.4g} m/s²; check the coefficients"
        )
    if at_high > 0:  # the tyres hold until the inner wheel lifts
        return float(high)
    return float(_bisect_root(margin, low, high, GRIP_TOL_MPS2))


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
    def build(cls, problem, n: int = TABLE_POINTS) -> SlipTable:
        limit = grip_limit_mps2(problem)
        top = min(problem.load_case.ay_max_mps2, limit * (1 - 1e-9))
        ay = np.linspace(0.0, top, n)
        need = problem.vehicle.front_axle_mass_kg * ay
        grid = np.linspace(0.0, SLIP_SPAN_DEG, TABLE_GRID)
        s = axle_lateral_force_n(problem, ay[:, None], grid[None, :])
        rising = np.diff(s, axis=1) > 0
        first_fall = np.where(rising.all(axis=1), len(grid) - 1, np.argmin(rising, axis=1))
        lo, hi = np.zeros(n), grid[first_fall]
        for _ in range(BISECTIONS):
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
    """The common slip angle of both front tyres at ay [deg] (scalar, to SLIP_TOL_DEG)."""
    from scipy.optimize import brentq

    if ay_mps2 == 0:
        return 0.0
    need = problem.vehicle.front_axle_mass_kg * ay_mps2
    peak = _first_peak_deg(problem, ay_mps2)
    if axle_lateral_force_n(problem, ay_mps2, peak) < need:
        raise ValueError(f"ay = {ay_mps2:g} m/s² is beyond the axle's grip limit")
    return float(
        brentq(lambda a: axle_lateral_force_n(problem, ay_mps2, a) - need, 0.0, peak, xtol=SLIP_TOL_DEG)
    )
