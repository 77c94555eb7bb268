"""The recommended model: a polynomial whose degree and terms are chosen by how well they predict.

Beside the thesis' procedure (:mod:`suspopt.statistics.regression`, kept as its reproduction):

- Basis: the monomials of the *standardised* factors, z = (x - mean) / sd (sd with ddof 1), up to
  ``max_degree``. Their design matrix is far better conditioned than that of the raw factors.
- Aliasing screen: in order of degree, a monomial whose part not explained by the intercept and
  the monomials kept before it is below :data:`ALIAS_TOL` (1 - R² of it on them) is *aliased*: it
  is not fitted. The kept set is then trimmed, latest term first, until no VIF in it exceeds
  :data:`VIF_MAX` = 1 / ALIAS_TOL; every model fitted below is a subset of it, so none has a larger
  VIF. Each aliased term is named with the one or two kept terms it mostly is (the largest
  standardised coefficients of its fit on the kept set).
- Selection: per degree 1..max_degree (above 1 only while its candidates are at most half the
  rows, as for the thesis' models), backward elimination by largest p-value down to one term,
  every model on the path scored by its PRESS (the leave-one-out residuals e_i / (1 - h_ii) from
  the hat matrix, exact for OLS). The recommended model has the fewest terms among those whose
  PRESS is within :data:`SE_RULE` (one) standard error of the best over all degrees and path
  points (ties: the lower PRESS); the standard error of a PRESS, a sum of n squared leave-one-out
  residuals, is sqrt(n) times their standard deviation. (A fixed margin such as 1 % is not enough:
  the path is chosen on all the rows, so the PRESS of its larger models is optimistic by more.)
- Reported: 5-fold CV R² (:func:`~suspopt.statistics.regression.cv_r2`, the same folds as the
  thesis' models) and the RMSE of those predictions in the response's unit; the condition number
  of the model's design matrix (intercept and standardised terms, columns scaled to unit norm); its
  VIFs; and per term the estimate for the monomial of the *centred physical* factors,
  beta_phys = beta_z / prod(sd_f ** p_f) (exactly the same model), its standard error, the
  standardised estimate (the response change per one-sd step: the number to compare terms by), t
  and p.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from suspopt.core.units import unit_of
from suspopt.statistics.regression import cv_r2, term_name, too_many_terms, vif

MAX_DEGREE = 4  # as the thesis' models
ALIAS_TOL = 1e-6  # 1 - R² of a monomial on those kept before it below this: aliased
VIF_MAX = 1 / ALIAS_TOL  # no term of a candidate set (hence of any model) has a larger VIF
SE_RULE = 1.0  # the fewest terms whose PRESS is within this many standard errors of the best
REFRESH = 20  # elimination steps between exact re-inversions of the Gram matrix


@dataclass
class Candidates:
    """The screened monomials of standardised factors, shared by every response of a table."""

    factors: list
    means: dict
    sds: dict
    powers: list  # per kept term: tuple of the factors' exponents
    names: list  # per kept term: its name in the centred physical factors
    z: np.ndarray  # rows x kept terms: the standardised monomials
    aliased: dict = field(default_factory=dict)  # name -> the (up to) two kept terms it mostly is

    def degrees(self) -> np.ndarray:
        return np.array([sum(p) for p in self.powers])


@dataclass
class Recommended:
    """The recommended model of one response; see the module docstring."""

    response: str
    unit: str
    degree: int  # highest degree among its terms
    r2: float
    cv_r2: float
    rmse_cv: float  # of the 5-fold CV predictions, in ``unit``
    press_r2: float
    cond: float
    max_vif: float
    n: int
    table: pd.DataFrame  # index: Intercept and terms; estimate, std_error, std_estimate, t, p, vif
    aliased: dict  # screened-out term -> the kept terms it is mostly a combination of
    path: pd.DataFrame  # degree, terms, press_r2, press_r2_se, chosen: every model scored
    factors: list
    means: dict
    sds: dict
    powers: list  # per term of ``table`` after the intercept

    @property
    def terms(self) -> int:
        return len(self.table) - 1

    def predict(self, data: pd.DataFrame) -> np.ndarray:
        """The model at the rows of ``data`` (which holds the physical factors)."""
        est = self.table["estimate"].to_numpy()
        out = np.full(len(data), est[0])
        centred = {f: data[f].to_numpy(float) - self.means[f] for f in self.factors}
        for b, p in zip(est[1:], self.powers, strict=True):
            term = [centred[f] ** e for f, e in zip(self.factors, p, strict=True) if e]
            out = out + b * np.prod(term, axis=0)
        return out

    def summary(self) -> dict:
        return {
            "response": self.response, "unit": self.unit, "degree": self.degree, "terms": self.terms,
            "n": self.n, "r2": self.r2, "press_r2": self.press_r2, "cv_r2": self.cv_r2,
            "rmse_cv": self.rmse_cv, "cond": self.cond, "max_vif": self.max_vif,
            "aliased": len(self.aliased),
        }  # fmt: skip


def estimable(k: int, n: int) -> bool:
    """A linear model on k factors can be fitted to n rows and scored by PRESS (a residual left)."""
    return k + 2 <= n


def _monomials(k: int, max_degree: int) -> list:
    """Exponent tuples of every monomial of k factors, degree 1..max_degree, in degree order."""
    out = []
    for d in range(1, max_degree + 1):
        for combo in itertools.combinations_with_replacement(range(k), d):
            out.append(tuple(combo.count(i) for i in range(k)))
    return out


def _name(power, factors, means) -> str:
    combo = [f for f, e in zip(factors, power, strict=True) for _ in range(e)]
    return term_name(combo, means)


def candidates(df: pd.DataFrame, factors, max_degree: int = 4) -> Candidates:
    """Standardise the factors, build their monomials and screen out the aliased ones."""
    factors = list(factors)
    x = df[factors].to_numpy(float)
    means, sds = x.mean(axis=0), x.std(axis=0, ddof=1)
    z1 = (x - means) / sds
    powers = _monomials(len(factors), max_degree)
    cols = np.column_stack([np.prod(z1**np.array(p), axis=1) for p in powers])
    names = [_name(p, factors, dict(zip(factors, means, strict=True))) for p in powers]
    n = len(df)
    basis = np.empty((n, cols.shape[1] + 1))
    basis[:, 0] = 1 / np.sqrt(n)
    used, kept, aliased = 1, [], []
    for j in range(cols.shape[1]):
        v = cols[:, j] - cols[:, j].mean()
        ss = float(v @ v)
        q = basis[:, :used]
        r = v - q @ (q.T @ v)
        r -= q @ (q.T @ r)
        if ss > 0 and float(r @ r) > ALIAS_TOL * ss:
            basis[:, used] = r / np.linalg.norm(r)
            used += 1
            kept.append(j)
        else:
            aliased.append(j)
    while len(kept) > 1:  # the sequential screen does not bound the VIFs of the whole set: trim
        v = vif(pd.DataFrame(cols[:, kept])).to_numpy()
        over = np.nonzero(~(v <= VIF_MAX))[0]
        if not len(over):
            break
        aliased.append(kept.pop(int(over[-1])))
    centred = cols - cols.mean(axis=0)
    gram, sd = centred.T @ centred, centred.std(axis=0)
    return Candidates(
        factors, dict(zip(factors, means.tolist(), strict=True)),
        dict(zip(factors, sds.tolist(), strict=True)), [powers[j] for j in kept],
        [names[j] for j in kept], cols[:, kept],
        {names[j]: _mostly(j, kept, gram, sd, names) for j in sorted(aliased)},
    )  # fmt: skip


def _mostly(j: int, kept: list, gram: np.ndarray, sd: np.ndarray, names: list) -> tuple:
    """The (up to) two of the ``kept`` columns with the largest standardised coefficients in the
    least-squares fit of column ``j`` on them (normal equations of the centred columns)."""
    if not kept:
        return ()
    beta = np.linalg.solve(gram[np.ix_(kept, kept)], gram[kept, j])
    weight = np.abs(beta) * sd[kept]
    return tuple(names[kept[i]] for i in np.argsort(-weight)[:2] if weight[i] > 0)


def _press_path(z: np.ndarray, y: np.ndarray) -> tuple[list, list, list]:
    """Backward elimination by largest p-value from all columns of z down to one, with the PRESS of
    each model. Returns, per model from all columns to one, its PRESS and the standard error of
    that PRESS, and the columns in removal order.

    The Gram inverse, fitted values and hat diagonal are downdated for each removal (dropping column
    j changes the hat matrix by u u' / G^jj with u = D G^-1 e_j), and recomputed every REFRESH steps.
    """
    d = np.column_stack([np.ones(len(y)), z])
    d = d / np.linalg.norm(d, axis=0)
    active = np.ones(d.shape[1], bool)
    press, se, removed = [], [], []

    def exact():
        idx = np.nonzero(active)[0]
        ginv = np.zeros((d.shape[1], d.shape[1]))
        ginv[np.ix_(idx, idx)] = np.linalg.inv(d[:, idx].T @ d[:, idx])
        beta = ginv @ (d.T @ y)
        return ginv, beta, d @ beta, np.einsum("ij,ij->i", d @ ginv, d)

    ginv, beta, fit, h = exact()
    for step in itertools.count():
        with np.errstate(divide="ignore", invalid="ignore"):
            loo = (y - fit) / (1 - h)
        finite = bool(np.all(h < 1 - 1e-10))
        press.append(float(loo @ loo) if finite else np.inf)
        se.append(float(np.sqrt(len(y)) * np.std(loo**2, ddof=1)) if finite else np.inf)
        if active.sum() <= 2:
            break
        cand = np.nonzero(active)[0][1:]  # never the intercept
        t2 = beta[cand] ** 2 / np.diag(ginv)[cand]
        j = int(cand[np.argmin(t2)])
        removed.append(j - 1)
        active[j] = False
        if (step + 1) % REFRESH == 0:
            ginv, beta, fit, h = exact()
            continue
        g = ginv[:, j].copy()
        u = d @ g
        fit = fit - u * (beta[j] / g[j])
        h = h - u**2 / g[j]
        beta = beta - g * (beta[j] / g[j])
        ginv = ginv - np.outer(g, g) / g[j]
        ginv[j, :] = ginv[:, j] = 0.0
        beta[j] = 0.0
    return press, se, removed


def recommended_models(df: pd.DataFrame, factors, responses, max_degree: int = 4, folds: int = 5,
                       seed: int = 0) -> dict:  # fmt: skip
    """:func:`recommended_model` of each response (one aliasing screen for all): response -> model."""
    cand = candidates(df, factors, max_degree)
    return {r: _recommend(df, cand, r, folds, seed) for r in responses}


def recommended_model(df: pd.DataFrame, factors, response: str, max_degree: int = 4, folds: int = 5,
                      seed: int = 0) -> Recommended:  # fmt: skip
    """The model of ``response`` on ``factors`` that predicts best out of sample; see the module
    docstring for the basis, the aliasing screen and the selection rule."""
    return _recommend(df, candidates(df, factors, max_degree), response, folds, seed)


def _recommend(df: pd.DataFrame, cand: Candidates, response: str, folds: int, seed: int) -> Recommended:
    y = df[response].to_numpy(float)
    n, sst = len(y), float(((y - y.mean()) ** 2).sum())
    degrees = cand.degrees()
    rows, orders = [], {}
    for d in sorted(set(degrees.tolist())):
        cols = np.nonzero(degrees <= d)[0]
        if d > 1 and too_many_terms(len(cols), n):
            break
        press, se, removed = _press_path(cand.z[:, cols], y)
        orders[d] = (cols, removed)
        rows += [{"degree": d, "terms": len(cols) - i, "press": p, "press_se": e}
                 for i, (p, e) in enumerate(zip(press, se, strict=True))]  # fmt: skip
    path = pd.DataFrame(rows)
    path["press_r2"] = 1 - path["press"] / sst
    path["press_r2_se"] = path["press_se"] / sst
    best = path["press"].idxmin()
    near = path[path["press"] <= path.at[best, "press"] + SE_RULE * path.at[best, "press_se"]]
    pick = near.sort_values(["terms", "press"]).index[0]
    path["chosen"] = path.index == pick
    d, size = int(path.at[pick, "degree"]), int(path.at[pick, "terms"])
    cols, removed = orders[d]
    gone = set(removed[: len(cols) - size])
    chosen = [int(c) for i, c in enumerate(cols) if i not in gone]
    return _fit(df, cand, response, y, chosen, path.drop(columns=["press", "press_se"]), folds, seed)


def _fit(df, cand, response, y, chosen, path, folds, seed) -> Recommended:
    """OLS on the chosen standardised terms, reported in physical and standardised units."""
    import statsmodels.api as sm

    z = pd.DataFrame(cand.z[:, chosen], columns=[cand.names[j] for j in chosen], index=df.index)
    model = sm.OLS(y, sm.add_constant(z, has_constant="add")).fit()
    powers = [cand.powers[j] for j in chosen]
    scale = np.array([1.0, *(np.prod([cand.sds[f] ** e for f, e in zip(cand.factors, p, strict=True)])
                             for p in powers)])  # fmt: skip
    beta, se = model.params.to_numpy(), model.bse.to_numpy()
    table = pd.DataFrame(
        {"estimate": beta / scale, "std_error": se / scale, "std_estimate": beta,
         "t": model.tvalues.to_numpy(), "p": model.pvalues.to_numpy(), "vif": [np.nan, *vif(z).to_numpy()]},
        index=["Intercept", *z.columns],
    )  # fmt: skip
    a = np.column_stack([np.ones(len(y)), z.to_numpy()])
    cv = cv_r2(z, y, folds, seed)
    sst = float(((y - y.mean()) ** 2).sum())
    return Recommended(
        response=response, unit=unit_of(response), degree=max(sum(p) for p in powers),
        r2=float(model.rsquared), cv_r2=cv, rmse_cv=float(np.sqrt((1 - cv) * sst / len(y))),
        press_r2=float(path.loc[path["chosen"], "press_r2"].iloc[0]),
        cond=float(np.linalg.cond(a / np.linalg.norm(a, axis=0))), max_vif=float(table["vif"].max()),
        n=len(y), table=table, aliased=dict(cand.aliased), path=path, factors=list(cand.factors),
        means=dict(cand.means), sds=dict(cand.sds), powers=powers,
    )  # fmt: skip
