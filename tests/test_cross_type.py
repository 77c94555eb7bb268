"""Across suspension types: the pooled study and the out-of-type R² (suspopt.statistics.cross_type).

Synthetic populations whose relation is shared, shifted in level, or different by construction,
so each verdict is known before the code runs; hand-computed R²; and two real 64-row sweeps (one
McPherson, one double wishbone) through the command line, checked against a second least-squares
implementation (scikit-learn)."""

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from suspopt.cli import main
from suspopt.core.geometry import STEERING_AXIS_FACTORS
from suspopt.errors import ProblemError
from suspopt.statistics.cross_type import TRANSFER_R2, cross_type, out_of_type_r2

ROOT = Path(__file__).resolve().parents[1]
SIX = list(STEERING_AXIS_FACTORS)
WEIGHTS = np.array([120.0, -80.0, 30.0, 15.0, -10.0, 5.0])  # N per unit of each factor


def population(n, centre, weights=WEIGHTS, level=0.0, noise=5.0, seed=0, quadratic=0.0):
    """Six independent factors around ``centre``; max_rack_force_N = level + weights @ x
    (+ quadratic * castor²) + noise; steering arm and roll-centre height independent of it."""
    rng = np.random.default_rng(seed)
    x = centre + rng.normal(size=(n, 6))
    df = pd.DataFrame(x, columns=SIX)
    df["steering_arm_mm"] = 130 + rng.normal(size=n)
    df["roll_centre_height_mm"] = 40 + rng.normal(size=n)
    df["max_rack_force_N"] = level + x @ weights + quadratic * x[:, 0] ** 2 + noise * rng.normal(size=n)
    df["on_centre_rate_N_per_deg"] = 600 + 3 * x[:, 1] + rng.normal(size=n)
    df["converged"] = True
    return df


def study(a, b, **kw):
    kw.setdefault("responses", ["max_rack_force_N"])
    return cross_type({"mcpherson": a, "double_wishbone": b}, **kw)


def row(ct, src, factor_set="design", degree=1, response="max_rack_force_N"):
    t = ct.transfer
    sel = (
        (t.fitted_on == src) & (t.factor_set == factor_set) & (t.degree == degree) & (t.response == response)
    )
    assert sel.sum() == 1
    return t[sel].iloc[0]


def test_out_of_type_r2_by_hand():
    # y = 1, 2, 3, 4 (mean 2.5, SS_tot 5); predicted 1 too high everywhere: SS_res 4 -> R² 0.2
    assert out_of_type_r2([1, 2, 3, 4], [2, 3, 4, 5]) == pytest.approx(1 - 4 / 5, abs=1e-15)
    # 3 too high: SS_res 36, R² 1 - 36/5 < 0 (worse than the other type's own mean)
    assert out_of_type_r2([1, 2, 3, 4], [4, 5, 6, 7]) == pytest.approx(-31 / 5, abs=1e-14)
    assert out_of_type_r2([1, 2, 3, 4], [2.5] * 4) == 0.0  # its own mean: exactly 0


def test_a_shared_relation_predicts_the_other_type_as_well_as_its_own_model():
    a = population(300, centre=np.array([3, 13, 16, -8, 59, 0]), seed=1)
    b = population(300, centre=np.array([5, 7, 23, 26, 59, 0]), seed=2)  # other ranges, same law
    ct = study(a, b)
    for src in ("mcpherson", "double_wishbone"):
        r = row(ct, src)
        assert r.r2_out > 0.95 and r.r2_out == pytest.approx(r.cv_r2_own, abs=0.02)
        # the mean error is the coefficients' estimation error (5 N / sqrt(300) per unit of factor)
        # carried over the shift of the centres (|shift| ~ 35 units): one sigma ~ 10 N, allow 4
        assert abs(r.bias) < 4 * 5 / np.sqrt(300) * np.linalg.norm([2, -6, 7, 34])
    assert set(ct.verdicts[ct.verdicts.degree == 1].verdict) == {"holds"}
    p = ct.pooled[(ct.pooled.factor_set == "design") & (ct.pooled.degree == 1)].iloc[0]
    # no level difference by construction: the indicator's estimate within 4 standard errors of 0
    assert abs(p.type_double_wishbone_effect) < 4 * p.type_double_wishbone_std_error
    assert p.r2_type - p.r2_pooled < 1e-3


def test_a_level_shift_is_recovered_and_only_the_shape_transfers():
    shift = 400.0
    a = population(300, centre=np.zeros(6), seed=3)
    b = population(300, centre=np.zeros(6), level=shift, seed=4)
    ct = study(a, b)
    r = row(ct, "mcpherson")
    # the prediction is 400 N low on every row (to a few N): SS_res ~ n * 400², so R² ~ 1 - n 400² / SS_tot
    y = b["max_rack_force_N"]
    expected = 1 - len(y) * shift**2 / float(((y - y.mean()) ** 2).sum())
    assert r.r2_out == pytest.approx(expected, abs=0.1) and r.r2_out < 0
    assert r.bias == pytest.approx(-shift, abs=3.0)
    assert r.r2_out_shifted > 0.99
    assert ct.verdicts.iloc[0].verdict == "holds up to a level shift"
    p = ct.pooled.iloc[0]
    assert p.type_double_wishbone_effect == pytest.approx(shift, abs=4 * p.type_double_wishbone_std_error)


def test_a_different_relation_does_not_transfer():
    a = population(300, centre=np.zeros(6), seed=5)
    b = population(300, centre=np.zeros(6), weights=WEIGHTS[::-1] * [-1, 1, -1, 1, -1, 1], seed=6)
    ct = study(a, b)
    for src in ("mcpherson", "double_wishbone"):
        r = row(ct, src)
        assert r.r2_in > 0.99 and r.cv_r2_own > 0.99  # each type explains itself...
        assert r.r2_out < TRANSFER_R2 and r.r2_out_shifted < TRANSFER_R2  # ...but not the other
    assert ct.verdicts.iloc[0].verdict == "does not hold"
    p = ct.pooled.iloc[0]
    assert p.r2_separate > 0.99 > p.r2_type and p.p_slopes < 1e-10  # separate slopes are needed


def test_an_extra_factor_that_carries_the_difference_makes_the_relation_transfer():
    a = population(300, centre=np.zeros(6), seed=7)
    b = population(300, centre=np.zeros(6), seed=8)
    b["steering_arm_mm"] += 20  # the second type's arms are longer...
    for df in (a, b):  # ...and the force follows the arm
        df["max_rack_force_N"] += 25 * (df["steering_arm_mm"] - 130)
    ct = study(a, b)
    assert row(ct, "mcpherson", "design").r2_out < 0  # 500 N level error without the arm
    with_arm = row(ct, "mcpherson", "design+geometry")
    assert with_arm.r2_out > 0.99 and abs(with_arm.bias) < 5


def test_degree_two_uses_the_fitted_types_centres():
    # a shared quadratic law over castor ranges that do not overlap: a line fitted on one range
    # has the wrong slope on the other, the quadratic is exact on both (if its terms are centred as
    # they were fitted; centred on the other type's mean they would not be)
    a = population(300, centre=np.array([0, 0, 0, 0, 0, 0]), quadratic=200.0, noise=1.0, seed=9)
    b = population(300, centre=np.array([6, 0, 0, 0, 0, 0]), quadratic=200.0, noise=1.0, seed=10)
    ct = study(a, b)
    assert row(ct, "mcpherson", degree=1).r2_out < TRANSFER_R2
    assert row(ct, "mcpherson", degree=2).r2_out > 0.999
    assert row(ct, "double_wishbone", degree=2).r2_out > 0.999


def test_a_factor_constant_in_one_type_is_left_out_and_named():
    a = population(60, centre=np.zeros(6), seed=11)
    b = population(60, centre=np.zeros(6), seed=12)
    b["castor_deg"] = 5.0
    ct = study(a, b)
    assert "castor_deg" not in ct.factors
    assert ct.left_out["castor_deg"] == "does not vary over the double_wishbone rows"


def test_bad_arguments_say_what_is_wrong():
    a = population(60, centre=np.zeros(6))
    with pytest.raises(ProblemError, match="at least two sweep tables, got 1"):
        cross_type({"a": a})
    with pytest.raises(ProblemError, match=r"degrees must be of 1, 2, got \(4,\)"):
        study(a, a, degrees=(4,))
    with pytest.raises(ProblemError, match="double_wishbone: kpi_deg: not a column"):
        study(a, a.drop(columns="kpi_deg"))
    with pytest.raises(ProblemError, match="needs every sweep's problem"):
        study(a, a, with_model=True)


@pytest.fixture(scope="module")
def two_sweeps(tmp_path_factory):
    base = tmp_path_factory.mktemp("types")
    mp, dw = base / "mp", base / "dw"
    common = ["--design", "lhs", "--samples", "64", "--quiet"]
    assert main(["sweep", *common, "--out", str(mp)]) == 0
    assert (
        main(["sweep", str(ROOT / "problems" / "lotus_double_wishbone.toml"), *common, "--out", str(dw)]) == 0
    )
    return base, mp, dw


@pytest.mark.slow
def test_two_real_sweeps_through_the_command_line(two_sweeps, capsys):
    from sklearn.linear_model import LinearRegression

    base, mp, dw = two_sweeps
    out = base / "cross"
    assert main(["analyze", str(mp), str(dw), "--out", str(out)]) == 0
    for name in ("report.md", "report.html", "cross_type.csv", "pooled.csv", "cross_type.png"):
        assert (out / name).exists(), name
    t = pd.read_csv(out / "cross_type.csv")
    assert set(zip(t.fitted_on, t.predicts, strict=True)) == {
        ("mcpherson", "double_wishbone"), ("double_wishbone", "mcpherson")
    }  # fmt: skip
    assert set(t.factor_set) == {"design", "design+geometry"}  # gains need --with-model
    assert set(t.degree) == {1, 2}
    # a second implementation: scikit-learn's OLS on the six factors, fitted on McPherson
    a, b = pd.read_parquet(mp / "sweep.parquet"), pd.read_parquet(dw / "sweep.parquet")
    model = LinearRegression().fit(a[SIX], a["max_rack_force_N"])
    y = b["max_rack_force_N"].to_numpy()
    resid = y - model.predict(b[SIX])
    r2 = 1 - (resid**2).sum() / ((y - y.mean()) ** 2).sum()
    r = t[(t.fitted_on == "mcpherson") & (t.factor_set == "design") & (t.degree == 1)
          & (t.response == "max_rack_force_N")].iloc[0]  # fmt: skip
    assert r.r2_out == pytest.approx(r2, rel=1e-6, abs=1e-9)
    md = (out / "report.md").read_text()
    assert f"predicts the double wishbone with R² = {r.r2_out:.3f}" in md
    assert "fitted on McPherson" in md and "fitted on the double wishbone" in md
    assert "--with-model" in md  # the gains were left out, and the report says how to get them
    assert "vehicle.front_axle_mass_kg 945.0 (McPherson) against 600.0 (double wishbone)" in md


def test_with_model_adds_the_kinematic_gains(two_sweeps):
    base, mp, dw = two_sweeps
    out = base / "cross_model"
    assert main(["analyze", str(mp), str(dw), "--out", str(out), "--degree", "1", "--with-model"]) == 0
    t = pd.read_csv(out / "cross_type.csv")
    assert set(t.factor_set) == {"design", "design+geometry", "design+geometry+gains"}
    assert set(t.degree) == {1}
    rows = pd.read_csv(out / "cross_type_rows.csv")
    # camber gain at design is negative on both corners (the top of the wheel leans in, in bump)
    assert (rows["camber_gain_deg_per_mm"] < 0).all()


def test_several_directories_need_out_and_a_low_degree(two_sweeps, capsys):
    _, mp, dw = two_sweeps
    assert main(["analyze", str(mp), str(dw)]) == 2
    assert "--out: several sweep directories need --out DIR" in capsys.readouterr().err
    assert main(["analyze", str(mp), str(dw), "--out", str(mp / "x"), "--degree", "4"]) == 2
    assert "--degree: across suspension types the models are of degree 1 to 2" in capsys.readouterr().err
    assert main(["analyze", str(mp), str(mp / "none"), "--out", str(mp / "x")]) == 2
    assert "none: no sweep.parquet or sweep.csv" in capsys.readouterr().err


def test_the_same_sweep_twice_gets_no_verdict():
    """Issue 18: one sweep given under two labels compared itself with itself and got a verdict."""
    from suspopt.errors import ProblemError

    a = population(200, 0.0)
    with pytest.raises(ProblemError, match="are the same sweep"):
        cross_type({"mcpherson": a, "mcpherson (copy)": a.copy()}, responses=["max_rack_force_N"])
