"""Across suspension types: the thesis' hypothesis tested on several sweeps.

:func:`cross_type` pools the sweeps with the suspension type as a factor, fits each performance
parameter's regression on one type and predicts another with it (the out-of-type R²), with and
without the factors beside the design factors, and sums each relation up in a verdict.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from suspopt import corners
from suspopt.core.geometry import STEERING_AXIS_FACTORS
from suspopt.core.units import DEFAULT_RATE_FORM
from suspopt.corners.hardpoints import offsets_of
from suspopt.errors import ProblemError
from suspopt.statistics.regression import cv_r2_columns, design_matrix, too_many_terms, vif
from suspopt.statistics.table import (
    ALL_OFFSETS,
    GAIN_FACTORS,
    GEOMETRY_FACTORS,
    check_apart,
    chosen_names,
    converged_rows,
    default_responses,
    is_constant,
    numeric_column,
)
from suspopt.statistics.with_model import extended_factors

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
    x, centres = design_matrix(train, factors, degree)
    k = len(responses)
    if too_many_terms(x.shape[1], len(train)):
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
                if too_many_terms(cols.shape[1] + 1, n):  # the intercept counted as a term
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


def _refuse_twins(tables: dict) -> None:
    """Two populations that are the same rows (one sweep given twice) compare nothing with
    anything: their verdict would say the relation carries over perfectly. Refused."""
    labels = list(tables)
    for i, a in enumerate(labels):
        for b in labels[i + 1 :]:
            ta, tb = tables[a], tables[b]
            shared = [c for c in ta.columns if c in tb.columns and c != "config_id"]
            if len(ta) == len(tb) and shared and ta[shared].reset_index(drop=True).equals(
                tb[shared].reset_index(drop=True)
            ):
                raise ProblemError(
                    f"the populations {a!r} and {b!r} are the same sweep (every row equal): a "
                    "cross-type study needs sweeps of different corners or problems"
                )


def cross_type(
    tables: dict,
    *,
    responses=None,
    factors=None,
    degrees=CROSS_DEGREES,
    problems: dict | None = None,
    with_model: bool = False,
    rates: str = DEFAULT_RATE_FORM,
) -> CrossType:
    """The pooled study of several sweeps with the suspension type as a factor, and the test of the
    thesis' hypothesis: each SPP's regression on the design factors fitted on one type, predicting
    another (out-of-type R²), without and with the extra factors.

    Parameters
    ----------
    tables : dict
        label -> sweep table (at least two); a label names the population (its suspension type).
    responses, factors : list of str, optional
        SPPs to explain (default every one, each rate in the form ``rates``, "per_deg" or
        "per_mps2") and the design factors (default the six steering-axis factors). The
        "extended" set adds steering arm and roll-centre height (columns of every sweep table)
        and, with ``with_model``, camber gain and bump steer.
    rates : {"per_deg", "per_mps2"}
        The form of the rates studied when ``responses`` is not given.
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
    responses = chosen_names(responses, default_responses(rates), "responses")
    factors = chosen_names(factors, STEERING_AXIS_FACTORS, "factors")
    check_apart(responses, factors)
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
            converged = converged_rows(df)
            ok = pd.DataFrame({c: numeric_column(df, c, converged) for c in dict.fromkeys(need)})
        except ProblemError as exc:
            raise ProblemError(f"{lb}: {exc}") from None
        if with_model:
            ok = pd.concat([ok, _gains(df[converged], problems[lb], lb)], axis=1)
        ok.insert(0, TYPE_COLUMN, lb)
        n_rows[lb], n_failed[lb] = len(df), int((~converged).sum())
        parts.append(ok)
    _refuse_twins(tables)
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
    foreign = [c for c in rows.columns if c in ALL_OFFSETS and c not in own]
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
        {c: numeric_column(rows, c, pd.Series(True, index=rows.index), missing=0.0) for c in offsets}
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
        if p.tyre not in tyres:
            tyres.append(p.tyre)
        row["tyre"] = f"{p.tyre.label}, parameter set {tyres.index(p.tyre) + 1}"
        settings[lb] = row
    table = pd.DataFrame(settings)
    return table[table.astype(str).nunique(axis=1) > 1]
