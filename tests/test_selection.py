"""The recommended model: known answers, exact identities, and the thesis' own design."""

import numpy as np
import pandas as pd
import pytest

from suspopt.statistics.selection import VIF_MAX, _press_path, recommended_model

FACTORS = ["a", "b", "c", "d"]


@pytest.fixture(scope="module")
def quadratic():
    """y = 5 + 3a - 2b + 1.5ab + 0.8b² + noise, with d = a + 2c exactly (aliased with a and c)."""
    rng = np.random.default_rng(7)
    n = 200
    df = pd.DataFrame({"a": rng.uniform(1, 3, n), "b": rng.uniform(-2, 2, n), "c": rng.uniform(0, 5, n)})
    df["d"] = df.a + 2 * df.c
    df["y"] = 5 + 3 * df.a - 2 * df.b + 1.5 * df.a * df.b + 0.8 * df.b**2 + rng.normal(scale=0.05, size=n)
    return df, recommended_model(df, FACTORS, "y")


def _row(m, **powers):
    """The table row of the term with these exponents (a=1, b=1: the a*b term)."""
    want = tuple(powers.get(f, 0) for f in m.factors)
    return m.table.iloc[1 + m.powers.index(want)]


def test_a_known_quadratic_is_found_with_its_coefficients(quadratic):
    df, m = quadratic
    assert m.degree == 2
    true = [dict(a=1), dict(b=1), dict(a=1, b=1), dict(b=2)]
    assert sorted(m.powers) == sorted(tuple(t.get(f, 0) for f in FACTORS) for t in true)
    ma, mb = df.a.mean(), df.b.mean()
    # in the centred monomials, y = const + (3 + 1.5 mb)(a-ma) + (-2 + 1.5 ma + 1.6 mb)(b-mb)
    #   + 1.5 (a-ma)(b-mb) + 0.8 (b-mb)²: the top-degree coefficients do not move with the centres
    for powers, value in (
        (dict(a=1), 3 + 1.5 * mb), (dict(b=1), -2 + 1.5 * ma + 1.6 * mb),
        (dict(a=1, b=1), 1.5), (dict(b=2), 0.8),
    ):  # fmt: skip
        row = _row(m, **powers)
        assert abs(row["estimate"] - value) < 4 * row["std_error"], powers
    linear_d = next(t for t in m.aliased if t.startswith("(d") and "*" not in t and "^" not in t)
    assert {w.split("-")[0].split("+")[0] for w in m.aliased[linear_d]} == {"(a", "(c"}
    assert m.cv_r2 > 0.99 and m.rmse_cv < 0.1 and m.max_vif < VIF_MAX


def test_physical_coefficients_reproduce_the_standardised_model(quadratic):
    df, m = quadratic
    rng = np.random.default_rng(8)
    new = pd.DataFrame({"a": rng.uniform(0, 4, 50), "b": rng.uniform(-3, 3, 50), "c": rng.uniform(0, 5, 50)})
    new["d"] = new.a + 2 * new.c
    for data in (df, new):
        z = {f: (data[f].to_numpy() - df[f].mean()) / df[f].std() for f in FACTORS}
        cols = [np.prod([z[f] ** e for f, e in zip(m.factors, p, strict=True)], axis=0) for p in m.powers]
        std = m.table["std_estimate"].to_numpy()
        expected = std[0] + np.column_stack(cols) @ std[1:]
        np.testing.assert_allclose(m.predict(data), expected, rtol=1e-9)


def test_press_from_the_hat_matrix_is_leave_one_out_along_the_path():
    rng = np.random.default_rng(9)
    n, k = 25, 6
    z = rng.normal(size=(n, k))
    y = z @ rng.normal(size=k) + rng.normal(size=n)
    press, _, removed = _press_path(z, y)
    assert len(press) == k  # from all six columns down to one
    for step, p in enumerate(press):
        cols = [j for j in range(k) if j not in removed[:step]]
        a = np.column_stack([np.ones(n), z[:, cols]])
        loo = []
        for i in range(n):
            keep = np.arange(n) != i
            beta, *_ = np.linalg.lstsq(a[keep], y[keep], rcond=None)
            loo.append(y[i] - a[i] @ beta)
        assert p == pytest.approx(float(np.sum(np.square(loo))), rel=1e-9), step


def test_elimination_removes_the_weakest_term_each_step():
    rng = np.random.default_rng(10)
    z = rng.normal(size=(40, 3))
    y = 3 * z[:, 0] + 1 * z[:, 1] + 0.0 * z[:, 2] + rng.normal(scale=0.1, size=40)
    *_, removed = _press_path(z, y)
    assert removed == [2, 1]


@pytest.fixture(scope="module")
def thesis512():
    import suspopt
    from suspopt.statistics.analysis import analyze

    problem = suspopt.load_problem("problems/thesis_mcpherson.toml")
    df = suspopt.sweep(problem, "thesis512", convention="thesis")
    return analyze(df, responses=["max_rack_force_N"])


COND_LIMIT = 1e3  # of the unit-norm design of the recommended model (the thesis' terms: VIFs > 1e12)


@pytest.mark.slow
def test_the_recommended_model_of_thesis512_is_well_conditioned(thesis512):
    m = thesis512.recommended["max_rack_force_N"]
    assert m.max_vif < VIF_MAX and m.cond < COND_LIMIT
    linear = [i for i, p in enumerate(m.powers) if sum(p) == 1]
    assert linear and all(abs(m.table["estimate"].iloc[1 + i]) < 1e4 for i in linear)
    assert np.abs(m.table["estimate"].iloc[1:]).max() < 1e6  # the thesis' model: up to 1e11
    thesis_cv = thesis512.models.loc["max_rack_force_N", "cv_r2"]
    assert m.cv_r2 >= thesis_cv - 0.01
    assert m.terms < thesis512.models.loc["max_rack_force_N", "terms"]
    np.testing.assert_allclose(m.predict(thesis512.data).mean(), thesis512.data["max_rack_force_N"].mean())
