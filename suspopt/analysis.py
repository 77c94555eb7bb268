"""Which design factors drive the steering performance: the thesis' analysis, then more.

:func:`analyze` takes a sweep table (rows with ``converged`` false are left out and counted) and
returns an :class:`Analysis` of DataFrames:

As the thesis did (chapter 5): the Pearson matrix of design factors (SDFs) and performance
parameters (SPPs) with the determinants of both blocks; per SPP an OLS polynomial in the centred
SDFs up to degree 4, reduced by backward elimination (Table 5.3 with VIFs, R², adjusted R² and
the R² class of Table 5.2); the model on castor and castor trail alone (Figures 6.2, 6.3); models
split by castor level (Figure 5.5); scatter plots (Figures 5.4, 6.1, 6.4).

Beyond it: cross-validated R² beside every in-sample R²; exact local sensitivities of every SPP to
every hardpoint coordinate at the base design (AD through the rootfinders); first and total Sobol
indices of the SPPs to the sweep's offsets over its range; the regression repeated with an
extended factor set (steering arm, roll-centre height, camber gain, bump steer) and on a Latin
hypercube at +-20 mm; and the comparison with the thesis' Table 5.4 in both conventions.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from .geometry import STEERING_AXIS_FACTORS
from .hardpoints import ALL_OFFSETS
from .performance import PERFORMANCE
from .regression import backward_elimination, design_matrix, ols

log = logging.getLogger("suspopt")
EXTENDED = ("steering_arm_mm", "roll_centre_height_mm", "camber_gain_deg_per_mm", "bump_steer_deg_per_mm")
# Thesis Table 5.4, SDF block, order KPI, castor, KPO at ground (scrub), KPO at WC, castor trail,
# castor offset at WC
THESIS_TABLE_5_4 = pd.DataFrame(
    [
        [1.000, 0.013, -0.661, -0.367, 0.002, 0.021],
        [0.013, 1.000, -0.008, -0.005, 0.136, -0.005],
        [-0.661, -0.008, 1.000, 0.941, 0.008, 0.468],
        [-0.367, -0.005, 0.941, 1.000, 0.011, 0.590],
        [0.002, 0.136, 0.008, 0.011, 1.000, 0.013],
        [0.021, -0.005, 0.468, 0.590, 0.013, 1.000],
    ],
    index=(names := ["kpi_deg", "castor_deg", "scrub_radius_mm", "kingpin_offset_wc_mm", "castor_trail_mm",
                     "castor_offset_wc_mm"]),
    columns=names,
)  # fmt: skip


@dataclass
class Analysis:
    """Tables (DataFrames) and figures of an analysis; see the module docstring."""

    n_rows: int
    n_failed: int
    factors: list
    responses: list
    pearson: pd.DataFrame
    det_sdf: float
    det_spp: float
    models: pd.DataFrame  # one row per response: degree, terms, R², adj R², CV R², class
    model_tables: dict  # response -> Table 5.3 DataFrame
    castor_trail: pd.DataFrame  # per response: R², adj, CV R², and the coefficient table of A
    castor_trail_table: pd.DataFrame
    castor_levels: pd.DataFrame
    local: pd.DataFrame | None = None
    sobol: pd.DataFrame | None = None
    extended: pd.DataFrame | None = None
    thesis_comparison: dict = field(default_factory=dict)
    figures: dict = field(default_factory=dict)
    notes: list = field(default_factory=list)


def _castor_levels(castor: pd.Series, max_levels: int = 6) -> pd.Series:
    """Level labels: clusters separated by clear gaps (the thesis' three castor levels), else tertiles."""
    v = np.sort(castor.to_numpy())
    gaps = np.diff(v)
    if len(v) > 10 and gaps.max() > 0:
        big = np.nonzero(gaps > 20 * np.median(gaps[gaps > 0]))[0]
        if 1 <= len(big) < max_levels:
            edges = [-np.inf, *((v[i] + v[i + 1]) / 2 for i in big), np.inf]
            return pd.cut(castor, edges, labels=False)
    return pd.qcut(castor, 3, labels=False, duplicates="drop")


def _fit_polynomial(df, factors, response, degree):
    """The thesis' model: polynomial to ``degree`` (lowered until it is estimable), eliminated."""
    y = df[response].to_numpy(float)
    k = len(factors)
    while degree > 1 and math.comb(k + degree, degree) - 1 > len(df) // 2:  # monomial count
        degree -= 1
    x, _ = design_matrix(df, factors, degree)
    return degree, backward_elimination(x, y, response)


def _r2_pair(df, factors, response, degree):
    x, _ = design_matrix(df, factors, degree)
    if x.shape[1] >= len(df) - 2:
        return np.nan, np.nan
    fit = ols(x, df[response].to_numpy(float), response)
    return fit.r2, fit.cv_r2


def extended_factors(engine, problem, offsets: pd.DataFrame) -> pd.DataFrame:
    """Steering arm, roll-centre height, camber gain and bump steer of each configuration."""
    from . import maths as m
    from .axle import kinematic_gains_function
    from .geometry import DESIGN_FACTORS
    from .sweeps import hardpoint_rows

    hp = hardpoint_rows(problem, offsets)
    f = engine.design_factors(hp, "iso")
    gains_fn = kinematic_gains_function(engine.graph).map(len(hp), "thread", engine.threads)
    gains = m.to_numpy(gains_fn(hp.T, np.zeros((1, len(hp))))).T
    return pd.DataFrame(
        {
            "steering_arm_mm": f[:, DESIGN_FACTORS.index("steering_arm_mm")],
            "roll_centre_height_mm": f[:, DESIGN_FACTORS.index("roll_centre_height_mm")],
            "camber_gain_deg_per_mm": gains[:, 0],
            "bump_steer_deg_per_mm": gains[:, 1],
        },
        index=offsets.index,
    )


def analyze(
    df: pd.DataFrame,
    *,
    responses=None,
    factors=None,
    degree: int = 4,
    problem=None,
    sobol_samples: int = 256,
    lhs_samples: int = 512,
    seed: int = 0,
    beyond: bool = True,
) -> Analysis:
    """Analyse a sweep table (see the module docstring).

    Parameters
    ----------
    df : DataFrame
        A :func:`~suspopt.sweep` table: offsets, design factors, performance, ``converged``.
    responses, factors : list of str, optional
        SPPs to explain (default all seven) and SDFs to explain them with (default the six
        steering-axis factors of the thesis).
    problem : Problem, optional
        The sweep's problem, needed for the parts that run the model (local and global
        sensitivity, extended factors, the LHS population, the thesis comparison).
    sobol_samples, lhs_samples : int
        Base samples of the Sobol indices; size of the +-20 mm Latin hypercube (0 skips it).
    beyond : bool
        Also run the parts beyond the thesis that need the model.
    """
    responses = list(responses or PERFORMANCE)
    factors = list(factors or STEERING_AXIS_FACTORS)
    from .errors import ProblemError

    for name in [*responses, *factors]:
        if name not in df.columns:
            raise ProblemError(f"{name}: not a column of the sweep table")
    converged = df["converged"].astype(bool) if "converged" in df.columns else pd.Series(True, df.index)
    ok = df[converged].copy()
    for c in [*factors, *responses]:
        ok[c] = ok[c].astype(float)
    for c in ok.columns:
        if c in ALL_OFFSETS:  # an offset a row does not name is zero (tables of mixed designs)
            ok[c] = ok[c].fillna(0.0)
    n_failed = int((~converged).sum())
    if len(ok) < 10:
        raise ProblemError(f"the sweep has {len(ok)} converged rows; an analysis needs at least 10")

    pearson = ok[factors + responses].corr()
    det_sdf = float(np.linalg.det(pearson.loc[factors, factors].to_numpy()))
    det_spp = float(np.linalg.det(pearson.loc[responses, responses].to_numpy()))

    models, tables = [], {}
    for r in responses:
        used, fit = _fit_polynomial(ok, factors, r, degree)
        tables[r] = fit.table
        models.append({**fit.summary(), "degree": used, "removed": len(fit.removed)})
    models = pd.DataFrame(models).set_index("response")

    ct_rows, ct_table = [], None
    two = [f for f in ("castor_deg", "castor_trail_mm") if f in ok.columns]
    for r in responses:
        fit = ols(ok[two], ok[r].to_numpy(float), r)
        ct_rows.append(fit.summary())
        if ct_table is None:
            ct_table = fit.table
    levels = _castor_levels(ok["castor_deg"]) if "castor_deg" in ok.columns else None
    lvl_rows = []
    if levels is not None:
        for lv in sorted(levels.dropna().unique()):
            part = ok[levels == lv]
            if len(part) < len(factors) + 5:
                continue
            fit = ols(part[factors], part[responses[0]].to_numpy(float), responses[0])
            lvl_rows.append({
                "level": int(lv), "castor_min_deg": part["castor_deg"].min(),
                "castor_max_deg": part["castor_deg"].max(), "n": len(part), "r2": fit.r2,
                "adj_r2": fit.adj_r2, "cv_r2": fit.cv_r2, "max_vif": float(fit.table["vif"].max()),
            })  # fmt: skip
    result = Analysis(
        n_rows=len(df), n_failed=n_failed, factors=factors, responses=responses, pearson=pearson,
        det_sdf=det_sdf, det_spp=det_spp, models=models, model_tables=tables,
        castor_trail=pd.DataFrame(ct_rows).set_index("response"), castor_trail_table=ct_table,
        castor_levels=pd.DataFrame(lvl_rows),
    )  # fmt: skip
    result._data = ok  # for the figures
    result._levels = levels
    if beyond and problem is not None:
        _beyond(result, ok, problem, sobol_samples, lhs_samples, seed)
    elif beyond:
        result.notes.append("no problem given: sensitivities, Sobol indices and extended factors skipped")
    return result


def _beyond(result: Analysis, ok: pd.DataFrame, problem, sobol_samples, lhs_samples, seed):
    from .evaluate import engine_for, evaluate
    from .geometry import DESIGN_FACTORS
    from .performance import evaluate_batch
    from .sensitivity import global_indices, local_sensitivities
    from .sweeps import hardpoint_rows, sweep

    engine = engine_for(problem, compiled=True)
    base = evaluate(problem)
    if base.converged:
        result.local = local_sensitivities(engine, problem, None, base.performance["ay_at_max_mps2"])
    offset_cols = [c for c in ok.columns if c in ALL_OFFSETS]
    if offset_cols and sobol_samples > 0:
        ranges = [(float(ok[c].min()), float(ok[c].max())) for c in offset_cols]
        spread = [c for c, (lo, hi) in zip(offset_cols, ranges, strict=True) if hi > lo]
        ranges = [r for r in ranges if r[1] > r[0]]

        def model(offsets):  # failed configurations are NaN and are dropped by global_indices
            batch = evaluate_batch(engine, hardpoint_rows(problem, offsets))
            return pd.DataFrame(batch.performance, columns=list(PERFORMANCE))[result.responses]

        result.sobol = global_indices(model, spread, ranges, n=sobol_samples, seed=seed)
    # extended factor set, on the sweep's population and on an LHS at +-20 mm
    rows = []
    populations = [("sweep", ok)]
    if lhs_samples > 0 and offset_cols:
        lhs = sweep(problem, "lhs", factors=offset_cols, samples=lhs_samples, range_mm=20.0, seed=seed)
        lhs = lhs[lhs["converged"].astype(bool)].copy()
        for c in result.responses:
            lhs[c] = lhs[c].astype(float)
        populations.append(("lhs_20mm", lhs))
    for label, pop in populations:
        if not offset_cols:
            continue
        ext = extended_factors(engine, problem, pop[offset_cols])
        data = pd.concat([pop[result.factors + result.responses].astype(float), ext], axis=1)
        for deg in (1, 2):
            for r in result.responses:
                r2_b, cv_b = _r2_pair(data, result.factors, r, deg)
                r2_e, cv_e = _r2_pair(data, result.factors + list(EXTENDED), r, deg)
                rows.append({
                    "population": label, "n": len(data), "degree": deg, "response": r,
                    "r2_sdf": r2_b, "cv_r2_sdf": cv_b, "r2_extended": r2_e, "cv_r2_extended": cv_e,
                    "r2_gain": r2_e - r2_b,
                })  # fmt: skip
    result.extended = pd.DataFrame(rows)
    # the thesis comparison: the same rows in both conventions
    if offset_cols:
        hp = hardpoint_rows(problem, ok[offset_cols])
        six = list(THESIS_TABLE_5_4.index)
        conv = {}
        for c in ("thesis", "iso"):
            f = pd.DataFrame(engine.design_factors(hp, c), columns=list(DESIGN_FACTORS), index=ok.index)
            conv[c] = f
        trail = {c: conv[c]["castor_trail_mm"] for c in ("thesis", "iso")}
        result.thesis_comparison = {
            "published": THESIS_TABLE_5_4,
            "thesis": conv["thesis"][six].corr(),
            "iso": conv["iso"][six].corr(),
            "trail": pd.DataFrame(
                {f"castor_trail_{c}_mm": [trail[c].corr(ok[r]) for r in result.responses] for c in trail},
                index=result.responses,
            ),
            "trail_agreement": float(trail["thesis"].corr(trail["iso"])),
            "trail_mean_mm": (float(trail["thesis"].mean()), float(trail["iso"].mean())),
        }
