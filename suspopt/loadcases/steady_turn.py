"""The front axle's steady left turn: the thesis' half-car load case, ``[load_case] type = "axle"``.

- Roll angle phi = K ay / g, K the roll gradient; the body rolls toward the outside (right).
- Vertical loads (thesis eq. 4.6, 4.7): Fz_in = m (g/2 - ay h / w), Fz_out = m (g/2 + ay h / w);
  the inner wheel is the left one.
- Both tyres run the same slip angle alpha, the smallest non-negative root of
  Fy(Fz_in, alpha) + Fy(Fz_out, alpha) = m ay.
- The rack is held at zero travel; the rack force is the generalised force of both wheels'
  tyre loads on the rack travel (docs/model.md §5).

The module has two sides. The numeric side (NumPy) tabulates the slip angle over ay once per
problem as Newton's start (:class:`SlipTable`) and finds the grip limit. The symbolic side
(:meth:`AxleSteadyTurn.point_expression`) writes the axle at one ay into the graph: the roll, both
corners' poses on the rolled ground, the loads, the slip root and the rack force. With a tyre
that feels camber the slip root moves with the geometry; the table (made at zero inclination) is
then only Newton's start, and the residual of every solution is checked (docs/model.md §4.2).

The load case sees the vehicle (:class:`Vehicle`), the tyre (a
:class:`~suspopt.tyres.base.TyreModel`) and the axle's corner functions, never the whole problem.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import ClassVar

import numpy as np

from suspopt.core import maths as m
from suspopt.core.validate import finite
from suspopt.corners.base import POSE_SIZE
from suspopt.errors import ProblemError
from suspopt.loadcases.base import LoadCase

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
SLIP_TOL = 1e-14  # the graph's slip residual, in units of the axle weight m g: round-off level
# ay_max_mps2 = "grip": this share of the grip limit (the thesis' own 8.5638 m/s² lies 1.4e-5 below
# its car's limit of 8.56392 m/s²); the curve's last point needs a slip angle below the peak
GRIP_SHARE = 1 - 1e-5
LIFT_MARGIN = 1e-9  # the ay range stops this fraction short of wheel lift and of the grip limit
_DEG = 180.0 / math.pi


@dataclass(frozen=True)
class Vehicle:
    """Front-axle data of a steady-turn half-car model."""

    front_axle_mass_kg: float
    roll_gradient_deg_per_g: float
    loaded_radius_mm: float
    track_width_m: float
    cog_height_m: float
    wheelbase_mm: float | None = None  # optional: only the turning radius of a rack sweep needs it

    KEYS: ClassVar[tuple] = (
        "front_axle_mass_kg", "roll_gradient_deg_per_g", "loaded_radius_mm", "track_width_m",
        "cog_height_m", "wheelbase_mm",
    )  # fmt: skip
    REQUIRED: ClassVar[frozenset] = frozenset(KEYS) - {"wheelbase_mm"}
    # the lengths the thesis gives in metres may be given in millimetres, with the unit in the key
    MM_SPELLINGS: ClassVar[dict] = {"track_width_mm": "track_width_m", "cog_height_mm": "cog_height_m"}

    def __post_init__(self):
        finite("vehicle.front_axle_mass_kg", self.front_axle_mass_kg, low=0, low_open=True)
        finite("vehicle.roll_gradient_deg_per_g", self.roll_gradient_deg_per_g, low=0, high=30)
        finite("vehicle.loaded_radius_mm", self.loaded_radius_mm, low=50, high=1000)
        finite("vehicle.track_width_m", self.track_width_m, low=0.3, high=4)
        finite("vehicle.cog_height_m", self.cog_height_m, low=0, low_open=True, high=5)
        if self.wheelbase_mm is not None:
            finite("vehicle.wheelbase_mm", self.wheelbase_mm, low=500, high=10000)

    @classmethod
    def table_keys(cls) -> set:
        """Every key its ``[vehicle]`` table may hold."""
        return {*cls.KEYS, *cls.MM_SPELLINGS}

    @classmethod
    def from_toml(cls, table: dict) -> Vehicle:
        values = {}
        for mm, key in cls.MM_SPELLINGS.items():
            if mm in table:
                if key in table:
                    raise ProblemError(f"vehicle.{mm}: give it once, as {key} [m] or as {mm} [mm]")
                values[key] = finite(f"vehicle.{mm}", table[mm]) / 1000.0
        for k in sorted(cls.REQUIRED):
            if k not in table and k not in values:
                mm = next((s for s, m in cls.MM_SPELLINGS.items() if m == k), None)
                raise ProblemError(f"vehicle.{k}: missing" + (f" (or give {mm})" if mm else ""))
        values.update({k: finite(f"vehicle.{k}", table[k]) for k in sorted(cls.KEYS) if k in table})
        return cls(**values)


# -- numeric side -------------------------------------------------------------------------------


def vertical_loads_n(vehicle, ay_mps2):
    """Inner (left) and outer (right) vertical loads [N]; ay a number, array or CasADi symbol."""
    transfer = ay_mps2 * vehicle.cog_height_m / vehicle.track_width_m
    return vehicle.front_axle_mass_kg * (G / 2 - transfer), vehicle.front_axle_mass_kg * (G / 2 + transfer)


def axle_lateral_force_n(vehicle, tyre, ay_mps2, alpha_deg, xp=np, gammas_rad=(0.0, 0.0)):
    """Sum of both tyres' lateral forces at a common slip angle [N] (inclinations inner, outer)."""
    fz_in, fz_out = vertical_loads_n(vehicle, ay_mps2)
    fy_in = tyre.loads(fz_in, alpha_deg, gammas_rad[0], "inner", xp, moment=False)[0]
    return fy_in + tyre.loads(fz_out, alpha_deg, gammas_rad[1], "outer", xp, moment=False)[0]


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


def _first_peak_deg(vehicle, tyre, ay):
    """Slip angle of the first maximum of the axle's lateral force at this ay [deg]."""
    grid = np.linspace(0.0, SLIP_SPAN_DEG, PEAK_GRID)
    s = axle_lateral_force_n(vehicle, tyre, ay, grid)
    falls = np.nonzero(np.diff(s) < 0)[0]
    k = falls[0] if len(falls) else len(grid) - 1
    lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]
    return float(_golden_max(lambda a: axle_lateral_force_n(vehicle, tyre, ay, a), lo, hi, PEAK_TOL_DEG))


def wheel_lift_mps2(vehicle) -> float:
    """The ay at which the inner wheel's vertical load reaches zero [m/s²]."""
    return G * vehicle.track_width_m / (2 * vehicle.cog_height_m)


def grip_limit_mps2(vehicle, tyre, source: str = "<memory>") -> float:
    """The largest lateral acceleration the front axle's tyres can hold [m/s²].

    Capped just below the inner wheel's lift-off (beyond it the half-car load case has no
    meaning). Raises :class:`ProblemError` naming ``source`` when the tyre coefficients give no
    usable lateral force at all, since then no steady turn has a slip angle.
    """
    mass_kg = vehicle.front_axle_mass_kg

    def margin(ay):
        return axle_lateral_force_n(vehicle, tyre, ay, _first_peak_deg(vehicle, tyre, ay)) - mass_kg * ay

    low, high = AY_LOW_MPS2, min(AY_HIGH_MPS2, wheel_lift_mps2(vehicle) * (1 - LIFT_MARGIN))
    with np.errstate(all="ignore"):  # a bad tyre gives NaN here; it is reported below
        at_low, at_high = margin(low), margin(high)
    if not (np.isfinite(at_low) and at_low > 0):
        raise ProblemError(
            f"{source}: {tyre.source_key()}: these coefficients give the front tyres no lateral "
            f"force to hold a turn (axle force at its peak minus m·ay = {at_low:.4g} N at "
            f"ay = {low:g} m/s²), so no slip angle solves the load case"
        )
    if not np.isfinite(at_high):
        raise ProblemError(
            f"{source}: {tyre.source_key()}: the tyre formula gives no number (NaN) at "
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
    def build(cls, vehicle, tyre, ay_max_mps2: float, source: str = "<memory>", n: int = TABLE_POINTS):
        limit = grip_limit_mps2(vehicle, tyre, source)
        top = min(ay_max_mps2, limit * (1 - LIFT_MARGIN))
        ay = np.linspace(0.0, top, n)
        need = vehicle.front_axle_mass_kg * ay
        grid = np.linspace(0.0, SLIP_SPAN_DEG, TABLE_GRID)
        s = axle_lateral_force_n(vehicle, tyre, ay[:, None], grid[None, :])
        rising = np.diff(s, axis=1) > 0
        first_fall = np.where(rising.all(axis=1), len(grid) - 1, np.argmin(rising, axis=1))
        lo, hi = np.zeros(n), grid[first_fall]
        for _ in range(BISECTIONS):
            mid = 0.5 * (lo + hi)
            below = axle_lateral_force_n(vehicle, tyre, ay, mid) < need
            lo, hi = np.where(below, mid, lo), np.where(below, hi, mid)
        return cls(ay, lo, limit)

    def start(self, ay_mps2):
        """Largest tabulated slip at or below ay: below the root, where Newton is monotone."""
        ay = np.asarray(ay_mps2, dtype=float)
        k = np.clip(np.searchsorted(self.ay_mps2, ay, side="right") - 1, 0, len(self.ay_mps2) - 1)
        return self.alpha_deg[k]


def slip_angle_deg(vehicle, tyre, ay_mps2: float) -> float:
    """The common slip angle of both front tyres at ay [deg] (scalar, to SLIP_TOL_DEG)."""
    from scipy.optimize import brentq

    if ay_mps2 == 0:
        return 0.0
    need = vehicle.front_axle_mass_kg * ay_mps2
    peak = _first_peak_deg(vehicle, tyre, ay_mps2)
    if axle_lateral_force_n(vehicle, tyre, ay_mps2, peak) < need:
        raise ValueError(f"ay = {ay_mps2:g} m/s² is beyond the axle's grip limit")
    return float(
        brentq(
            lambda a: axle_lateral_force_n(vehicle, tyre, ay_mps2, a) - need, 0.0, peak, xtol=SLIP_TOL_DEG
        )
    )


# -- the load case --------------------------------------------------------------------------------


@dataclass(frozen=True)
class AxleSteadyTurn(LoadCase):
    """Steady left turn of the front axle: lateral-acceleration grid from 0 to ``ay_max_mps2``."""

    kind: ClassVar[str] = "axle"
    vehicle_type: ClassVar[type] = Vehicle

    ay_max_mps2: float | None  # None for "grip" until :meth:`at_grip` resolves it
    ay_points: int
    at_grip_limit: bool = False  # ay_max_mps2 = "grip" in the file: GRIP_SHARE of this car's limit

    def __post_init__(self):
        if self.at_grip_limit and self.ay_max_mps2 is None:
            pass  # resolved by the problem, which knows the vehicle and the tyre
        else:
            finite("load_case.ay_max_mps2", self.ay_max_mps2, low=0, low_open=True, high=30)
        if isinstance(self.ay_points, bool) or not isinstance(self.ay_points, int):
            raise ProblemError(f"load_case.ay_points: expected an integer, got {self.ay_points!r}")
        if not 3 <= self.ay_points <= 1000:
            raise ProblemError(f"load_case.ay_points: must be in 3..1000, got {self.ay_points}")

    KEYS: ClassVar[frozenset] = frozenset({"ay_max_mps2", "ay_points"})

    @classmethod
    def from_toml(cls, table: dict) -> AxleSteadyTurn:
        if table["ay_max_mps2"] == "grip":
            return cls(ay_max_mps2=None, ay_points=table["ay_points"], at_grip_limit=True)
        if isinstance(table["ay_max_mps2"], str):
            raise ProblemError(
                f"load_case.ay_max_mps2: expected a number of m/s² or \"grip\" (just below this car's "
                f"grip limit), got {table['ay_max_mps2']!r}"
            )
        ay_max = finite("load_case.ay_max_mps2", table["ay_max_mps2"])
        return cls(ay_max_mps2=ay_max, ay_points=table["ay_points"])

    def at_grip(self, limit_mps2: float) -> AxleSteadyTurn:
        """The load case with ``"grip"`` resolved against this car's grip limit (else itself)."""
        if not self.at_grip_limit:
            return self
        return replace(self, ay_max_mps2=GRIP_SHARE * limit_mps2)

    def to_toml(self) -> list[str]:
        if self.at_grip_limit:  # as it was given; the number it stands for as a comment
            value = "" if self.ay_max_mps2 is None else f"  # {float(self.ay_max_mps2)!r} m/s² for this car"
            return ["[load_case]", f'ay_max_mps2 = "grip"{value}', f"ay_points = {self.ay_points}"]
        return ["[load_case]", f"ay_max_mps2 = {float(self.ay_max_mps2)!r}", f"ay_points = {self.ay_points}"]

    def grid_mps2(self) -> np.ndarray:
        return np.linspace(0.0, self.ay_max_mps2, self.ay_points)

    def start_table(self, vehicle, tyre, source: str = "<memory>") -> SlipTable:
        return SlipTable.build(vehicle, tyre, self.ay_max_mps2, source)

    # -- symbolic side ------------------------------------------------------------------------

    def slip_solver(self, axle):
        """(residual, rootfinder) of the common slip angle: both tyres' Fy sum to m ay.

        The parameter is ay, and with a tyre that takes camber also the inclinations (inner,
        outer) [rad].
        """
        vehicle, tyre = axle.vehicle, axle.tyre
        mass = vehicle.front_axle_mass_kg
        alpha, ay, gammas = m.sym("alpha"), m.sym("ay"), m.sym("gammas", 2)
        if not tyre.camber_input:
            fy, p = axle_lateral_force_n(vehicle, tyre, ay, alpha, m), ay
        else:
            fy = axle_lateral_force_n(vehicle, tyre, ay, alpha, m, (gammas[0], gammas[1]))
            p = m.vertcat(ay, gammas)
        g = m.Function("slip_g", [alpha, p], [(fy - mass * ay) / (mass * G)])
        return g, m.rootfinder("slip", g, tol=SLIP_TOL, max_iter=axle.max_iter)

    def _rigid_state(self, axle, hp, ay, alpha0) -> dict:
        """The rigid axle at one ay: the roll, both corners' states, the slip root and the loads."""
        vehicle, tyre = axle.vehicle, axle.tyre
        slip_g, slip_rf = axle.slip_solver
        roll = math.radians(vehicle.roll_gradient_deg_per_g) / G * ay
        y0 = axle.design_guess(hp)
        y_in = axle.roll_solver(y0, roll, hp)
        y_out = axle.roll_solver(y0, -roll, hp)
        # the outer wheel is the mirror image: its ISO-W inclination is minus its corner's
        gamma_in, gamma_out = axle.inclination(hp, y_in, roll), -axle.inclination(hp, y_out, -roll)
        fz_in, fz_out = vertical_loads_n(vehicle, ay)
        # the inclinations the tyre feels: none for a tyre without camber input, or forced to zero
        tyre_in, tyre_out = (gamma_in, gamma_out) if tyre.feels_inclination else (0.0, 0.0)
        slip_p = m.vertcat(ay, tyre_in, tyre_out) if tyre.camber_input else ay
        alpha = slip_rf(alpha0, slip_p)
        fy_in, mz_in = tyre.loads(fz_in, alpha, tyre_in, "inner", m)
        fy_out, mz_out = tyre.loads(fz_out, alpha, tyre_out, "outer", m)
        return {
            "roll": roll, "y_in": y_in, "y_out": y_out, "gamma_in": gamma_in, "gamma_out": gamma_out,
            "alpha": alpha, "slip_residual": m.fabs(slip_g(alpha, slip_p)),
            "fz_in": fz_in, "fz_out": fz_out, "fy_in": fy_in, "fy_out": fy_out,
            "mz_in": mz_in, "mz_out": mz_out,
            # inner = left: Fy toward the turn centre is outboard (-y); mirrored outer: inboard
            "loads_in": m.vertcat(-fy_in, fz_in, mz_in), "loads_out": m.vertcat(fy_out, fz_out, -mz_out),
        }  # fmt: skip

    def point_expression(self, axle, hp, ay, alpha0) -> dict:
        """The axle at one lateral acceleration, symbolic: a dict of the POINT quantities.

        ``alpha0`` is the slip angle Newton starts from: at or below the root (see
        :meth:`SlipTable.start`).
        """
        st = self._rigid_state(axle, hp, ay, alpha0)
        if axle.compliant is not None:
            return self._compliant_point(axle, hp, ay, st)
        roll, y_in, y_out = st["roll"], st["y_in"], st["y_out"]
        alpha, slip_residual = st["alpha"], st["slip_residual"]
        gamma_in, gamma_out = st["gamma_in"], st["gamma_out"]
        fz_in, fz_out, fy_in, fy_out = st["fz_in"], st["fz_out"], st["fy_in"], st["fy_out"]
        mz_in, mz_out = st["mz_in"], st["mz_out"]
        c_in = axle.corner_values(hp, y_in, roll, st["loads_in"])
        c_out = axle.corner_values(hp, y_out, -roll, st["loads_out"])
        steer = m.sign(c_in["steer_rate_rad_per_m"])
        coordinate = axle.held_coordinate
        return {
            "rack_force_N": -steer * (c_in["q_work_N"] - c_out["q_work_N"]),
            "rack_force_moment_N": -steer * (c_in["q_moment_N"] - c_out["q_moment_N"]),
            "slip_deg": alpha,
            "travel_inner_mm": 1e3 * c_in["travel_m"],
            "travel_outer_mm": 1e3 * c_out["travel_m"],
            "fz_inner_N": fz_in, "fz_outer_N": fz_out, "fy_inner_N": fy_in, "fy_outer_N": fy_out,
            "mz_inner_Nm": mz_in, "mz_outer_Nm": mz_out,
            "strut_inner_mm": 1e3 * coordinate(y_in),
            "strut_outer_mm": 1e3 * coordinate(y_out),
            # a sum, not fmax: fmax would hide a NaN from one wheel behind the other's number
            "residual": c_in["residual"] + c_out["residual"] + slip_residual,
            "inclination_inner_deg": gamma_in * _DEG,
            "inclination_outer_deg": gamma_out * _DEG,
            "slip_residual": slip_residual,  # in units of the axle weight m g
        }  # fmt: skip

    # -- the compliant corners (docs/model.md §12.5) ------------------------------------------

    def compliant_solver(self, axle):
        """(residual, rootfinder) of the axle with compliant corners: u = (inner corner, outer
        corner, slip angle), each corner (x, L, q, lam) as :meth:`AxleGraph.compliant_corner`;
        parameters (ay, roll, hp, each corner's bushing preload f0). The slip row is the rigid
        one's, with each tyre's inclination from its compliant pose."""
        vehicle, tyre = axle.vehicle, axle.tyre
        mass, k = vehicle.front_axle_mass_kg, axle.compliant_size
        u, ay, roll = m.sym("u", 2 * k + 1), m.sym("ay"), m.sym("roll")
        f0_in, f0_out = m.sym("f0_in", axle.compliant.n_q), m.sym("f0_out", axle.compliant.n_q)
        (u_in, u_out), alpha = (u[0:k], u[k:2 * k]), u[2 * k]
        fz_in, fz_out = vertical_loads_n(vehicle, ay)
        gamma_in = axle.inclination(axle.hp, u_in[0:8], roll)
        gamma_out = -axle.inclination(axle.hp, u_out[0:8], -roll)
        tyre_in, tyre_out = (gamma_in, gamma_out) if tyre.feels_inclination else (0.0, 0.0)
        fy_in, mz_in = tyre.loads(fz_in, alpha, tyre_in, "inner", m)
        fy_out, mz_out = tyre.loads(fz_out, alpha, tyre_out, "outer", m)
        rows_in, v_in = axle.compliant_corner(u_in, roll, m.vertcat(-fy_in, fz_in, mz_in), f0_in)
        rows_out, v_out = axle.compliant_corner(u_out, -roll, m.vertcat(fy_out, fz_out, -mz_out), f0_out)
        slip = (fy_in + fy_out - mass * ay) / (mass * G)
        rows = m.vertcat(rows_in, rows_out, slip)
        p = m.vertcat(ay, roll, axle.hp, f0_in, f0_out)
        g = m.Function("compliant_axle_g", [u, p], [rows])
        values = {
            "gamma_in": gamma_in, "gamma_out": gamma_out, "fy_in": fy_in, "fy_out": fy_out,
            "mz_in": mz_in, "mz_out": mz_out, "fz_in": fz_in, "fz_out": fz_out, "slip": m.fabs(slip),
            **{f"{key}_in": v for key, v in v_in.items()}, **{f"{key}_out": v for key, v in v_out.items()},
        }  # fmt: skip
        out = m.Function("compliant_axle_values", [u, p], list(values.values()), ["u", "p"], list(values))
        return g, m.rootfinder("compliant_axle", g, tol=SLIP_TOL, max_iter=axle.max_iter), out

    def _compliant_point(self, axle, hp, ay, rigid):
        """The POINT quantities with compliant corners, Newton started at the rigid solution
        ``rigid`` (:meth:`_rigid_state`) with no deflection and the static joint forces.

        Each bushing's preload is its force in the rigid axle's static state (ay = 0, the tyres'
        loads at their slip root there, which a tyre with camber thrust or conicity makes lateral
        too), so that deflections are measured from the static state."""
        g, rf, values_of = axle.compliant_solver_functions
        static = self._rigid_state(axle, hp, 0.0, 0.0)
        (lam_in, f0_in), (lam_out, f0_out) = (axle.static_bushing_forces(hp, static[f"loads_{side}"])
                                              for side in ("in", "out"))  # fmt: skip
        q0 = m.DM.zeros(axle.compliant.n_q)
        u0 = m.vertcat(rigid["y_in"], q0, lam_in, rigid["y_out"], q0, lam_out, rigid["alpha"])
        roll = rigid["roll"]
        p = m.vertcat(ay, roll, hp, f0_in, f0_out)
        u = rf(u0, p)
        v = values_of.call({"u": u, "p": p})
        k = axle.compliant_size
        steer = m.sign(v["steer_rate_rad_per_m_in"])
        residual = m.norm_inf(g(u, p))
        return {
            "rack_force_N": -steer * (v["q_work_N_in"] - v["q_work_N_out"]),
            "rack_force_moment_N": -steer * (v["q_moment_N_in"] - v["q_moment_N_out"]),
            "slip_deg": u[2 * k],
            "travel_inner_mm": 1e3 * v["travel_m_in"], "travel_outer_mm": 1e3 * v["travel_m_out"],
            "fz_inner_N": v["fz_in"], "fz_outer_N": v["fz_out"], "fy_inner_N": v["fy_in"],
            "fy_outer_N": v["fy_out"], "mz_inner_Nm": v["mz_in"], "mz_outer_Nm": v["mz_out"],
            "strut_inner_mm": 1e3 * u[POSE_SIZE], "strut_outer_mm": 1e3 * u[k + POSE_SIZE],
            "residual": residual,
            "inclination_inner_deg": v["gamma_in"] * _DEG, "inclination_outer_deg": v["gamma_out"] * _DEG,
            "slip_residual": v["slip"],
        }  # fmt: skip
