"""What the report says about unusual sweeps: constant factors, singular blocks, aliased VIFs,
castor that does not split, the thesis comparison only for the thesis' design, skipped parts."""

import re

import numpy as np
import pandas as pd
import pytest
from analysis_tables import synthetic_table

from suspopt.errors import ProblemError
from suspopt.report.analysis import write_report
from suspopt.statistics.analysis import analyze
from suspopt.statistics.regression import vif
from suspopt.statistics.table import thesis_design_range
from suspopt.studies.designs import make_design


def _report(a, tmp_path) -> str:
    write_report(a, tmp_path, source="synthetic")
    return (tmp_path / "report.md").read_text()


def _no_nonsense(md: str):
    """No NaN, no negative VIF and no '1 castor levels' anywhere in the text."""
    prose = "\n".join(line for line in md.splitlines() if not line.startswith("|"))
    assert not re.search(r"\bnan\b", md, re.IGNORECASE)
    assert "Split into 1 castor levels" not in prose
    for table in re.findall(r"(?m)^\|.*vif.*\|$(?:\n^\|.*\|$)+", md):
        rows = [r.strip("|").split("|") for r in table.splitlines()]
        head = [c.strip() for c in rows[0]]
        col = head.index("vif") if "vif" in head else head.index("max_vif")
        for r in rows[2:]:
            cell = r[col].strip()
            assert cell == "" or cell == ">1e12" or float(cell) >= 1 - 1e-9, cell


# ----------------------------------------------------------------------------------------------
# VIF: at least 1, infinite when aliased


def test_vif_of_orthogonal_and_correlated_columns_by_hand():
    # two centred columns with correlation rho: VIF = 1 / (1 - rho²) for both
    a = np.array([1.0, -1.0, 1.0, -1.0])
    b = np.array([1.0, 1.0, -1.0, -1.0])
    assert vif(pd.DataFrame({"a": a, "b": b})).tolist() == pytest.approx([1.0, 1.0])
    c = a + 0.5 * b  # corr(a, c) = 1 / sqrt(1.25), so 1 - rho² = 0.2 and VIF = 5
    assert vif(pd.DataFrame({"a": a, "c": c})).tolist() == pytest.approx([5.0, 5.0])


def test_vif_of_aliased_columns_is_infinite_never_negative():
    rng = np.random.default_rng(3)
    x = pd.DataFrame(rng.normal(size=(50, 3)), columns=["a", "b", "c"])
    x["d"] = x["a"] + 2 * x["b"] - x["c"]  # an exact linear combination
    x["e"] = 7.0  # constant: aliased with the intercept
    v = vif(x)
    assert (v >= 1).all()
    assert np.isinf(v[["a", "b", "c", "d"]]).all() and np.isinf(v["e"])


# ----------------------------------------------------------------------------------------------
# constant factors


def test_a_constant_factor_is_left_out_with_a_sentence(tmp_path):
    df = synthetic_table()
    df["castor_deg"] = 3.25  # castor does not move (as when only h8 moves)
    a = analyze(df, degree=2)
    assert a.constant == {"castor_deg": 3.25}
    assert "castor_deg" not in a.factors and "castor_deg" not in a.pearson.columns
    assert np.isfinite(a.pearson.to_numpy()).all() and np.isfinite([a.det_sdf, a.det_spp]).all()
    md = _report(a, tmp_path)
    assert "castor_deg (= 3.25 on every row)" in md
    assert "Castor does not vary in this sweep, so there are no castor levels." in md
    assert "Only castor_trail_mm of the two varies here; alone it explains R² = " in md
    _no_nonsense(md)


def test_a_quantity_held_at_zero_with_round_off_is_constant_not_a_factor():
    """Issue 18: a camber held at 0 by construction (a double wishbone whose spindle follows the
    wheel centre) scatters by 1e-15 deg; it correlates with nothing and is no factor."""
    df = synthetic_table()
    noise = np.random.default_rng(3).normal(0.0, 1.6e-15, len(df))
    df["castor_deg"] = noise
    a = analyze(df, degree=1)
    assert set(a.constant) == {"castor_deg"} and abs(a.constant["castor_deg"]) < 1e-14
    assert "castor_deg" not in a.factors and "castor_deg" not in a.pearson.columns
    df["castor_deg"] = 1e-6 * np.arange(len(df))  # a real, if small, variation stays a factor
    assert "castor_deg" in analyze(df, degree=1).factors


def test_nothing_varies_is_one_clear_error():
    df = synthetic_table()
    for f in ("castor_deg", "kpi_deg", "castor_trail_mm", "scrub_radius_mm", "kingpin_offset_wc_mm",
              "castor_offset_wc_mm"):  # fmt: skip
        df[f] = 1.0
    with pytest.raises(ProblemError) as err:
        analyze(df)
    assert str(err.value) == (
        "no design factor asked for varies over the 60 analysed rows (castor_deg, kpi_deg, castor_trail_mm, "
        "scrub_radius_mm, kingpin_offset_wc_mm, castor_offset_wc_mm are constant): "
        "there is nothing to correlate"
    )
    with pytest.raises(ProblemError, match=r"\(kpi_deg is constant\)"):
        analyze(df, factors=["kpi_deg"])


def test_round_off_is_not_variation():
    df = synthetic_table()
    df["kpi_deg"] = 13.0 * (1 + 1e-15 * np.arange(len(df)) % 3)  # differences of a few ulp
    assert "kpi_deg" in analyze(df, degree=1).constant


# ----------------------------------------------------------------------------------------------
# singular blocks and aliased terms


@pytest.mark.slow  # writes a whole report (its figures take seconds)
def test_proportional_responses_make_the_determinant_zero_in_words(tmp_path):
    df = synthetic_table()
    df["on_centre_rate_N_per_mps2"] = 2.3 * df["on_centre_rate_N_per_deg"]  # exact multiple
    # both forms of the rate asked for (by default an analysis studies one)
    a = analyze(df, degree=1, responses=["max_rack_force_N", "on_centre_rate_N_per_deg",
                                         "on_centre_rate_N_per_mps2"])  # fmt: skip
    assert a.singular == {"sdf": False, "spp": True}
    md = _report(a, tmp_path)
    assert "of the performance block zero to working precision (computed " in md
    assert (
        "which is round-off: on_centre_rate_N_per_deg and on_centre_rate_N_per_mps2 are each a fixed "
        "linear function of the other, |r| = 1 to 9 digits)" in md
    )
    assert f"The determinant of the design-factor block is {a.det_sdf:.3g} and" in md
    _no_nonsense(md)


@pytest.mark.slow  # writes a whole report (its figures take seconds)
def test_aliased_factors_show_vifs_as_above_the_limit(tmp_path):
    df = synthetic_table(n=120)
    df["kingpin_offset_wc_mm"] = df["scrub_radius_mm"] + 67.0  # moves one for one, as with h8 y alone
    df["castor_deg"] = _three_castor_levels(len(df))
    a = analyze(df, degree=1)
    assert a.singular["sdf"]
    assert np.isinf(a.castor_levels["max_vif"]).all()  # the level models keep both columns
    md = _report(a, tmp_path)
    assert "Castor falls into 3 levels" in md
    assert "(>1e12: a factor is a linear combination of the others within the level)" in md
    assert "scrub_radius_mm and kingpin_offset_wc_mm are each a fixed linear function" in md
    assert "| >1e12 |" in md or "| >1e12" in md
    _no_nonsense(md)
    # issue 18: no CSV holds inf; an aliased VIF is empty there and marked in its own column
    tables = [tmp_path / "models.csv", tmp_path / "castor_levels.csv", *(tmp_path / "models").glob("*.csv")]
    for path in tables:
        assert "inf" not in path.read_text().lower(), path
    levels = pd.read_csv(tmp_path / "castor_levels.csv")
    assert levels["max_vif_aliased"].all() and levels["max_vif"].isna().all()


# ----------------------------------------------------------------------------------------------
# castor levels


def test_castor_that_does_not_split_says_so(tmp_path):
    df = synthetic_table(n=90)
    castor = np.full(90, 3.0)
    castor[70:] = np.linspace(3.01, 3.2, 20)  # over two thirds at one value, the rest spread evenly
    df["castor_deg"] = castor
    a = analyze(df, degree=1)
    assert a.castor_level_labels is None and a.castor_levels.empty
    md = _report(a, tmp_path)
    assert "Castor forms no levels here: its values show no such gaps (levels are groups of castor" in md
    assert "the partial dependence of max_rack_force_N on each design factor" in md
    _no_nonsense(md)


def test_two_castor_values_are_two_levels(tmp_path):
    df = synthetic_table(n=80)
    df["castor_deg"] = np.where(np.arange(80) % 2, 3.0, 4.0)
    a = analyze(df, degree=1)
    assert sorted(a.castor_levels["n"]) == [40, 40]
    md = _report(a, tmp_path)
    assert "Castor falls into 2 levels" in md and "3.00° (n = 40) and 4.00° (n = 40)" in md
    # castor itself is constant within each level: left out of the level models, and said so
    assert "castor level 0: castor_deg do not vary within it and are left out of its model" in md
    _no_nonsense(md)


# ----------------------------------------------------------------------------------------------
# the model parts are explicit


def test_without_the_model_the_report_says_what_was_skipped(tmp_path):
    a = analyze(synthetic_table(), degree=1)
    assert not a.with_model and a.local is None and a.sobol is None and a.extended is None
    assert not a.thesis_comparison
    md = _report(a, tmp_path)
    assert "This analysis reads the table only. Not computed, because they run the model: exact local" in md
    assert "`suspopt analyze RESULTS_DIR --with-model`" in md
    assert "analyze(table, problem=problem, with_model=True)" in md
    assert "## Exact local sensitivities" not in md and "## Against the thesis" not in md


def test_with_model_needs_the_problem():
    with pytest.raises(ProblemError) as err:
        analyze(synthetic_table(), with_model=True)
    assert str(err.value) == "with_model=True runs the model and needs the sweep's problem (problem=...)"


def _three_castor_levels(n: int) -> np.ndarray:
    """Castor in three clusters 1 deg apart, each 0.02 deg wide (a continuous castor has no levels)."""
    return 3.25 + np.tile([-1.0, 0.0, 1.0], n // 3 + 1)[:n] + np.linspace(-0.01, 0.01, n)


def test_figures_get_their_data_from_the_analysis():
    df = synthetic_table()
    df["castor_deg"] = _three_castor_levels(len(df))
    a = analyze(df, degree=1)
    resp = a.responses[0]
    # the castor / trail prediction is the fitted plane at each row, from the coefficient table
    est = a.castor_trail_table["estimate"]
    plane = (
        est["Intercept"]
        + est["castor_deg"] * a.data["castor_deg"]
        + est["castor_trail_mm"] * a.data["castor_trail_mm"]
    )
    np.testing.assert_allclose(a.castor_trail_prediction, plane, rtol=1e-12)
    # least squares: residuals of a fit with an intercept sum to zero
    assert abs((a.data[resp] - a.castor_trail_prediction).sum()) < 1e-6 * a.data[resp].abs().sum()
    s = a.castor_trail_surface
    assert s["value"].shape == s["castor_deg"].shape == (40, 40)
    assert s["value"][0, 0] == pytest.approx(
        est["Intercept"] + est["castor_deg"] * a.data["castor_deg"].min()
        + est["castor_trail_mm"] * a.data["castor_trail_mm"].min()
    )  # fmt: skip
    modelled = a.castor_level_labels.isin(a.castor_levels["level"])  # levels with enough rows
    assert modelled.any()
    assert (a.castor_level_prediction.notna() == modelled).all()
    assert not hasattr(a, "_data") and not hasattr(a, "_levels")


# ----------------------------------------------------------------------------------------------
# the thesis comparison only for the thesis' design


def test_the_thesis_design_is_recognised_from_the_table():
    t = make_design("thesis512")
    assert thesis_design_range(t) == 10.0
    assert thesis_design_range(make_design("thesis512", range_mm=5)) == 5.0
    assert thesis_design_range(t.drop(columns="phase")) is None
    assert thesis_design_range(t.iloc[:-1]) is None
    moved = t.copy()
    moved.loc[3, "h3_dx_mm"] = 2.5
    assert thesis_design_range(moved) is None
    assert thesis_design_range(make_design("lhs", samples=512)) is None
    doubled = t.copy()
    doubled.iloc[1] = doubled.iloc[0]  # 512 rows, but not 256 distinct ones per phase
    assert thesis_design_range(doubled) is None


@pytest.mark.slow  # runs the model
def test_thesis512_is_compared_with_table_5_4(problem, tmp_path):
    from suspopt.studies.sweep.run import sweep

    df = sweep(problem, "thesis512")
    one = ["max_rack_force_N"]
    a = analyze(df, responses=one, problem=problem, with_model=True, degree=1, sobol_samples=0, lhs_samples=0)
    assert a.design == "thesis512"
    tc = a.thesis_comparison
    # the thesis convention reproduces the published design-factor block (3 decimals)
    diff = (tc["thesis"].loc[tc["published"].index, tc["published"].columns] - tc["published"]).abs()
    assert diff.to_numpy().max() < 1.5e-3
    md = _report(a, tmp_path)
    assert "This is the thesis' design (thesis512). With the thesis convention the design-factor block " in md
    assert "matches the published Table 5.4 in every printed digit (three decimals)." in md
    assert "Sobol indices: sobol_samples = 0." in md


@pytest.mark.slow  # runs the model
def test_other_designs_are_not_compared_with_table_5_4(problem, tmp_path):
    from suspopt.studies.sweep.run import sweep

    df = sweep(problem, "lhs", samples=40, seed=4)
    one = ["max_rack_force_N"]
    a = analyze(df, responses=one, problem=problem, with_model=True, degree=1, sobol_samples=0, lhs_samples=0)
    assert a.design is None and "published" not in a.thesis_comparison
    md = _report(a, tmp_path)
    assert "Table 5.4 to within" not in md
    assert "This sweep is not the thesis' design (thesis512: the eight thesis offsets in two phases" in md
