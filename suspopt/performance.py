"""Steering performance parameters (thesis Table 5.1) from the rack-force curve.

- ``max_rack_force_N`` (A), ``slip_at_max_deg`` (B) and ``ay_at_max_mps2`` (E): the maximum of
  the rack force over ay, located where d F / d ay = 0 (derivative by AD through the
  rootfinders), by safeguarded regula falsi inside the grid interval that brackets it, to 1e-9
  relative in ay. A maximum at the end of the grid is reported at ay_max.
- on-centre rate (C): slope of the rack force between the ends of the on-centre window, per
  degree of slip (``on_centre_rate_N_per_deg``) and per m/s² (``on_centre_rate_N_per_mps2``).
- drop rate (D): the same over the drop window (negative while the force falls).

The model is evaluated at the window ends themselves, not interpolated from the grid.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .axle import ACCEPT_M, POINT_OUTPUTS

PERFORMANCE = (
    "max_rack_force_N", "slip_at_max_deg", "ay_at_max_mps2", "on_centre_rate_N_per_deg",
    "on_centre_rate_N_per_mps2", "drop_rate_N_per_deg", "drop_rate_N_per_mps2",
)  # fmt: skip
CURVE_COLUMNS = (
    "ay_mps2", "slip_deg", "rack_force_N", "travel_inner_mm", "travel_outer_mm",
    "strut_inner_mm", "strut_outer_mm", "fz_inner_N", "fz_outer_N", "fy_inner_N", "fy_outer_N",
    "mz_inner_Nm", "mz_outer_Nm",
)  # fmt: skip
REL_TOL_AY = 1e-12
MAX_REFINE = 60


@dataclass
class BatchResult:
    """Performance of n configurations; failed rows have NaN values and an error text."""

    performance: np.ndarray  # (n, len(PERFORMANCE))
    curves: np.ndarray  # (n, n_ay, len(CURVE_COLUMNS))
    converged: np.ndarray  # (n,)
    errors: list


def _failure_text(ay, row) -> str:
    """Why the axle point ``row`` (POINT_OUTPUTS values) at ``ay`` is not a result."""
    out = dict(zip(POINT_OUTPUTS, row, strict=True))
    residual = out["residual"]
    if not np.isfinite(residual) or residual > 1.0:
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
        return f"the strut would need a negative length at ay = {ay:.4g} m/s² (no real geometry)"
    return (
        f"the mechanism is singular at ay = {ay:.4g} m/s²: the rack cannot steer the wheel there, "
        "so no rack force is defined"
    )


def evaluate_batch(engine, hp: np.ndarray) -> BatchResult:
    """Curves and performance parameters of the configurations in the rows of ``hp`` [m]."""
    prob = engine.problem
    n = hp.shape[0]
    grid = prob.ay_grid_mps2
    k = len(grid)
    win = prob.performance
    extra = np.array([*win.on_centre_window_mps2, *win.drop_window_mps2])
    ays = np.concatenate([grid, extra])
    errors = [""] * n
    converged = np.ones(n, dtype=bool)
    perf = np.full((n, len(PERFORMANCE)), np.nan)
    curves = np.full((n, k, len(CURVE_COLUMNS)), np.nan)
    curves[:, :, 0] = grid

    limit = engine.slip.grip_limit_mps2
    if prob.load_case.ay_max_mps2 > limit:
        msg = (
            f"load_case.ay_max_mps2 = {prob.load_case.ay_max_mps2:g} m/s² is beyond the axle's "
            f"grip limit of {limit:.6g} m/s²; no slip angle gives m·ay there"
        )
        return BatchResult(perf, curves, np.zeros(n, dtype=bool), [msg] * n)

    rows = np.repeat(hp, len(ays), axis=0)
    batch = engine.points(rows, np.tile(ays, n))
    vals = batch.values.reshape(n, len(ays), -1)
    ok = batch.ok.reshape(n, len(ays))
    idx = {name: i for i, name in enumerate(POINT_OUTPUTS)}
    for i in np.nonzero(~ok.all(axis=1))[0]:  # the first failed point names the cause
        j = int(np.argmin(ok[i]))
        converged[i] = False
        errors[i] = _failure_text(ays[j], vals[i, j])
    for col, name in enumerate(CURVE_COLUMNS[1:], start=1):
        curves[:, :, col] = vals[:, :k, idx[name]]
    force = vals[:, :, idx["rack_force_N"]]
    slip = vals[:, :, idx["slip_deg"]]

    # on-centre and drop rates from the window ends
    for j0, name in ((k, "on_centre_rate"), (k + 2, "drop_rate")):
        df = force[:, j0 + 1] - force[:, j0]
        perf[:, PERFORMANCE.index(f"{name}_N_per_deg")] = df / (slip[:, j0 + 1] - slip[:, j0])
        perf[:, PERFORMANCE.index(f"{name}_N_per_mps2")] = df / (ays[j0 + 1] - ays[j0])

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
                errors[i] = _failure_text(ay_star[i], at_max.values[j])
    perf[~converged] = np.nan
    return BatchResult(perf, curves, converged, errors)


def _locate_maximum(engine, hp, grid, force, converged):
    """ay of the maximum rack force per configuration, and a flag where that failed."""
    n, k = force.shape
    ay_star = np.full(n, np.nan)
    failed = np.zeros(n, dtype=bool)
    f = np.where(converged[:, None], force, -np.inf)
    top = np.argmax(f, axis=1)
    ay_star[top == k - 1] = grid[-1]
    ay_star[top == 0] = 0.0
    inner = np.nonzero(converged & (top > 0) & (top < k - 1))[0]
    if len(inner) == 0:
        return ay_star, failed
    lo, hi = grid[top[inner] - 1], grid[top[inner] + 1]
    _, d_lo, ok_lo = engine.slopes(hp[inner], lo)
    _, d_hi, ok_hi = engine.slopes(hp[inner], hi)
    ok = ok_lo & ok_hi & (d_lo > 0) & (d_hi < 0)
    # regula falsi with the Illinois modification on dF/day = 0 inside [lo, hi]
    side = np.zeros(len(inner))
    prev = np.full(len(inner), np.inf)
    active = ok.copy()
    for _ in range(MAX_REFINE):
        if not active.any():
            break
        a = np.nonzero(active)[0]
        mid = hi[a] - d_hi[a] * (hi[a] - lo[a]) / (d_hi[a] - d_lo[a])
        _, d_mid, ok_mid = engine.slopes(hp[inner[a]], mid)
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
