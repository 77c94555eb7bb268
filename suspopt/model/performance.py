"""Steering performance parameters (thesis Table 5.1) from the rack-force curve.

- ``max_rack_force_N`` (A), ``slip_at_max_deg`` (B) and ``ay_at_max_mps2`` (E): the maximum of
  the rack force over ay, located where d F / d ay = 0 (derivative by AD through the
  rootfinders), by safeguarded regula falsi inside the grid interval that brackets it, to
  REL_TOL_AY relative in ay (docs/model.md §6). A largest grid value at an end of the grid is the
  maximum only if the slope there does not point back into the grid; otherwise the end interval
  is searched the same way.
- on-centre rate (C): slope of the rack force between the ends of the on-centre window, per
  degree of slip (``on_centre_rate_N_per_deg``) and per m/s² (``on_centre_rate_N_per_mps2``).
- drop rate (D): the same over the drop window (negative while the force falls).

The model is evaluated at the window ends themselves, not interpolated from the grid.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from suspopt import corners
from suspopt.core import maths as m
from suspopt.core.geometry import DESIGN_FACTORS
from suspopt.corners.mechanism import mechanism_faults
from suspopt.model.axle import ACCEPT_M, MAX_CONDITION, POINT

PERFORMANCE = (
    "max_rack_force_N", "slip_at_max_deg", "ay_at_max_mps2", "on_centre_rate_N_per_deg",
    "on_centre_rate_N_per_mps2", "drop_rate_N_per_deg", "drop_rate_N_per_mps2",
)
# every quantity of the data dictionary a target, constraint or tolerance result can name
QUANTITIES = DESIGN_FACTORS + PERFORMANCE  # fmt: skip
CURVE_COLUMNS = (
    "ay_mps2", "slip_deg", "rack_force_N", "travel_inner_mm", "travel_outer_mm",
    "strut_inner_mm", "strut_outer_mm", "fz_inner_N", "fz_outer_N", "fy_inner_N", "fy_outer_N",
    "mz_inner_Nm", "mz_outer_Nm",
)  # fmt: skip
REL_TOL_AY = 1e-12  # the maximum's ay is refined to this relative step
MAX_REFINE = 60  # regula-falsi steps; the Illinois variant needs about 8 at REL_TOL_AY
DIVERGED_M = 1.0  # a residual above 1 m is no near miss: the solve ran away
NESTED_TOL = 1e-10  # nested Newton on dF/day, in kN per m/s²: 1e-7 N per m/s²
NESTED_MAX_ITER = 50
# a rack force beyond this is no steering system's (ten tonnes on the rack): a runaway solve of a
# corner that is barely a mechanism, reported as a failure, never as a result
MAX_RACK_FORCE_N = 1e5
NOT_CENTRING = "not centring: the rack force is negative at every ay"


@dataclass
class BatchResult:
    """Performance of n configurations; failed rows have NaN values and an error text.

    ``curves`` holds NaN wherever a point did not converge, ``point_ok`` flags each point.
    """

    performance: np.ndarray  # (n, len(PERFORMANCE))
    curves: np.ndarray  # (n, n_ay, len(CURVE_COLUMNS))
    point_ok: np.ndarray  # (n, n_ay)
    converged: np.ndarray  # (n,)
    errors: list
    mechanism_ok: np.ndarray | None = None  # (n,): False where the corner is no mechanism
    # (n,): True where the rack force is positive (centring) at every grid ay above 0, False
    # where it is not, None (unknown) where the curve did not converge at every grid point
    centring: np.ndarray | None = None


def window_rates(force_lo, force_hi, slip_lo, slip_hi, window) -> dict:
    """Rack-force rate over an ay window, per degree of slip and per m/s² (numbers or symbols).

    The one definition of the on-centre and drop rates: the change of rack force between the
    window's ends over the change of slip angle, and over the change of ay.
    """
    df = force_hi - force_lo
    return {"N_per_deg": df / (slip_hi - slip_lo), "N_per_mps2": df / (window[1] - window[0])}


def _windows(problem) -> dict:
    win = problem.performance
    return {"on_centre_rate": win.on_centre_window_mps2, "drop_rate": win.drop_window_mps2}


def _failure_text(ay, row, coordinate: str = "strut") -> str:
    """Why the axle point ``row`` (POINT values) at ``ay`` is not a result.

    ``coordinate`` names the corner's held coordinate (``"strut"``, ``"damper"``).
    """
    out = POINT.unpack(row)
    residual = out["residual"]
    if not np.isfinite(out["slip_residual"]) or out["slip_residual"] > ACCEPT_M:
        return (
            f"no slip angle balances m·ay at ay = {ay:.4g} m/s²: beyond the axle's grip with the "
            "wheels' loads and camber there"
        )
    if not np.isfinite(residual) or residual > DIVERGED_M:
        return (
            f"the corner kinematics diverged at ay = {ay:.4g} m/s²: no closed geometry reaches the "
            "wheel travel this roll needs"
        )
    if residual > ACCEPT_M:
        return (
            f"the corner kinematics did not close at ay = {ay:.4g} m/s² "
            f"(residual {residual * 1e3:.3g} mm > {ACCEPT_M * 1e3:g} mm)"
        )
    if min(out["strut_inner_mm"], out["strut_outer_mm"]) <= 0:
        return f"the {coordinate} would need a negative length at ay = {ay:.4g} m/s² (no real geometry)"
    return (
        f"the mechanism is singular at ay = {ay:.4g} m/s²: the rack cannot steer the wheel there, "
        "so no rack force is defined"
    )


def evaluate_batch(engine, hp: np.ndarray) -> BatchResult:
    """Curves and performance parameters of the configurations in the rows of ``hp`` [m]."""
    coordinate = corners.get(engine.problem.suspension).held.split("_")[0]  # "strut", "damper"
    prob = engine.problem
    n = hp.shape[0]
    grid = prob.ay_grid_mps2
    k = len(grid)
    windows = _windows(prob)
    ays = np.concatenate([grid, *(np.asarray(w, dtype=float) for w in windows.values())])
    errors = [""] * n
    converged = np.ones(n, dtype=bool)
    perf = np.full((n, len(PERFORMANCE)), np.nan)
    curves = np.full((n, k, len(CURVE_COLUMNS)), np.nan)
    curves[:, :, 0] = grid
    point_ok = np.zeros((n, k), dtype=bool)

    limit = engine.slip.grip_limit_mps2
    if prob.load_case.ay_max_mps2 > limit:
        msg = (
            f"load_case.ay_max_mps2 = {prob.load_case.ay_max_mps2:g} m/s² is beyond the axle's "
            f"grip limit of {limit:.6g} m/s²; no slip angle gives m·ay there"
        )
        return BatchResult(
            perf, curves, point_ok, np.zeros(n, dtype=bool), [msg] * n, np.ones(n, dtype=bool),
            np.full(n, None, dtype=object),
        )  # fmt: skip

    rows = np.repeat(hp, len(ays), axis=0)
    batch = engine.points(rows, np.tile(ays, n))
    vals = batch.values.reshape(n, len(ays), -1)
    ok = batch.ok.reshape(n, len(ays))
    faults = mechanism_faults(hp, prob.suspension)
    for i, fault in enumerate(faults):  # no mechanism: whatever the solver returned means nothing
        if fault:
            ok[i] = False
            converged[i] = False
            errors[i] = fault
    for i in np.nonzero(~ok.all(axis=1) & converged)[0]:  # the first failed point names the cause
        j = int(np.argmin(ok[i]))
        converged[i] = False
        errors[i] = _failure_text(ays[j], vals[i, j], coordinate)
    point_ok[:] = ok[:, :k]
    for col, name in enumerate(CURVE_COLUMNS[1:], start=1):
        # a point that failed is no number: NaN, with its flag in point_ok
        curves[:, :, col] = np.where(point_ok, vals[:, :k, POINT.index(name)], np.nan)
    force = vals[:, :, POINT.index("rack_force_N")]
    slip = vals[:, :, POINT.index("slip_deg")]
    with np.errstate(invalid="ignore"):
        absurd = converged & ~(np.abs(np.where(ok, force, 0.0)) <= MAX_RACK_FORCE_N).all(axis=1)
    for i in np.nonzero(absurd)[0]:
        j = int(np.argmax(np.where(ok[i], np.abs(force[i]), 0.0)))
        converged[i] = False
        errors[i] = (
            f"implausible: a rack force of {force[i, j]:.3g} N at ay = {ays[j]:.4g} m/s² is beyond "
            f"{MAX_RACK_FORCE_N:g} N (MAX_RACK_FORCE_N): the corner is barely a mechanism"
        )
    # centring: the force pushes the wheels back to straight ahead at every grid ay above 0
    centring = np.full(n, None, dtype=object)
    above = grid > 0
    known = ok[:, :k].all(axis=1) & converged
    centring[known] = (force[known][:, :k][:, above] > 0).all(axis=1)
    nowhere = known & (force[:, :k][:, above] <= 0).all(axis=1)
    for i in np.nonzero(nowhere)[0]:  # no maximum to report: a failure, never a number
        converged[i] = False
        errors[i] = NOT_CENTRING

    # on-centre and drop rates from the window ends, evaluated after the grid
    for j, (name, window) in enumerate(windows.items()):
        lo, hi = k + 2 * j, k + 2 * j + 1
        rates = window_rates(force[:, lo], force[:, hi], slip[:, lo], slip[:, hi], window)
        for unit, value in rates.items():
            perf[:, PERFORMANCE.index(f"{name}_{unit}")] = value

    ay_star, refine_fail = _locate_maximum(engine, hp, grid, force[:, :k], converged)
    for i in np.nonzero(refine_fail)[0]:
        converged[i] = False
        errors[i] = errors[i] or "the maximum of the rack force could not be located"
    good = np.nonzero(converged)[0]
    if len(good):
        at_max = engine.points(hp[good], ay_star[good])
        f_max = at_max.column("rack_force_N")
        perf[good, PERFORMANCE.index("max_rack_force_N")] = f_max
        perf[good, PERFORMANCE.index("slip_at_max_deg")] = at_max.column("slip_deg")
        perf[good, PERFORMANCE.index("ay_at_max_mps2")] = ay_star[good]
        for j, (i, fine) in enumerate(zip(good, at_max.ok, strict=True)):
            if not fine:
                converged[i] = False
                errors[i] = _failure_text(ay_star[i], at_max.values[j], coordinate)
    perf[~converged] = np.nan
    mechanism_ok = np.array([not fault for fault in faults], dtype=bool)
    return BatchResult(perf, curves, point_ok, converged, errors, mechanism_ok, centring)


def forward_values(engine, hp: np.ndarray, convention: str = "iso"):
    """Design factors and performance of the rows of ``hp`` [m], one row each, and the batch.

    The one forward evaluation the sweep's chunks, the tolerance analysis and the inverse design
    share: the design factors (NaN where the corner is no mechanism) beside the performance of
    :func:`evaluate_batch` (NaN where it failed). Columns follow DESIGN_FACTORS + PERFORMANCE.
    """
    batch = evaluate_batch(engine, hp)
    factors = engine.design_factors(hp, convention)
    factors[~batch.mechanism_ok] = np.nan  # a corner that is no mechanism has no design factors
    return np.hstack([factors, batch.performance]), batch


def _locate_maximum(engine, hp, grid, force, converged):
    """ay of the maximum rack force per configuration, and a flag where that failed."""
    n, k = force.shape
    ay_star = np.full(n, np.nan)
    failed = np.zeros(n, dtype=bool)
    f = np.where(converged[:, None], force, -np.inf)
    top = np.argmax(f, axis=1)
    lo_index, hi_index = np.maximum(top - 1, 0), np.minimum(top + 1, k - 1)
    refine = converged & (top > 0) & (top < k - 1)
    # a largest grid value at an end of the grid is the maximum only if the slope there does
    # not point back into the grid; otherwise the peak lies in the end interval
    for end, inward in ((k - 1, lambda d: d < 0), (0, lambda d: d > 0)):
        at_end = np.nonzero(converged & (top == end))[0]
        ay_star[at_end] = grid[end]
        if len(at_end):
            slope = engine.slopes(hp[at_end], np.full(len(at_end), grid[end]))
            refine[at_end[slope.ok & inward(slope.slope_N_per_mps2)]] = True
    inner = np.nonzero(refine)[0]
    if len(inner) == 0:
        return ay_star, failed
    lo, hi = grid[lo_index[inner]], grid[hi_index[inner]]
    at_lo, at_hi = engine.slopes(hp[inner], lo), engine.slopes(hp[inner], hi)
    d_lo, d_hi = at_lo.slope_N_per_mps2, at_hi.slope_N_per_mps2
    ok = at_lo.ok & at_hi.ok & (d_lo > 0) & (d_hi < 0)
    # regula falsi with the Illinois modification on dF/day = 0 inside [lo, hi]
    side = np.zeros(len(inner))
    prev = np.full(len(inner), np.inf)
    active = ok.copy()
    for _ in range(MAX_REFINE):
        if not active.any():
            break
        a = np.nonzero(active)[0]
        mid = hi[a] - d_hi[a] * (hi[a] - lo[a]) / (d_hi[a] - d_lo[a])
        at_mid = engine.slopes(hp[inner[a]], mid)
        d_mid, ok_mid = at_mid.slope_N_per_mps2, at_mid.ok
        ok[a] &= ok_mid
        pos = d_mid > 0
        lo[a] = np.where(pos, mid, lo[a])
        d_lo[a] = np.where(pos, d_mid, np.where(side[a] == 1, d_lo[a] / 2, d_lo[a]))
        hi[a] = np.where(pos, hi[a], mid)
        d_hi[a] = np.where(pos, np.where(side[a] == -1, d_hi[a] / 2, d_hi[a]), d_mid)
        side[a] = np.where(pos, -1, 1)
        done = (np.abs(mid - prev[a]) <= REL_TOL_AY * mid) | (d_mid == 0) | ~ok_mid
        prev[a] = mid
        ay_star[inner[a]] = mid
        active[a[done]] = False
    failed[inner[~ok | active]] = True
    return ay_star, failed


# ----------------------------------------------------------------------------------------------
# the same parameters as symbolic expressions of the hardpoints


def symbolic_slip_start(engine) -> float:
    """Slip angle Newton starts from when ay is not known as the graph is built [deg].

    The tabulated slip at the first positive grid ay: at or below the root for every ay on the
    grid's rising branch, where Newton on the concave tyre curve converges monotonically.
    """
    return float(engine.slip.start(engine.problem.ay_grid_mps2[1]))


def max_condition_values(engine, hp, ay, alpha0=None) -> dict:
    """The MAX_CONDITION quantities at (hp, ay), symbolic; ``alpha0`` defaults to the symbolic start."""
    alpha0 = symbolic_slip_start(engine) if alpha0 is None else alpha0
    return MAX_CONDITION.unpack(engine.graph.max_condition(hp, ay, alpha0))


def rate_expressions(engine, hp) -> dict:
    """On-centre and drop rates of configuration ``hp`` (symbolic) under their names.

    The model is evaluated at the window ends themselves, with the slip table's start there.
    """
    graph, rates = engine.graph, {}
    for name, (a0, a1) in _windows(engine.problem).items():
        f0 = graph.point_expression(hp, a0, float(engine.slip.start(a0)))
        f1 = graph.point_expression(hp, a1, float(engine.slip.start(a1)))
        values = window_rates(
            f0["rack_force_N"], f1["rack_force_N"], f0["slip_deg"], f1["slip_deg"], (a0, a1)
        )
        rates.update({f"{name}_{unit}": v for unit, v in values.items()})
    return rates


def spp_function(engine):
    """The whole chain as one CasADi Function: (hp [m], ay guess) -> the PERFORMANCE values.

    The ay of the maximum is the root of dF/day = 0 found by a Newton rootfinder around the
    guess (a nested rootfinder: F itself contains the kinematic ones), so the function is
    differentiable in the hardpoints by the implicit function theorem and can be mapped over
    many configurations. A second output is |dF/day| at the returned ay [N per m/s²], to check.
    """
    hp, ay, guess = m.msym("hp", engine.graph.n_hp), m.msym("ay"), m.msym("ay0")
    slope_kn = m.Function("slope", [ay, hp], [max_condition_values(engine, hp, ay)["slope_N_per_mps2"] / 1e3])
    ay_star = m.rootfinder("ay_star", slope_kn, tol=NESTED_TOL, max_iter=NESTED_MAX_ITER)(guess, hp)
    at_max = max_condition_values(engine, hp, ay_star)
    values = {
        "max_rack_force_N": at_max["rack_force_N"], "slip_at_max_deg": at_max["slip_deg"],
        "ay_at_max_mps2": ay_star, **rate_expressions(engine, hp),
    }  # fmt: skip
    residual = m.fabs(at_max["slope_N_per_mps2"])
    return m.Function("spp", [hp, guess], [m.vertcat(*[values[k] for k in PERFORMANCE]), residual])
