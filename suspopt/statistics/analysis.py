"""Which design factors drive the steering performance: the thesis' analysis, then more.

:func:`analyze` studies a sweep *table* and runs no model unless asked to. Rows with
``converged`` false are left out and counted; a design factor or performance parameter that does
not vary over the analysed rows has no correlation with anything, so it is left out and named.

From the table alone, as the thesis did (chapter 5): the Pearson matrix of design factors (SDFs)
and performance parameters (SPPs) with the determinants of both blocks; per SPP an OLS polynomial
in the centred SDFs up to degree 4, reduced by backward elimination (Table 5.3 with VIFs, R²,
adjusted R² and the R² class of Table 5.2); the model on castor and castor trail alone (Figures
6.2, 6.3); models split by castor level (Figure 5.5); scatter plots (Figures 5.4, 6.1, 6.4); and,
beyond it, a cross-validated R² beside every in-sample R².

With ``with_model=True`` and the sweep's problem it also runs the model: exact local sensitivities
of every SPP to every hardpoint coordinate at the base design (AD through the rootfinders); first
and total Sobol indices of the SPPs to the sweep's offsets over its range; the regression repeated
with an extended factor set (steering arm, roll-centre height, camber gain, bump steer) on the
sweep and on a Latin hypercube at +-20 mm; the design factors of the rows in both conventions and,
for the thesis' own design (thesis512), the comparison with its Table 5.4. Without it,
:attr:`Analysis.skipped` says what was left out and how to get it.
"""

from __future__ import annotations

import logging
import math
import re
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from suspopt import corners
from suspopt.core.geometry import STEERING_AXIS_FACTORS
from suspopt.corners.hardpoints import THESIS_FACTORS, offsets_of
from suspopt.errors import ProblemError, check_int
from suspopt.model.performance import PERFORMANCE
from suspopt.statistics.regression import backward_elimination, design_matrix, ols, vif

log = logging.getLogger("suspopt")
_ALL_OFFSETS = frozenset(o for spec in corners.every() for o in spec.offsets)  # every type's
# Factors beside the design factors: geometry every sweep table holds, and the kinematic gains
# at design, which only the model gives (extended_factors)
GEOMETRY_FACTORS = ("steering_arm_mm", "roll_centre_height_mm")
GAIN_FACTORS = ("camber_gain_deg_per_mm", "bump_steer_deg_per_mm")
EXTENDED = (*GEOMETRY_FACTORS, *GAIN_FACTORS)
CASTOR_TRAIL = ("castor_deg", "castor_trail_mm")
DEGREES = range(1, 5)  # the thesis fitted degree 4; above it the monomials outnumber any sweep's rows
MIN_ROWS = 10  # converged rows an analysis needs
# A column whose spread is below this fraction of its magnitude does not vary: a quantity no offset
# moves differs between rows by round-off only (about 1e-15 relative).
CONSTANT_SPREAD = 1e-9
# A correlation block is singular to working precision when its smallest eigenvalue is below this
# many machine epsilons of its largest (times its size): the determinant is then round-off.
SINGULAR_EPS = 4.0
PROPORTIONAL_R = 1 - 1e-9  # |r| above this: one column is a fixed linear function of the other
LHS_RANGE_MM = 20.0  # half-width of the random population of the extended-factor regression
SURFACE_POINTS = 40  # grid of the castor / castor-trail response surface, per axis
MODEL_PARTS = (
    "exact local sensitivities at the base design, Sobol indices over the sweep's range, the extended "
    f"factor set on the sweep and on a +-{LHS_RANGE_MM:g} mm Latin hypercube, and the design factors in "
    "both conventions (with the thesis' Table 5.4 for a thesis512 sweep)"
)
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
    """Tables (DataFrames) of an analysis and what its figures need; see the module docstring.

    ``factors`` and ``responses`` are the ones analysed; those asked for that do not vary over the
    analysed rows are in ``constant`` (name -> its value) instead.
    """

    n_rows: int
    n_failed: int
    factors: list
    responses: list
    pearson: pd.DataFrame
    det_sdf: float
    det_spp: float
    models: pd.DataFrame  # one row per response: degree, terms, R², adj R², CV R², class
    model_tables: dict  # response -> Table 5.3 DataFrame
    castor_trail: pd.DataFrame  # per response: R², adj, CV R² of the model on castor and trail
    castor_trail_table: pd.DataFrame | None  # its coefficient table for the first response
    castor_levels: pd.DataFrame  # one row per castor level with a model
    data: pd.DataFrame = field(default_factory=pd.DataFrame)  # the analysed (converged) rows
    constant: dict = field(default_factory=dict)  # factors / responses left out: name -> value
    singular: dict = field(default_factory=dict)  # "sdf", "spp" -> block singular to working precision
    proportional: list = field(default_factory=list)  # (a, b, r) pairs of the Pearson matrix with |r| ~ 1
    castor_trail_factors: list = field(default_factory=list)  # of castor, castor trail: those that vary
    castor_trail_prediction: pd.Series | None = None  # first response, per analysed row
    castor_trail_surface: dict | None = None  # grids "castor_deg", "castor_trail_mm", "value"
    castor_level_labels: pd.Series | None = None  # level of each analysed row (None: no split)
    castor_level_prediction: pd.Series | None = None  # first response from its level's model
    design: str | None = None  # "thesis512" when the table is the thesis' design, else None
    design_range_mm: float | None = None  # its half-range
    with_model: bool = False
    skipped: list = field(default_factory=list)  # sentences: parts not computed, and how to get them
    local: pd.DataFrame | None = None
    sobol: pd.DataFrame | None = None
    extended: pd.DataFrame | None = None
    thesis_comparison: dict = field(default_factory=dict)
    figures: dict = field(default_factory=dict)
    notes: list = field(default_factory=list)


def _castor_levels(castor: pd.Series, max_levels: int = 6) -> pd.Series:
    """Level labels: clusters separated by clear gaps (the thesis' three castor levels), else
    tertiles; where those collapse to one level, each of a few distinct values is a level."""
    v = np.sort(castor.to_numpy())
    gaps = np.diff(v)
    if len(v) > 10 and gaps.max() > 0:
        big = np.nonzero(gaps > 20 * np.median(gaps[gaps > 0]))[0]
        if 1 <= len(big) < max_levels:
            edges = [-np.inf, *((v[i] + v[i + 1]) / 2 for i in big), np.inf]
            return pd.cut(castor, edges, labels=False)
    levels = pd.qcut(castor, 3, labels=False, duplicates="drop")
    distinct = np.unique(v)
    if levels.nunique() < 2 and 2 <= len(distinct) <= max_levels:
        return pd.Series(np.searchsorted(distinct, castor.to_numpy()), index=castor.index)
    return levels


def is_constant(values) -> bool:
    """True when the values do not vary beyond round-off (see CONSTANT_SPREAD)."""
    v = np.asarray(values, dtype=float)
    spread = float(v.max() - v.min())
    return spread <= CONSTANT_SPREAD * float(np.abs(v).max())


def thesis_design_range(df: pd.DataFrame) -> float | None:
    """The half-range r [mm] when ``df`` is the thesis' design (thesis512), else None.

    The design: the eight thesis offsets, a ``phase`` column, 256 distinct rows of phase 1 with
    every offset at -r or 0 and 256 of phase 2 at 0 or +r.
    """
    offsets = [c for c in df.columns if c in _ALL_OFFSETS]
    if "phase" not in df.columns or sorted(offsets) != sorted(THESIS_FACTORS) or len(df) != 512:
        return None
    try:
        v = df[list(THESIS_FACTORS)].to_numpy(float)
        phase = df["phase"].to_numpy(float)
    except (TypeError, ValueError):
        return None
    r = float(np.abs(v).max()) if np.isfinite(v).all() else 0.0
    if r <= 0:
        return None
    for p, levels in ((1, (-r, 0.0)), (2, (0.0, r))):
        rows = v[phase == p]
        if len(rows) != 256 or not np.isin(rows, levels).all() or len(np.unique(rows, axis=0)) != 256:
            return None
    return r


def _row_name(df: pd.DataFrame, label) -> str:
    if "config_id" in df.columns:
        return f"config_id {df.at[label, 'config_id']}"
    return f"row {label}"


def _numbers(df: pd.DataFrame, name: str, rows: pd.Series, missing: float | None = None) -> pd.Series:
    """Column ``name`` of the selected rows as floats; a cell that is not a finite number raises
    naming the column and the row (``missing``: the value of an empty cell, if empty cells may be)."""
    raw = df.loc[rows, name]
    values = pd.to_numeric(raw, errors="coerce").astype(float)
    empty = raw.isna()
    if missing is not None:
        values = values.where(~empty, missing)
    bad = ~np.isfinite(values.to_numpy())
    if bad.any():
        label = raw.index[np.argmax(bad)]
        cell = raw[label]
        if pd.isna(cell):
            what = "is empty (NaN) in a converged row"
        elif isinstance(cell, int | float | np.number):
            what = f"{cell} is not a finite number"
        else:
            what = f"{cell!r} is not a number"
        raise ProblemError(f"column {name}, {_row_name(df, label)}: {what}")
    return values


def _converged(df: pd.DataFrame) -> pd.Series:
    """The ``converged`` column as booleans (true/false, 1/0 in a CSV); all true without one."""
    if "converged" not in df.columns:
        return pd.Series(True, index=df.index)
    col = df["converged"]
    if col.dtype == bool:
        return col
    text = col.astype(str).str.strip().str.lower()
    flags = text.map({"true": True, "false": False, "1": True, "0": False, "1.0": True, "0.0": False})
    if flags.isna().any():
        label = flags.index[np.argmax(flags.isna().to_numpy())]
        raise ProblemError(f"column converged, {_row_name(df, label)}: {col[label]!r} is not true or false")
    return flags.astype(bool)


def _check_arguments(degree, problem, with_model, sobol_samples, lhs_samples):
    whole = (int, np.integer)
    if isinstance(degree, bool) or not isinstance(degree, whole) or degree not in DEGREES:
        raise ProblemError(f"degree must be in {DEGREES.start}..{DEGREES.stop - 1}, got {degree!r}")
    check_int("sobol_samples", sobol_samples, 0)  # 0 skips that part
    check_int("lhs_samples", lhs_samples, 0)
    if with_model and problem is None:
        raise ProblemError("with_model=True runs the model and needs the sweep's problem (problem=...)")


def _singular(block: pd.DataFrame) -> bool:
    """The correlation block is singular to working precision (its determinant is round-off)."""
    if len(block) < 2:
        return False
    lam = np.linalg.eigvalsh(block.to_numpy())
    return bool(lam[0] <= SINGULAR_EPS * len(block) * np.finfo(float).eps * lam[-1])


def _proportional(pearson: pd.DataFrame) -> list:
    names = list(pearson.columns)
    return [
        (a, b, float(pearson.loc[a, b]))
        for i, a in enumerate(names)
        for b in names[i + 1 :]
        if abs(pearson.loc[a, b]) >= PROPORTIONAL_R
    ]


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
    from suspopt.core import maths as m
    from suspopt.core.geometry import DESIGN_FACTORS
    from suspopt.model.axle import kinematic_gains_function
    from suspopt.studies.sweep.chunks import hardpoint_rows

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
    with_model: bool = False,
    sobol_samples: int = 256,
    lhs_samples: int = 512,
    seed: int = 0,
) -> Analysis:
    """Analyse a sweep table (see the module docstring).

    Parameters
    ----------
    df : DataFrame
        A :func:`~suspopt.sweep` table: offsets, design factors, performance, ``converged``.
        Converged rows must hold a finite number in every factor and response column.
    responses, factors : list of str, optional
        SPPs to explain (default all seven) and SDFs to explain them with (default the six
        steering-axis factors of the thesis).
    degree : int
        Highest polynomial degree of the thesis' models, 1..4 (lowered where the rows are too few).
    problem : Problem, optional
        The sweep's problem; used only with ``with_model``.
    with_model : bool
        Also run the model on ``problem`` (local and global sensitivity, extended factors, the
        +-20 mm Latin hypercube, both conventions and the thesis comparison). Without it the
        analysis reads the table only and :attr:`Analysis.skipped` names what it left out.
    sobol_samples, lhs_samples : int
        Base samples of the Sobol indices; size of the Latin hypercube (0 skips either).
    """
    _check_arguments(degree, problem, with_model, sobol_samples, lhs_samples)
    responses = list(responses or PERFORMANCE)
    factors = list(factors or STEERING_AXIS_FACTORS)
    for name in [*responses, *factors]:
        if name not in df.columns:
            raise ProblemError(f"{name}: not a column of the sweep table")
    converged = _converged(df)
    n_failed = int((~converged).sum())
    if converged.sum() < MIN_ROWS:
        raise ProblemError(
            f"the sweep has {int(converged.sum())} converged rows; an analysis needs at least {MIN_ROWS}"
        )
    ok = df[converged].copy()
    for c in dict.fromkeys([*factors, *responses, *(c for c in CASTOR_TRAIL if c in df.columns)]):
        ok[c] = _numbers(df, c, converged)
    for c in ok.columns:
        if c in _ALL_OFFSETS:  # an offset a row does not name is zero (tables of mixed designs)
            ok[c] = _numbers(df, c, converged, missing=0.0)
    constant = {c: float(ok[c].iloc[0]) for c in dict.fromkeys([*factors, *responses]) if is_constant(ok[c])}
    for kind, asked in (("design factor", factors), ("performance parameter", responses)):
        if all(c in constant for c in asked):
            raise ProblemError(
                f"no {kind} asked for varies over the {len(ok)} analysed rows ({', '.join(asked)} "
                f"{'is' if len(asked) == 1 else 'are'} constant): there is nothing to correlate"
            )
    factors = [c for c in factors if c not in constant]
    responses = [c for c in responses if c not in constant]

    pearson = ok[factors + responses].corr()
    sdf, spp = pearson.loc[factors, factors], pearson.loc[responses, responses]
    result = Analysis(
        n_rows=len(df), n_failed=n_failed, factors=factors, responses=responses, pearson=pearson,
        det_sdf=float(np.linalg.det(sdf.to_numpy())), det_spp=float(np.linalg.det(spp.to_numpy())),
        models=pd.DataFrame(), model_tables={}, castor_trail=pd.DataFrame(), castor_trail_table=None,
        castor_levels=pd.DataFrame(), data=ok, constant=constant,
        singular={"sdf": _singular(sdf), "spp": _singular(spp)}, proportional=_proportional(pearson),
        design="thesis512" if (r := thesis_design_range(df)) else None, design_range_mm=r,
        with_model=with_model,
    )  # fmt: skip
    _thesis_models(result, degree)
    _castor_trail_model(result)
    _castor_level_models(result)
    if with_model:
        _run_model(result, problem, sobol_samples, lhs_samples, seed)
    else:
        result.skipped.append(
            f"Not computed, because they run the model: {MODEL_PARTS}. Ask for them with "
            "`suspopt analyze RESULTS_DIR --with-model` (library: `analyze(table, problem=problem, "
            "with_model=True)`)."
        )
    return result


def _thesis_models(a: Analysis, degree: int):
    """Per response the thesis' eliminated polynomial (Tables 5.2, 5.3)."""
    models = []
    for r in a.responses:
        used, fit = _fit_polynomial(a.data, a.factors, r, degree)
        a.model_tables[r] = fit.table
        models.append({**fit.summary(), "degree": used, "removed": len(fit.removed)})
    a.models = pd.DataFrame(models).set_index("response")


def _castor_trail_model(a: Analysis):
    """Every response on castor and castor trail alone (Figures 6.1-6.3), with what the figures draw."""
    ok = a.data
    two = [c for c in CASTOR_TRAIL if c in ok.columns and not is_constant(ok[c])]
    a.castor_trail_factors = two
    if not two:
        return
    rows = []
    for r in a.responses:
        fit = ols(ok[two], ok[r].to_numpy(float), r)
        rows.append(fit.summary())
        if a.castor_trail_table is None:
            a.castor_trail_table = fit.table
            a.castor_trail_prediction = pd.Series(fit.predict(ok), index=ok.index, name=r)
    a.castor_trail = pd.DataFrame(rows).set_index("response")
    if len(two) == 2:
        grids = np.meshgrid(*(np.linspace(ok[c].min(), ok[c].max(), SURFACE_POINTS) for c in two))
        est = a.castor_trail_table["estimate"]
        value = est["Intercept"] + est[two[0]] * grids[0] + est[two[1]] * grids[1]
        a.castor_trail_surface = {two[0]: grids[0], two[1]: grids[1], "value": value}


def _castor_level_models(a: Analysis):
    """The first response on all design factors, per castor level (Figure 5.5)."""
    ok, resp = a.data, a.responses[0]
    if "castor_deg" not in ok.columns or is_constant(ok["castor_deg"]):
        return
    levels = _castor_levels(ok["castor_deg"])
    if levels.nunique() < 2:
        return
    a.castor_level_labels = levels
    prediction = pd.Series(np.nan, index=ok.index, name=resp)
    rows = []
    for lv in sorted(levels.dropna().unique()):
        part = ok[levels == lv]
        if len(part) < len(a.factors) + 5:
            continue
        used = [f for f in a.factors if not is_constant(part[f])]
        if len(used) < len(a.factors):
            left = ", ".join(f for f in a.factors if f not in used)
            a.notes.append(
                f"castor level {int(lv)}: {left} do not vary within it and are left out of its model"
            )
        if not used:
            continue
        fit = ols(part[used], part[resp].to_numpy(float), resp)
        prediction[part.index] = fit.predict(part)
        rows.append({
            "level": int(lv), "castor_min_deg": part["castor_deg"].min(),
            "castor_max_deg": part["castor_deg"].max(), "n": len(part), "r2": fit.r2,
            "adj_r2": fit.adj_r2, "cv_r2": fit.cv_r2, "max_vif": float(fit.table["vif"].max()),
        })  # fmt: skip
    a.castor_levels = pd.DataFrame(rows)
    a.castor_level_prediction = prediction if rows else None


def _run_model(a: Analysis, problem, sobol_samples, lhs_samples, seed):
    """The parts that run the model on the sweep's problem (``with_model=True``)."""
    from suspopt.model.evaluate import engine_for, evaluate

    engine = engine_for(problem, compiled=True)
    base = evaluate(problem)
    offsets = [c for c in a.data.columns if c in _ALL_OFFSETS]
    if base.converged:
        from suspopt.studies.sensitivity import local_sensitivities

        a.local = local_sensitivities(engine, problem, None, base.performance["ay_at_max_mps2"])
    else:
        a.skipped.append(f"Local sensitivities: the base design itself did not converge ({base.error}).")
    if not offsets:
        a.skipped.append(
            "Sobol indices, extended factors and both conventions: the table has no offset columns "
            "(hN_dC_mm), so its rows cannot be rebuilt on the model."
        )
        return
    _sobol(a, engine, problem, offsets, sobol_samples, seed)
    _extended(a, engine, problem, offsets, lhs_samples, seed)
    _conventions(a, engine, problem, offsets)


def _sobol(a: Analysis, engine, problem, offsets, samples, seed):
    from suspopt.model.performance import evaluate_batch
    from suspopt.studies.sensitivity import global_indices
    from suspopt.studies.sweep.chunks import hardpoint_rows

    spread = [c for c in offsets if a.data[c].max() > a.data[c].min()]
    if samples == 0 or not spread:
        a.skipped.append("Sobol indices: " + ("sobol_samples = 0." if samples == 0 else "no offset varies."))
        return
    ranges = [(float(a.data[c].min()), float(a.data[c].max())) for c in spread]

    def model(rows):  # failed configurations are NaN and are dropped by global_indices
        batch = evaluate_batch(engine, hardpoint_rows(problem, rows))
        return pd.DataFrame(batch.performance, columns=list(PERFORMANCE))[a.responses]

    a.sobol = global_indices(model, spread, ranges, n=samples, seed=seed)


def _extended(a: Analysis, engine, problem, offsets, lhs_samples, seed):
    """The regression with the extended factor set, on the sweep and on a +-20 mm hypercube."""
    from suspopt.studies.sweep.run import sweep

    populations = [("sweep", a.data)]
    if lhs_samples > 0:
        lhs = sweep(problem, "lhs", factors=offsets, samples=lhs_samples, range_mm=LHS_RANGE_MM, seed=seed)
        lhs = lhs[lhs["converged"].astype(bool)].copy()
        for c in a.responses:
            lhs[c] = lhs[c].astype(float)
        populations.append((f"lhs_{LHS_RANGE_MM:g}mm", lhs))
    else:
        a.skipped.append("The Latin-hypercube population of the extended factors: lhs_samples = 0.")
    rows = []
    for label, pop in populations:
        ext = extended_factors(engine, problem, pop[offsets])
        data = pd.concat([pop[a.factors + a.responses].astype(float), ext], axis=1)
        extra = [c for c in EXTENDED if not is_constant(data[c])]
        for deg in (1, 2):
            for r in a.responses:
                r2_b, cv_b = _r2_pair(data, a.factors, r, deg)
                r2_e, cv_e = _r2_pair(data, a.factors + extra, r, deg)
                rows.append({
                    "population": label, "n": len(data), "degree": deg, "response": r,
                    "r2_sdf": r2_b, "cv_r2_sdf": cv_b, "r2_extended": r2_e, "cv_r2_extended": cv_e,
                    "r2_gain": r2_e - r2_b,
                })  # fmt: skip
    a.extended = pd.DataFrame(rows)


def _conventions(a: Analysis, engine, problem, offsets):
    """The rows' design factors in both conventions; for thesis512 beside the published Table 5.4."""
    from suspopt.core.geometry import DESIGN_FACTORS
    from suspopt.studies.sweep.chunks import hardpoint_rows

    ok = a.data
    hp = hardpoint_rows(problem, ok[offsets])
    six = list(THESIS_TABLE_5_4.index)
    conv = {
        c: pd.DataFrame(engine.design_factors(hp, c), columns=list(DESIGN_FACTORS), index=ok.index)
        for c in ("thesis", "iso")
    }
    kept = [f for f in six if not (is_constant(conv["thesis"][f]) or is_constant(conv["iso"][f]))]
    trail = {c: conv[c]["castor_trail_mm"] for c in ("thesis", "iso")}
    tc = {"thesis": conv["thesis"][kept].corr(), "iso": conv["iso"][kept].corr()}
    if a.design == "thesis512":
        tc["published"] = THESIS_TABLE_5_4
    if "castor_trail_mm" in kept:
        tc["trail"] = pd.DataFrame(
            {f"castor_trail_{c}_mm": [trail[c].corr(ok[r]) for r in a.responses] for c in trail},
            index=a.responses,
        )
        tc["trail_agreement"] = float(trail["thesis"].corr(trail["iso"]))
    tc["trail_mean_mm"] = (float(trail["thesis"].mean()), float(trail["iso"].mean()))
    a.thesis_comparison = tc


# ----------------------------------------------------------------------------------------------
# Across suspension types: the thesis' hypothesis tested


# Degree 1 and 2 only: a model fitted on one type is evaluated outside that type's cloud of
# factors, where every extra power grows fast. Degree 4 on 8 factors has C(12, 4) - 1 = 494 terms,
# about one per row of a 512-row sweep: it reproduces one type's rows and predicts nothing beyond them.
CROSS_DEGREES = (1, 2)
# A relation "holds" across types when the out-of-type R² reaches the lower bound of the thesis'
# "good" class (Table 5.2) in both directions.
TRANSFER_R2 = 0.5
TYPE_COLUMN = "suspension_type"
# Above this VIF within a type the design factors are near-exact functions of one another there
# (castor trail and scrub follow from castor, KPI, the two wheel-centre offsets and the wheel
# radius): the fit's weights along those near-identities are not physics and need not transfer.
COLLINEAR_VIF = 1e3


@dataclass
class CrossType:
    """The pooled study and the out-of-type test of several sweeps (:func:`cross_type`).

    ``transfer`` (cross_type.csv) has one row per fitted type, predicted type, factor set, degree
    and response; ``pooled`` one per factor set, degree and response; ``verdicts`` one per factor
    set, degree and response, with ``verdict`` one of :data:`VERDICTS`.
    """

    labels: list
    n_rows: dict  # label -> rows of its table
    n_failed: dict  # label -> rows left out (converged false)
    responses: list
    factors: list  # the design factors used
    extra: list  # the extra factors of the "extended" set
    degrees: tuple
    data: pd.DataFrame  # the analysed rows of every type, with TYPE_COLUMN and the extra factors
    ranges: pd.DataFrame  # per factor: min and max of each type
    pooled: pd.DataFrame
    transfer: pd.DataFrame
    verdicts: pd.DataFrame
    indicators: dict  # label -> its indicator column in the pooled models (the first label has none)
    left_out: dict = field(default_factory=dict)  # name -> why it is not in the models
    max_vif: dict = field(default_factory=dict)  # label -> largest VIF of the design factors in that type
    # (fitted on, predicts, factor set, degree) -> the first response predicted on the other type's rows
    predictions: dict = field(default_factory=dict)
    differences: pd.DataFrame | None = None  # problem settings that differ between the types
    with_model: bool = False
    skipped: list = field(default_factory=list)
    notes: list = field(default_factory=list)


VERDICTS = {
    "holds": "the out-of-type R² reaches {limit} both ways",
    "holds up to a level shift": "it reaches {limit} both ways only once each type keeps its own mean",
    "holds one way": "the out-of-type R² reaches {limit} in one direction only",
    "does not hold": "the out-of-type R² stays below {limit} both ways, even with each type's own mean",
}


def _indicator(label: str) -> str:
    return "type_" + re.sub(r"\W+", "_", str(label)).strip("_").lower()


def suspension_of_table(df: pd.DataFrame) -> str | None:
    """The suspension type whose offsets the table's columns are, or None when it has none."""
    kinds = [spec.name for spec in corners.every() if any(c in df.columns for c in spec.offsets)]
    return kinds[0] if len(kinds) == 1 else None


def _fit_predict(train: pd.DataFrame, test: pd.DataFrame, factors, responses, degree):
    """OLS of each response on the monomials of ``factors`` fitted on ``train``: arrays of R² and CV
    R² (one per response) and the predictions on ``test`` (rows x responses), the test rows' terms
    centred as the training rows' were; NaN when not estimable."""
    from suspopt.statistics.regression import cv_r2_columns

    x, centres = design_matrix(train, factors, degree)
    k = len(responses)
    if x.shape[1] > len(train) // 2:  # as _fit_polynomial: at least two rows per term
        return np.full(k, np.nan), np.full(k, np.nan), np.full((len(test), k), np.nan)
    y = train[list(responses)].to_numpy(float)
    a = np.column_stack([np.ones(len(x)), x.to_numpy(float)])
    beta, *_ = np.linalg.lstsq(a, y, rcond=None)
    r2 = 1 - ((y - a @ beta) ** 2).sum(axis=0) / ((y - y.mean(axis=0)) ** 2).sum(axis=0)
    xt, _ = design_matrix(test, factors, degree, centres)
    return r2, cv_r2_columns(x.to_numpy(float), y), beta[0] + xt.to_numpy(float) @ beta[1:]


def out_of_type_r2(observed, predicted) -> float:
    """1 - SS_res / SS_tot over the predicted type's rows, SS_tot about that type's own mean.

    Negative when the model predicts those rows worse than their own mean does.
    """
    y, p = np.asarray(observed, float), np.asarray(predicted, float)
    return 1 - float(((y - p) ** 2).sum()) / float(((y - y.mean()) ** 2).sum())


def _pooled(data, labels, indicators, factor_sets, degrees, responses):
    """Per factor set, degree and response: the pooled model without the type, with an indicator per
    type (its own intercept) and with every term's coefficient free per type, and the F test of
    the last against the second (do the slopes differ between types?)."""
    from scipy import stats

    from suspopt.statistics.regression import cv_r2_columns

    d = data[[indicators[lb] for lb in labels[1:]]].to_numpy(float)
    y = data[list(responses)].to_numpy(float)
    sst = ((y - y.mean(axis=0)) ** 2).sum(axis=0)
    n, nd = len(y), d.shape[1]
    rows = []
    for fs_name, fs in factor_sets.items():
        for deg in degrees:
            x, _ = design_matrix(data, fs, deg)
            xa = x.to_numpy(float)
            inter = np.column_stack([xa * d[:, [k]] for k in range(nd)])
            models = {"pooled": xa, "type": np.hstack([xa, d]), "separate": np.hstack([xa, d, inter])}
            fit = {}
            for name, cols in models.items():
                if cols.shape[1] + 1 > n // 2:  # at least two rows per term
                    continue
                a = np.column_stack([np.ones(n), cols])
                beta, *_ = np.linalg.lstsq(a, y, rcond=None)
                fit[name] = (a, beta, ((y - a @ beta) ** 2).sum(axis=0), int(np.linalg.matrix_rank(a)))
            typed = "type" in fit
            cv = cv_r2_columns(models["type"], y) if typed else np.full(len(responses), np.nan)
            if typed:
                a, beta, rss, rank = fit["type"]
                unscaled = np.diag(np.linalg.pinv(a.T @ a))[-nd:]  # (A'A)^-1 at the indicators
            for i, r in enumerate(responses):
                row = {"factor_set": fs_name, "degree": deg, "response": r, "n": n, "terms": x.shape[1]}
                for name in models:
                    row[f"r2_{name}"] = 1 - fit[name][2][i] / sst[i] if name in fit else np.nan
                row["cv_r2_type"] = cv[i]
                for k, lb in enumerate(labels[1:]):
                    ind = indicators[lb]
                    row[f"{ind}_effect"] = float(beta[-nd + k, i]) if typed else np.nan
                    row[f"{ind}_std_error"] = (
                        float(np.sqrt(rss[i] / (n - rank) * unscaled[k])) if typed else np.nan
                    )
                row["f_slopes"] = row["p_slopes"] = np.nan
                if typed and "separate" in fit:
                    rss1, rank1 = fit["type"][2][i], fit["type"][3]
                    rss2, rank2 = fit["separate"][2][i], fit["separate"][3]
                    q, dof = rank2 - rank1, n - rank2
                    if q > 0 and rss2 > 0:
                        row["f_slopes"] = ((rss1 - rss2) / q) / (rss2 / dof)
                        row["p_slopes"] = float(stats.f.sf(row["f_slopes"], q, dof))
                rows.append(row)
    return pd.DataFrame(rows)


def _transfer(data, labels, factor_sets, degrees, responses, predictions):
    """Every ordered pair of types: the model fitted on the first, evaluated on the second; the
    predictions of the first response go into ``predictions``."""
    part = {lb: data[data[TYPE_COLUMN] == lb] for lb in labels}
    own = {}  # (label, set, degree, response) -> (R², CV R²) of the model fitted on that type
    rows = []
    for fs_name, fs in factor_sets.items():
        for deg in degrees:
            for src in labels:
                for dst in labels:
                    if src == dst:
                        continue
                    a, b = part[src], part[dst]
                    inside = np.all([(b[f] >= a[f].min()) & (b[f] <= a[f].max()) for f in fs], axis=0).mean()
                    r2s, cvs, preds = _fit_predict(a, b, fs, responses, deg)
                    for i, r in enumerate(responses):
                        r2, cv, pred = r2s[i], cvs[i], preds[:, i]
                        own[(src, fs_name, deg, r)] = (r2, cv)
                        if r == responses[0]:
                            predictions[(src, dst, fs_name, deg)] = pd.Series(pred, index=b.index, name=r)
                        y = b[r].to_numpy(float)
                        resid = y - pred
                        shifted = 1 - float(((resid - resid.mean()) ** 2).sum()) / float(
                            ((y - y.mean()) ** 2).sum()
                        )
                        rows.append({
                            "fitted_on": src, "predicts": dst, "factor_set": fs_name, "degree": deg,
                            "response": r, "n_fit": len(a), "n_predict": len(b),
                            "terms": len(design_matrix(a.head(1), fs, deg)[0].columns),
                            "r2_in": r2, "cv_r2_in": cv, "r2_out": out_of_type_r2(y, pred),
                            "r2_out_shifted": shifted, "bias": float(np.mean(pred - y)),
                            "inside_range": float(inside),
                        })  # fmt: skip
    t = pd.DataFrame(rows)
    t["cv_r2_own"] = [
        own[(row.predicts, row.factor_set, row.degree, row.response)][1] for row in t.itertuples()
    ]
    return t


def _verdicts(t: pd.DataFrame) -> pd.DataFrame:
    rows = []
    for (fs, deg, r), g in t.groupby(["factor_set", "degree", "response"], sort=False):
        both = bool((g["r2_out"] >= TRANSFER_R2).all())
        some = bool((g["r2_out"] >= TRANSFER_R2).any())
        shifted = bool((g["r2_out_shifted"] >= TRANSFER_R2).all())
        verdict = (
            "holds" if both else "holds one way" if some else "holds up to a level shift" if shifted
            else "does not hold"
        )  # fmt: skip
        rows.append({"factor_set": fs, "degree": deg, "response": r, "r2_out_min": g["r2_out"].min(),
                     "r2_out_max": g["r2_out"].max(), "verdict": verdict})  # fmt: skip
    return pd.DataFrame(rows)


def cross_type(
    tables: dict,
    *,
    responses=None,
    factors=None,
    degrees=CROSS_DEGREES,
    problems: dict | None = None,
    with_model: bool = False,
) -> CrossType:
    """The pooled study of several sweeps with the suspension type as a factor, and the test of the
    thesis' hypothesis: each SPP's regression on the design factors fitted on one type, predicting
    another (out-of-type R²), without and with the extra factors.

    Parameters
    ----------
    tables : dict
        label -> sweep table (at least two); a label names the population (its suspension type).
    responses, factors : list of str, optional
        SPPs to explain (default all seven) and the design factors (default the six steering-axis
        factors). The "extended" set adds steering arm and roll-centre height (columns of every
        sweep table) and, with ``with_model``, camber gain and bump steer.
    degrees : tuple of int
        Polynomial degrees of the models, of 1 and 2 (see :data:`CROSS_DEGREES`).
    problems : dict, optional
        label -> the sweep's problem: the settings that differ between them are listed
        (:attr:`CrossType.differences`), and ``with_model`` runs the model on them.
    with_model : bool
        Compute camber gain and bump steer of every row on its problem (:func:`extended_factors`).
        Without it the analysis reads the tables only and :attr:`CrossType.skipped` says so.
    """
    labels = list(tables)
    if len(labels) < 2:
        raise ProblemError(f"a cross-type study needs at least two sweep tables, got {len(labels)}")
    degrees = tuple(degrees)
    if not degrees or any(isinstance(d, bool) or d not in CROSS_DEGREES for d in degrees):
        raise ProblemError(
            f"degrees must be of {', '.join(map(str, CROSS_DEGREES))}, got {degrees!r}: a higher degree "
            "fitted on one type fits that type's rows and extrapolates wildly to the other's"
        )
    indicators = {lb: _indicator(lb) for lb in labels}
    if len(set(indicators.values())) < len(labels) or any(i == "type_" for i in indicators.values()):
        raise ProblemError(f"the labels {labels!r} must be distinct names")
    if with_model and (problems is None or any(lb not in problems for lb in labels)):
        raise ProblemError(
            "with_model=True runs the model and needs every sweep's problem (problems={label: ...})"
        )
    responses = list(responses or PERFORMANCE)
    factors = list(factors or STEERING_AXIS_FACTORS)
    extra = [*GEOMETRY_FACTORS, *(GAIN_FACTORS if with_model else ())]
    left_out = {
        f: f"not a column of the {lb} table"
        for f in reversed(GEOMETRY_FACTORS)
        for lb in reversed(labels)
        if f not in tables[lb].columns
    }
    extra = [f for f in extra if f not in left_out]
    skipped = [] if with_model else [
        "Camber gain and bump steer are not among the extra factors: they run the model. Ask for them with "
        "`suspopt analyze DIR_A DIR_B --out D --with-model` (library: `cross_type(tables, problems=..., "
        "with_model=True)`)."
    ]  # fmt: skip
    parts, n_rows, n_failed = [], {}, {}
    for lb in labels:
        df = tables[lb]
        need = [*responses, *factors, *(c for c in GEOMETRY_FACTORS if c in extra)]
        for name in dict.fromkeys(need):
            if name not in df.columns:
                raise ProblemError(f"{lb}: {name}: not a column of the sweep table")
        try:
            converged = _converged(df)
            if converged.sum() < MIN_ROWS:
                raise ProblemError(
                    f"the sweep has {int(converged.sum())} converged rows; an analysis needs at least "
                    f"{MIN_ROWS}"
                )
            ok = pd.DataFrame({c: _numbers(df, c, converged) for c in dict.fromkeys(need)})
        except ProblemError as exc:
            raise ProblemError(f"{lb}: {exc}") from None
        if with_model:
            ok = pd.concat([ok, _gains(df[converged], problems[lb], lb)], axis=1)
        ok.insert(0, TYPE_COLUMN, lb)
        n_rows[lb], n_failed[lb] = len(df), int((~converged).sum())
        parts.append(ok)
    data = pd.concat(parts, ignore_index=True)
    for name in dict.fromkeys([*factors, *extra, *responses]):
        flat = [lb for lb in labels if is_constant(data.loc[data[TYPE_COLUMN] == lb, name])]
        if flat:
            left_out[name] = f"does not vary over the {' and the '.join(map(str, flat))} rows"
    factors = [f for f in factors if f not in left_out]
    extra = [f for f in extra if f not in left_out]
    responses = [r for r in responses if r not in left_out]
    if not factors or not responses:
        what = "design factor" if not factors else "performance parameter"
        raise ProblemError(f"no {what} varies within every type, so no relation can be fitted on one type")
    for lb in labels[1:]:
        data[indicators[lb]] = (data[TYPE_COLUMN] == lb).astype(float)
    geometry = [f for f in GEOMETRY_FACTORS if f in extra]
    gains = [f for f in GAIN_FACTORS if f in extra]
    factor_sets = {"design": factors}
    if geometry:
        factor_sets["design+geometry"] = factors + geometry
    if gains:
        factor_sets["design+geometry+gains"] = factors + geometry + gains
    ranges = pd.DataFrame({
        f"{stat}_{lb}": data[data[TYPE_COLUMN] == lb][factors + extra].agg(stat)
        for lb in labels for stat in ("min", "max")
    })  # fmt: skip
    predictions = {}
    transfer = _transfer(data, labels, factor_sets, degrees, responses, predictions)
    verdicts = _verdicts(transfer)
    keys = ["factor_set", "degree", "response"]
    transfer = transfer.merge(verdicts[[*keys, "verdict"]], on=keys, how="left")
    return CrossType(
        labels=labels, n_rows=n_rows, n_failed=n_failed, responses=responses, factors=factors, extra=extra,
        degrees=degrees, data=data, ranges=ranges,
        pooled=_pooled(data, labels, indicators, factor_sets, degrees, responses), transfer=transfer,
        verdicts=verdicts, indicators={lb: indicators[lb] for lb in labels[1:]},
        left_out=left_out, with_model=with_model, skipped=skipped,
        max_vif={lb: float(vif(data.loc[data[TYPE_COLUMN] == lb, factors]).max()) for lb in labels},
        differences=_differences(problems, labels) if problems else None, predictions=predictions,
    )  # fmt: skip


def _gains(rows: pd.DataFrame, problem, label) -> pd.DataFrame:
    """Camber gain and bump steer of the rows, rebuilt from their offsets on the sweep's problem."""
    from suspopt.model.evaluate import engine_for

    own = offsets_of(problem.suspension)
    foreign = [c for c in rows.columns if c in _ALL_OFFSETS and c not in own]
    if foreign:
        raise ProblemError(
            f"{label}: the table's offset {foreign[0]} is not an offset of its problem's "
            f"{problem.suspension.replace('_', ' ')} corner"
        )
    offsets = [c for c in rows.columns if c in own]
    if not offsets:
        raise ProblemError(
            f"{label}: the table has no offset columns, so its rows cannot be rebuilt on the model"
        )
    values = pd.DataFrame(
        {c: _numbers(rows, c, pd.Series(True, index=rows.index), missing=0.0) for c in offsets}
    )
    ext = extended_factors(engine_for(problem, compiled=True), problem, values)
    return ext[list(GAIN_FACTORS)]


def _differences(problems: dict, labels) -> pd.DataFrame | None:
    """Vehicle, load-case, window and tyre settings that differ between the types' problems: the
    type indicator of the pooled models stands for all of them, not for the linkage alone."""
    import dataclasses

    if any(lb not in problems for lb in labels):
        return None
    settings, tyres = {}, []
    for lb in labels:
        p = problems[lb]
        row = {"suspension.type": p.suspension}
        for part in ("vehicle", "load_case", "performance"):
            for key, value in dataclasses.asdict(getattr(p, part)).items():
                row[f"{part}.{key}"] = str(list(value)) if isinstance(value, tuple) else value
        tyre = (p.lateral, p.aligning, p.tyre_file, p.inflation_pressure_pa, p.tyre_inclination)
        if tyre not in tyres:
            tyres.append(tyre)
        kind = "Pacejka '87" if p.tyre_file is None else "MF 6.1"
        row["tyre"] = f"{kind}, parameter set {tyres.index(tyre) + 1}"
        settings[lb] = row
    table = pd.DataFrame(settings)
    return table[table.astype(str).nunique(axis=1) > 1]
