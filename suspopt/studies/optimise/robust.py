"""Robust goals of an inverse design: the NLP's first-order variance and the scatter report.

A robust goal (``sigmas = k`` on a range, ``sigma_max``) needs hardpoint tolerances. In the NLP
its first-order variance is a smooth expression of the variables (:func:`variance_function`);
at the chosen design :func:`scatter_report` gives every goal's sigma, first order and from a
Monte Carlo check, and decides whether the scatter requirements are met.
"""

from __future__ import annotations

import math

import numpy as np

from suspopt import corners
from suspopt.core import maths as m
from suspopt.core.geometry import DESIGN_FACTORS
from suspopt.model.performance import PERFORMANCE, max_condition_values, rate_expressions
from suspopt.studies.optimise.targets import FEAS_TOL, MAX_QUANTITIES, Target, Targets


def needs_tolerances(targets: Targets) -> str:
    """The error of targets with a scatter requirement given no tolerances ("" if none has one)."""
    for kind, group in (("targets", targets.targets), ("constraints", targets.constraints)):
        for t in group:
            if t.is_robust:
                key = "sigmas" if t.sigmas is not None else "sigma_max"
                return (
                    f"{targets.source}: {kind}.{t.name}.{key} is a scatter requirement, which needs "
                    f"hardpoint tolerances: give --tolerances T.toml (the format of "
                    f"problems/tolerances_example.toml)"
                )
    return ""


def variance_function(engine, convention: str, names: list, sigma_m: np.ndarray, ay_max: float):
    """(hp [m], a = ay / ay_max, interior) -> first-order variance of each named quantity.

    variance = sum_k (dq/dp_k sigma_k)², the gradient taken at the NLP's point (hp, a):

    - the maximum rack force F* = F(p, ay*): dF*/dp = dF/dp, by the envelope theorem in the
      interior form (dF/day = 0 there) and because ay* = ay_max is fixed at the end of the grid;
    - its ay: day*/dp = -g_p / g_ay with g = dF/day (the implicit function theorem on g = 0),
      0 at the end of the grid (``interior`` = 0);
    - the slip at the maximum: alpha_p + alpha_ay day*/dp;
    - design factors and rates: their plain gradients.

    The gradients go through every rootfinder by AD; the NLP's own derivatives of these are
    second (third for ay* and the slip) derivatives of the chain, which CasADi's AD gives.
    """
    n = engine.graph.n_hp
    hp, a, interior = m.msym("hp", n), m.msym("a"), m.msym("interior")
    grads = {}
    if set(names) & set(DESIGN_FACTORS):
        factors = engine.factor_functions[convention](hp)
        grads.update({k: m.jacobian(factors[i], hp) for i, k in enumerate(DESIGN_FACTORS) if k in names})
    if set(names) & set(MAX_QUANTITIES):
        out = max_condition_values(engine, hp, a * ay_max)
        grads["max_rack_force_N"] = m.jacobian(out["rack_force_N"], hp)
        if set(names) & {"ay_at_max_mps2", "slip_at_max_deg"}:
            slope = out["slope_N_per_mps2"]
            g_ay = m.jacobian(slope, a) / ay_max
            ay_p = m.if_else(interior, -m.jacobian(slope, hp) / g_ay, m.DM.zeros(1, n))
            grads["ay_at_max_mps2"] = ay_p
            alpha = out["slip_deg"]
            grads["slip_at_max_deg"] = m.jacobian(alpha, hp) + m.jacobian(alpha, a) / ay_max * ay_p
    if set(names) & {p for p in PERFORMANCE if "rate" in p}:
        rates = rate_expressions(engine, hp)
        grads.update({k: m.jacobian(v, hp) for k, v in rates.items() if k in names})
    s = m.DM(np.asarray(sigma_m, dtype=float))
    # per coordinate -> per offset: a point's scatter moves its followers too (moves_with)
    move = corners.get(engine.problem.suspension).offset_matrix()
    rates = len(engine.problem.rate_names())
    if rates:  # a bushing rate's factor is its own variable
        move = np.block([[move, np.zeros((len(move), rates))],
                         [np.zeros((rates, move.shape[1])), np.eye(rates)]])  # fmt: skip
    move = m.DM(move)
    terms = [(grads[k] @ move).T * s for k in names]
    return m.Function("variances", [hp, a, interior], [m.vertcat(*[m.dot(t, t) for t in terms])])


def scatter_report(problem, offsets, tol, convention, n, seed, report, goals) -> tuple[dict, dict]:
    """Add every goal's sigma at the design (first order and Monte Carlo) to its report entry.

    A band of ``sigmas`` is inside its range (to FEAS_TOL scaled) when q +- k sigma_1st is; a
    sigma cap holds when sigma_1st² <= sigma_max² (1 + FEAS_TOL). Both decide ``met`` with the
    range; the Monte Carlo columns (mean +- k sigma of ``n`` normal samples, and for every range
    the share of the samples inside it, a failed sample outside) are the check and decide
    nothing. Returns the summary and the
    first-order sigma of every quantity.
    """
    from suspopt.studies.tolerance import (
        evaluate_offsets,
        first_order,
        linearise,
        monte_carlo_samples,
        monte_carlo_stats,
    )

    lin = linearise(problem, offsets, convention)
    fo = first_order(lin, tol)
    rows, stats = None, {}
    if n:
        rows = evaluate_offsets(*monte_carlo_samples(problem, offsets, tol, n, seed), convention)
        stats = monte_carlo_stats(rows)
        good = rows[rows["converged"].to_numpy(bool)]
    for t, e in zip(goals, report, strict=True):
        sigma = fo[t.name]["sigma"]
        mc = stats.get(t.name, {})
        mean, s_mc = mc.get("mean"), mc.get("sigma")
        e.update(sigma=sigma, mean_monte_carlo=mean, sigma_monte_carlo=s_mc)
        got = e["achieved"]
        if t.sigma_max is not None:
            ok = sigma**2 <= t.sigma_max**2 * (1 + FEAS_TOL)
            e.update(sigma_max=t.sigma_max, sigma_met=bool(ok),
                     sigma_met_monte_carlo=None if s_mc is None else bool(s_mc <= t.sigma_max))  # fmt: skip
            e["met"] = bool(e["met"] and ok)
        if t.sigmas is not None:
            band = None if got is None else [got - t.sigmas * sigma, got + t.sigmas * sigma]
            band_mc = None if s_mc is None else [mean - t.sigmas * s_mc, mean + t.sigmas * s_mc]
            e.update(sigmas=t.sigmas, band=band, band_inside=_inside(t, band, FEAS_TOL),
                     band_monte_carlo=band_mc, band_inside_monte_carlo=_inside(t, band_mc, 0.0))  # fmt: skip
            e["met"] = bool(e["met"] and e["band_inside"])
        if t.has_range and rows is not None and len(good):
            # the share of the samples inside the range (a failed sample is outside)
            v = good[t.name].to_numpy(dtype=float, na_value=np.nan)
            inside = np.isfinite(v)
            if t.low is not None:
                inside &= v >= t.low
            if t.high is not None:
                inside &= v <= t.high
            e["inside_share_monte_carlo"] = float(inside.sum() / len(rows))
    summary = {
        "tolerances": tol.source,
        "sigmas_mm": dict(tol.sigmas_mm),
        **({"sigmas_pct": dict(tol.sigmas_pct)} if tol.sigmas_pct else {}),
        "maximum_at_ay_max": lin.at_end,
        "linearisation_agrees_with_forward_model": lin.agree,
        "first_order": {k: v["sigma"] for k, v in fo.items()},
    }
    if rows is not None:
        failed = int((~rows["converged"].to_numpy(bool)).sum())
        summary["monte_carlo"] = {
            "samples": n, "seed": seed, "failed": failed,
            # the relative standard error of a sample sigma of normal data, 1 / sqrt(2 (n - 1))
            "sigma_relative_standard_error": 1.0 / math.sqrt(2 * (n - 1)),
            "mean": {k: v["mean"] for k, v in stats.items()},
            "sigma": {k: v["sigma"] for k, v in stats.items()},
        }  # fmt: skip
    return summary, {k: v["sigma"] for k, v in fo.items()}


def _inside(t: Target, band, tol_scaled: float):
    if band is None:
        return None
    below = 0.0 if t.low is None else (t.low - band[0]) / t.scale
    above = 0.0 if t.high is None else (band[1] - t.high) / t.scale
    return bool(max(below, above) <= tol_scaled)
