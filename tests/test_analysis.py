"""Analysis of a sweep: tables that match an independent computation, failures counted, report."""

import numpy as np
import pandas as pd
import pytest
import statsmodels.api as sm

from suspopt import evaluate
from suspopt.cli import main
from suspopt.report.analysis import write_report
from suspopt.statistics.analysis import analyze
from suspopt.studies.sensitivity import local_sensitivities
from suspopt.studies.sweep.run import sweep


@pytest.fixture(scope="module")
def small(problem):
    good = sweep(problem, "lhs", samples=64, range_mm=10, seed=9)
    broken = sweep(problem, "factorial", factors=["h7_dy_mm"], levels=5, range_mm=400)
    df = pd.concat([good, broken], ignore_index=True)
    a = analyze(df, problem=problem, with_model=True, degree=2, sobol_samples=32, lhs_samples=48)
    return df, a


def test_failed_rows_are_left_out_and_counted(small):
    df, a = small
    n_bad = int((~df["converged"]).sum())
    assert n_bad > 0 and a.n_failed == n_bad and a.n_rows == len(df)
    ok = df[df["converged"]]
    cols = a.factors + a.responses
    pd.testing.assert_frame_equal(a.pearson, ok[cols].astype(float).corr())


@pytest.mark.slow  # over 3 s: the fast subset keeps to its 2 minutes
def test_report_tables_match_independent_fits(small, tmp_path):
    df, a = small
    write_report(a, tmp_path, source="test")
    pearson = pd.read_csv(tmp_path / "pearson.csv", index_col=0)
    ok = df[df["converged"]]
    np.testing.assert_allclose(
        pearson.to_numpy(), ok[a.factors + a.responses].astype(float).corr().to_numpy()
    )
    models = pd.read_csv(tmp_path / "models.csv", index_col=0)
    for resp in a.responses:
        table = pd.read_csv(tmp_path / "models" / f"{resp}.csv", index_col=0)
        terms = [t for t in table.index if t != "Intercept"]
        # rebuild the reported terms from the raw columns and fit them with statsmodels here
        cols = {}
        for t in terms:
            val = np.ones(len(ok))
            for part in t.split("*"):
                name, _, power = part.partition("^")
                name = name.strip("()")
                base = name.split("+")[0].split("-")[0] if name not in ok.columns else name
                centre = 0.0 if name == base else ok[base].astype(float).mean()
                val = val * (ok[base].astype(float).to_numpy() - centre) ** int(power or 1)
            cols[t] = val
        fit = sm.OLS(ok[resp].astype(float).to_numpy(), sm.add_constant(pd.DataFrame(cols))).fit()
        assert models.loc[resp, "r2"] == pytest.approx(fit.rsquared, rel=1e-9), resp
        np.testing.assert_allclose(table["estimate"].to_numpy(), fit.params.to_numpy(), rtol=1e-6, atol=1e-9)
    md = (tmp_path / "report.md").read_text()
    assert f"{a.n_failed} left out because their evaluation failed" in md
    assert f"{models.loc[a.responses[0], 'r2']:.3f}" in md
    page = (tmp_path / "report.html").read_text()
    assert page.count("data:image/png;base64,") >= 6 and 'src="http' not in page


def test_local_sensitivities_match_differences_of_evaluate(problem, engine):
    base = evaluate(problem)
    s = local_sensitivities(engine, problem, None, base.performance["ay_at_max_mps2"])
    h = 1e-3
    for name in ("h3_dx_mm", "h4_dz_mm", "h6_dy_mm", "h8_dx_mm"):
        up = evaluate(problem, {name: h}).performance
        down = evaluate(problem, {name: -h}).performance
        for spp in s.index:
            fd = (up[spp] - down[spp]) / (2 * h)
            assert s.loc[spp, name] == pytest.approx(fd, rel=1e-4, abs=1e-6), (name, spp)


def test_extended_factors_and_thesis_comparison(small):
    _, a = small
    assert set(a.extended["population"]) == {"sweep", "lhs_20mm"}
    est = a.extended.dropna(subset=["r2_sdf", "r2_extended"])  # NaN: more terms than rows
    assert len(est) >= 2 * len(a.responses)
    assert (est["r2_extended"] >= est["r2_sdf"] - 1e-12).all()  # the models are nested
    tc = a.thesis_comparison
    assert set(tc) >= {"thesis", "iso", "trail"}
    assert "published" not in tc  # an LHS is not the thesis' design: no comparison with its Table 5.4


@pytest.mark.slow
def test_analyze_command(tmp_path):
    out = tmp_path / "sw"
    assert (
        main(["sweep", "--design", "lhs", "--samples", "40", "--out", str(out), "--quiet", "--analyze"]) == 0
    )
    for name in ("report.md", "report.html", "pearson.csv", "models.csv"):
        assert (out / "analysis" / name).exists(), name
    for name in ("sobol.csv", "local.csv", "extended.csv"):  # these run the model: only with --with-model
        assert not (out / "analysis" / name).exists(), name
    assert "--with-model" in (out / "analysis" / "report.md").read_text()
    again = tmp_path / "again"
    args = ["analyze", str(out), "--out", str(again), "--responses", "max_rack_force_N", "--with-model"]
    assert main(args) == 0
    for name in ("report.html", "sobol.csv", "local.csv", "extended.csv"):
        assert (again / name).exists(), name
    assert main(["analyze", str(tmp_path / "nothing")]) == 2


def test_local_sensitivities_equal_the_tolerance_chain_with_a_cambered_tyre():
    """With a .tir tyre the slip depends on the hardpoints directly (the camber), not only
    through ay*: the envelope formulas must agree with the AD of the nested rootfinder."""
    from suspopt import load_problem
    from suspopt.model.engine import engine_for
    from suspopt.studies.tolerance import linearise

    mf = load_problem("problems/thesis_mcpherson_mf61.toml")
    base = evaluate(mf)
    s = local_sensitivities(engine_for(mf), mf, None, base.performance["ay_at_max_mps2"])
    chain = linearise(mf).jacobian_per_mm.loc[s.index, s.columns]
    scale = np.abs(chain.to_numpy()).max(axis=1, keepdims=True)
    assert np.abs(s.to_numpy() - chain.to_numpy()).max() <= 1e-9 * scale.max()
    assert np.all(np.abs(s.to_numpy() - chain.to_numpy()) <= 1e-9 * np.maximum(scale, 1e-12))
