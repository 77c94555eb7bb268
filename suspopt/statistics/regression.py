"""Polynomial regression with backward elimination, as the thesis' chapter 5 did it.

- Terms: every monomial of the centred factors up to a degree (thesis: 4), e.g.
  ``(castor_deg-3.25)*(castor_trail_mm-16.51)^2``.
- Fit: ordinary least squares (statsmodels), with estimate, standard error, t, p and the variance
  inflation factor of each term.
- Backward elimination: repeatedly take the term of largest p-value above 0.05 and remove it,
  unless removing it lowers the adjusted R² (then it stays, as the thesis kept two such terms).
- Predictive R²: K-fold cross-validation (scikit-learn) of the final terms, beside the in-sample R².
- R² classes (thesis Table 5.2): < 0.3 very bad, 0.3-0.4 bad, 0.4-0.5 regular, 0.5-0.85 good,
  > 0.85 suspicious.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
import pandas as pd

P_LIMIT = 0.05
# Above this VIF, 1 - R_j² is below 1e-12: the term is a linear combination of the others to within
# round-off, and the computed value (which may even come out below 1 or negative) is noise.
VIF_LIMIT = 1e12


def r2_class(r2: float) -> str:
    if not np.isfinite(r2):
        return "n/a"
    if r2 < 0.3:
        return "very bad"
    if r2 < 0.4:
        return "bad"
    if r2 < 0.5:
        return "regular"
    if r2 <= 0.85:
        return "good"
    return "suspicious"


def too_many_terms(terms: int, rows: int) -> bool:
    """More terms than half the rows: a model here is fitted on at least two rows per term."""
    return terms > rows // 2


def term_name(combo, centres) -> str:
    parts = []
    for name, power in sorted({c: combo.count(c) for c in combo}.items(), key=lambda kv: combo.index(kv[0])):
        base = f"({name}{-centres[name]:+.4g})"
        parts.append(base if power == 1 else f"{base}^{power}")
    return "*".join(parts)


def design_matrix(
    df: pd.DataFrame, factors, degree: int, centres: dict | None = None
) -> tuple[pd.DataFrame, dict]:
    """Monomials of the centred factors up to ``degree``; returns (matrix, centres).

    The centres are the factors' means over ``df`` unless given: a model fitted on one population
    is evaluated on another with the centres it was fitted with (the term names carry them).
    """
    if centres is None:
        centres = {f: float(df[f].mean()) for f in factors}
    centred = {f: df[f].to_numpy(float) - centres[f] for f in factors}
    cols = {}
    for d in range(1, degree + 1):
        for combo in itertools.combinations_with_replacement(factors, d):
            name = combo[0] if d == 1 else term_name(list(combo), centres)
            cols[name] = (
                np.prod([centred[c] for c in combo], axis=0) if d > 1 else df[combo[0]].to_numpy(float)
            )
    return pd.DataFrame(cols, index=df.index), centres


def vif(x: pd.DataFrame) -> pd.Series:
    """Variance inflation factor of each column, 1 / (1 - R_j²), as the diagonal of the inverse
    correlation matrix of the columns (the two are the same quantity).

    A VIF is at least 1. A column that is a linear combination of the others (or constant) to
    within round-off has an infinite one: values above :data:`VIF_LIMIT`, below 1 or not finite,
    which a near-singular inverse produces, are reported as ``inf``.
    """
    if x.shape[1] == 1:
        return pd.Series([1.0 if np.ptp(x.to_numpy(float)) > 0 else np.inf], index=x.columns)
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = np.corrcoef(x.to_numpy(float), rowvar=False)
    try:
        values = np.diag(np.linalg.inv(corr))
    except np.linalg.LinAlgError:
        return pd.Series(np.inf, index=x.columns)
    meaningful = np.isfinite(values) & (values >= 1 - 1e-9) & (values <= VIF_LIMIT)
    return pd.Series(np.where(meaningful, values, np.inf), index=x.columns)


def independent_columns(x: pd.DataFrame, tol: float = 1e-9) -> tuple[list, list]:
    """Columns in order, each kept only if not a linear combination of those kept before it
    (with the intercept), by Gram-Schmidt. Returns (kept, aliased)."""
    n = len(x)
    basis = np.empty((n, x.shape[1] + 1))
    basis[:, 0] = 1 / np.sqrt(n)
    used = 1
    kept, aliased = [], []
    for c in x.columns:
        v = x[c].to_numpy(float)
        q = basis[:, :used]
        r = v - q @ (q.T @ v)
        r -= q @ (q.T @ r)  # second pass for accuracy
        if np.linalg.norm(r) > tol * np.linalg.norm(v - v.mean()) > 0:
            basis[:, used] = r / np.linalg.norm(r)
            used += 1
            kept.append(c)
        else:
            aliased.append(c)
    return kept, aliased


def cv_r2(x: pd.DataFrame, y: np.ndarray, folds: int = 5, seed: int = 0) -> float:
    """Predictive R² of OLS on these columns by K-fold cross-validation."""
    from sklearn.linear_model import LinearRegression
    from sklearn.metrics import r2_score
    from sklearn.model_selection import KFold, cross_val_predict

    if len(y) < 2 * folds:
        return float("nan")
    pred = cross_val_predict(
        LinearRegression(), x.to_numpy(), y, cv=KFold(folds, shuffle=True, random_state=seed)
    )
    return float(r2_score(y, pred))


@dataclass
class Fit:
    """A fitted OLS model: the coefficient table and its summary numbers."""

    response: str
    table: pd.DataFrame  # index: term; columns: estimate, std_error, t, p, vif
    r2: float
    adj_r2: float
    cv_r2: float
    n: int
    removed: list

    @property
    def r2_class(self) -> str:
        return r2_class(self.r2)

    def predict(self, data: pd.DataFrame) -> np.ndarray:
        """The fitted model at the rows of ``data`` (which holds a column per term)."""
        est = self.table["estimate"]
        terms = [t for t in self.table.index if t != "Intercept"]
        return est["Intercept"] + data[terms].to_numpy(float) @ est[terms].to_numpy()

    def summary(self) -> dict:
        return {
            "response": self.response, "n": self.n, "terms": len(self.table) - 1, "r2": self.r2,
            "adj_r2": self.adj_r2, "cv_r2": self.cv_r2, "r2_class": self.r2_class,
        }  # fmt: skip


def ols(x: pd.DataFrame, y, response: str = "y", removed=None, folds: int = 5) -> Fit:
    """OLS of y on the columns of x with an intercept."""
    import statsmodels.api as sm

    y = np.asarray(y, dtype=float)
    model = sm.OLS(y, sm.add_constant(x, has_constant="add")).fit()
    table = pd.DataFrame(
        {"estimate": model.params, "std_error": model.bse, "t": model.tvalues, "p": model.pvalues}
    )
    table.index = ["Intercept", *x.columns]
    table["vif"] = np.nan
    if x.shape[1]:
        table.loc[list(x.columns), "vif"] = vif(x).to_numpy()
    return Fit(response, table, float(model.rsquared), float(model.rsquared_adj), cv_r2(x, y, folds), len(y),
               list(removed or []))  # fmt: skip


def _t_values(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """t statistics of the columns of x (intercept added) in OLS of y."""
    a = np.column_stack([np.ones(len(y)), x])
    q, r = np.linalg.qr(a)
    beta = np.linalg.solve(r, q.T @ y)
    resid = y - a @ beta
    dof = len(y) - a.shape[1]
    sigma2 = float(resid @ resid) / dof
    rinv = np.linalg.inv(r)
    se = np.sqrt(sigma2 * np.sum(rinv**2, axis=1))
    return (beta / se)[1:], dof


def backward_elimination(x: pd.DataFrame, y, response: str = "y", p_limit: float = P_LIMIT) -> Fit:
    """Drop terms of p > p_limit one at a time (largest first) unless that lowers adjusted R².

    Terms that are linear combinations of lower ones (aliased) are left out first. Removing one
    term lowers the adjusted R² exactly when its |t| > 1 (the partial F of one term is t²), so
    that test needs no refit.
    """
    from scipy import stats

    y = np.asarray(y, dtype=float)
    cols, aliased = independent_columns(x)
    removed = [*aliased]
    while len(cols) > 1:
        t, dof = _t_values(x[cols].to_numpy(float), y)
        p = 2 * stats.t.sf(np.abs(t), dof)
        j = int(np.argmax(p))
        if p[j] <= p_limit or abs(t[j]) > 1.0:
            break  # nothing insignificant left, or its removal would lower adjusted R²
        removed.append(cols.pop(j))
    return ols(x[cols], y, response, removed)


def cv_r2_columns(x: np.ndarray, y: np.ndarray, folds: int = 5, seed: int = 0) -> np.ndarray:
    """:func:`cv_r2` of every column of ``y`` on the same columns of x at once (same folds).

    One least-squares solve per fold for all responses, instead of one per response and fold.
    """
    from sklearn.model_selection import KFold

    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if len(y) < 2 * folds:
        return np.full(y.shape[1], np.nan)
    a = np.column_stack([np.ones(len(x)), x])
    pred = np.empty_like(y)
    for train, test in KFold(folds, shuffle=True, random_state=seed).split(a):
        beta, *_ = np.linalg.lstsq(a[train], y[train], rcond=None)
        pred[test] = a[test] @ beta
    return 1 - ((y - pred) ** 2).sum(axis=0) / ((y - y.mean(axis=0)) ** 2).sum(axis=0)
