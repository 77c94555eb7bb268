"""The regression engine and the Sobol estimator against known answers."""

import numpy as np
import pandas as pd
import statsmodels.api as sm

from suspopt.statistics.regression import backward_elimination, design_matrix, ols, r2_class, vif
from suspopt.studies.sensitivity import global_indices


def _orthogonal_to(v, others):
    q, _ = np.linalg.qr(np.column_stack(others))
    return v - q @ (q.T @ v)


def test_ols_recovers_known_coefficients():
    rng = np.random.default_rng(0)
    n = 400
    x = pd.DataFrame({"a": rng.normal(size=n), "b": rng.uniform(-2, 2, n)})
    y = 2.0 + 3.0 * x.a - 1.5 * x.b + rng.normal(scale=0.1, size=n)
    fit = ols(x, y, "y")
    est, se = fit.table["estimate"], fit.table["std_error"]
    for term, true in (("Intercept", 2.0), ("a", 3.0), ("b", -1.5)):
        assert abs(est[term] - true) < 4 * se[term], term
    assert fit.r2 > 0.99 and fit.cv_r2 > 0.99


def test_elimination_drops_a_noise_term_and_keeps_real_ones():
    rng = np.random.default_rng(1)
    n = 300
    df = pd.DataFrame({"a": rng.normal(size=n), "b": rng.normal(size=n)})
    y = 1.0 + 2.0 * df.a + 0.5 * df.a * df.b + rng.normal(scale=0.2, size=n)
    # a factor that carries exactly no information about y: orthogonal to y and to the others
    x, _ = design_matrix(df, ["a", "b"], 2)
    noise = _orthogonal_to(rng.normal(size=n), [np.ones(n), y, *x.T.to_numpy()])
    x["noise"] = noise
    fit = backward_elimination(x, y, "y")
    assert "noise" in fit.removed
    assert "a" in fit.table.index
    assert any(t.startswith("(a") and "(b" in t for t in fit.table.index)  # the a*b interaction


def test_a_term_stays_exactly_when_removing_it_lowers_adjusted_r2():
    # the rule of the thesis (keep a term if its removal lowers adjusted R²) is |t| > 1
    rng = np.random.default_rng(2)
    n = 60
    x = pd.DataFrame(rng.normal(size=(n, 6)), columns=list("abcdef"))
    y = x.a + 0.15 * x.b + 0.1 * x.c + rng.normal(size=n)
    full = sm.OLS(y, sm.add_constant(x)).fit()
    for term in x.columns:
        reduced = sm.OLS(y, sm.add_constant(x.drop(columns=term))).fit()
        assert (reduced.rsquared_adj < full.rsquared_adj) == (abs(full.tvalues[term]) > 1), term


def test_vif_hand_case():
    # two regressors with sample correlation exactly r: VIF = 1 / (1 - r^2) for both
    rng = np.random.default_rng(3)
    z = rng.normal(size=(200, 2))
    z -= z.mean(axis=0)
    q, _ = np.linalg.qr(z)
    r = 0.8
    x = pd.DataFrame({"u": q[:, 0], "v": r * q[:, 0] + np.sqrt(1 - r**2) * q[:, 1]})
    np.testing.assert_allclose(vif(x), [1 / (1 - r**2)] * 2, rtol=1e-10)
    w = x.assign(w=rng.normal(size=200))
    assert (vif(w) >= 1).all()


def test_r2_classes_of_table_5_2():
    assert [r2_class(v) for v in (0.25, 0.35, 0.46, 0.7, 0.9)] == [
        "very bad", "bad", "regular", "good", "suspicious",
    ]  # fmt: skip


def test_sobol_indices_of_the_ishigami_function():
    # Ishigami, a = 7, b = 0.1 on [-pi, pi]^3: known analytic indices
    def ishigami(df):
        x1, x2, x3 = (df[c].to_numpy() for c in ("x1", "x2", "x3"))
        return pd.DataFrame({"f": np.sin(x1) + 7 * np.sin(x2) ** 2 + 0.1 * x3**4 * np.sin(x1)})

    idx = global_indices(ishigami, ["x1", "x2", "x3"], [(-np.pi, np.pi)] * 3, n=2**14, seed=4)
    np.testing.assert_allclose(idx["S1"], [0.3139, 0.4424, 0.0], atol=0.02)
    np.testing.assert_allclose(idx["ST"], [0.5576, 0.4424, 0.2437], atol=0.02)
