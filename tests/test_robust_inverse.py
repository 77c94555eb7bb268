"""Robust inverse design: scatter requirements (sigmas, sigma_max) under hardpoint tolerances.

The statistics of the Monte Carlo checks (N normal samples of the tolerances at the solution):
a sample standard deviation of normal data has a relative standard error of 1 / sqrt(2 (N - 1))
(3.5 % for N = 400), a sample mean sigma / sqrt(N); the end of a band mean - 3 sd therefore
scatters with sigma sqrt(1 / N + 9 / (2 (N - 1))) (0.117 sigma). The checks allow 4 of these
standard errors, and each is shown to fail on the non-robust twin, whose band sticks out by
1.5 sigma.
"""

import json
import math
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from suspopt.cli import main
from suspopt.corners.hardpoints import offsets_of
from suspopt.errors import ProblemError
from suspopt.studies.optimise.inverse import inverse
from suspopt.studies.optimise.nlp import TargetNlp
from suspopt.studies.optimise.targets import load_targets, targets_from_dict
from suspopt.studies.tolerance import evaluate_offsets, load_tolerances

pytestmark = pytest.mark.slow  # IPOPT solves checked by Monte Carlo

ROOT = Path(__file__).resolve().parents[1]
TOLERANCES = ROOT / "problems" / "tolerances_example.toml"
TOL = load_tolerances(TOLERANCES)
N, SEED = 400, 1
SE_SIGMA = 1 / math.sqrt(2 * (N - 1))  # relative standard error of a sample sigma
F = "max_rack_force_N"
LOW, HIGH = 1800.0, 1980.0


def _entry(result, name=F):
    return next(e for e in result.targets if e["name"] == name)


def _solve(problem, doc, starts=2, monte_carlo=N):
    return inverse(problem, targets_from_dict(doc), starts=starts, seed=0, tolerances=TOL,
                   monte_carlo=monte_carlo, monte_carlo_seed=SEED)  # fmt: skip


@pytest.fixture(scope="module")
def band(problem):
    """The +-3 sigma band of the maximum rack force inside [1800, 1980] N, and its twin."""
    robust = _solve(problem, {"targets": {F: {"min": LOW, "max": HIGH, "sigmas": 3}}}, starts=1)
    twin = _solve(problem, {"targets": {F: {"min": LOW, "max": HIGH}}}, starts=1)
    return robust, twin


def _sigma_by_differences(problem, offsets, name=F, h=1e-3):
    """First-order sigma from central differences of the forward model (h mm on each coordinate)."""
    design = problem.with_offsets(offsets)
    names = [k for k, s in TOL.sigmas_mm.items() if s > 0]
    rows = pd.DataFrame(0.0, index=range(2 * len(names)), columns=list(offsets_of(problem.suspension)))
    for j, k in enumerate(names):
        rows.loc[2 * j, k], rows.loc[2 * j + 1, k] = h, -h
    out = evaluate_offsets(design, rows)
    assert out["converged"].all()
    v = out[name].to_numpy(float)
    grad = (v[0::2] - v[1::2]) / (2 * h)
    return math.sqrt(sum((g * TOL.sigmas_mm[k]) ** 2 for g, k in zip(grad, names, strict=True)))


def test_band_inside_its_range_checked_by_monte_carlo(band, problem):
    robust, _ = band
    assert robust.status == "solved" and robust.agree
    e = _entry(robust)
    q, s = e["achieved"], e["sigma"]
    # first order: the band is inside, and the design moved just far enough (its lower end binds)
    assert LOW <= q - 3 * s and q + 3 * s <= HIGH
    assert q - 3 * s == pytest.approx(LOW, abs=1e-4)
    assert e["band"] == pytest.approx([q - 3 * s, q + 3 * s], rel=1e-15) and e["band_inside"] and e["met"]
    # the optimiser's sigma (envelope theorem, AD) is that of the tolerance analysis (nested
    # rootfinder) and of central differences of the forward model
    assert e["sigma_optimiser"] == pytest.approx(s, rel=1e-6)
    assert _sigma_by_differences(problem, robust.offsets_mm) == pytest.approx(s, rel=1e-4)
    # Monte Carlo at the solution: N samples, none failed
    mc = robust.scatter["monte_carlo"]
    assert (mc["samples"], mc["seed"], mc["failed"]) == (N, SEED, 0)
    assert abs(e["sigma_monte_carlo"] / s - 1) <= 4 * SE_SIGMA
    se_end = s * math.sqrt(1 / N + 9 * SE_SIGMA**2)
    assert e["mean_monte_carlo"] - 3 * e["sigma_monte_carlo"] >= LOW - 4 * se_end
    assert e["mean_monte_carlo"] + 3 * e["sigma_monte_carlo"] <= HIGH + 4 * se_end
    # samples below the range: 0.135 % of N = 0.54 expected at a 3 sigma edge; 5 or more has a
    # Poisson probability of 3e-4
    assert (1 - e["inside_share_monte_carlo"]) * N <= 4


def test_the_non_robust_twin_keeps_the_base_design_whose_band_sticks_out(band):
    robust, twin = band
    # the twin's range is met by the base design itself, which it returns unchanged
    assert twin.status == "solved" and set(twin.offsets_mm.values()) == {0.0}
    assert "band" not in _entry(twin)
    t, r = _entry(twin), _entry(robust)
    assert LOW <= t["achieved"] <= HIGH
    assert t["achieved"] - 3 * t["sigma"] < LOW - 1.0 * t["sigma"]  # 1.5 sigma below, first order
    # the same Monte Carlo checks as the robust design's, failing: they can fail
    se_end = t["sigma"] * math.sqrt(1 / N + 9 * SE_SIGMA**2)
    assert t["mean_monte_carlo"] - 3 * t["sigma_monte_carlo"] < LOW - 4 * se_end
    assert twin.scatter["monte_carlo"]["samples"] == N
    # its samples below 1800 N: more than the 4 the robust design's check allows
    assert (1 - t["inside_share_monte_carlo"]) * N > 4
    # the robust design meets its band by moving the force up, its sigma about the twin's
    assert r["achieved"] > t["achieved"] + 1.0 * t["sigma"]
    assert r["sigma"] == pytest.approx(t["sigma"], rel=0.05)


def test_a_sigma_cap_lowers_the_scatter_below_the_twins(problem):
    cap = 27.3
    # common random numbers: the ratio of the sample sigmas needs fewer samples than each
    robust = _solve(problem, {"targets": {F: {"value": 1900, "sigma_max": cap}}}, monte_carlo=200)
    twin = _solve(problem, {"targets": {F: 1900}}, monte_carlo=200)
    assert robust.status == twin.status == "solved" and robust.agree
    r, t = _entry(robust), _entry(twin)
    for e in (r, t):
        assert e["achieved"] == pytest.approx(1900, rel=1e-3)
    assert t["sigma"] > cap  # the cap is what moved the design
    assert r["sigma"] <= cap * (1 + 1e-6) and r["sigma_met"]
    assert r["sigma_optimiser"] == pytest.approx(r["sigma"], rel=1e-6)
    # Monte Carlo with the same samples at both designs: the robust one scatters less, by the
    # first-order ratio
    assert r["sigma_monte_carlo"] < t["sigma_monte_carlo"]
    assert r["sigma_monte_carlo"] / t["sigma_monte_carlo"] == pytest.approx(r["sigma"] / t["sigma"], abs=0.01)
    assert robust.scatter["monte_carlo"]["failed"] == twin.scatter["monte_carlo"]["failed"] == 0


@pytest.mark.parametrize("design", [{}, {"h3_dx_mm": -4.0, "h4_dy_mm": 3.0, "h8_dx_mm": 5.0}])
def test_nlp_sigma_of_the_maximums_ay_and_slip(problem, design):
    # the NLP's -g_p / g_ay and alpha_p + alpha_ay ay*_p at a stationary point (the forward
    # model's maximum) against the tolerance analysis (nested rootfinder, implicit function
    # theorem) and central differences of the forward model
    goals = {"constraints": {"ay_at_max_mps2": {"sigma_max": 1.0}, "slip_at_max_deg": {"sigma_max": 1.0}},
             "targets": {F: {"min": 1000, "sigmas": 3}}}  # fmt: skip
    nlp = TargetNlp(problem, targets_from_dict(goals), "iso", 10, tolerances=TOL)
    z = np.array([design.get(k, 0.0) for k in nlp.names]) / nlp.scale
    fwd = nlp.forward(z)[0]
    x = nlp.start_vector(z, fwd["values"]["ay_at_max_mps2"], False)
    got = nlp.optimiser_sigmas(x, at_end=False)
    for name in (F, "ay_at_max_mps2", "slip_at_max_deg"):
        assert got[name] == pytest.approx(fwd["sigma"][name], rel=1e-6), name
        assert got[name] == pytest.approx(_sigma_by_differences(problem, nlp.offsets(z), name), rel=1e-4)
    # the end-of-grid form: ay* is held at ay_max, so only its round-off floor is left
    assert nlp.optimiser_sigmas(x, at_end=True)["ay_at_max_mps2"] < 1e-9


def test_maximum_at_the_end_of_the_grid(problem):
    # ay_max below the peak: the maximum is F(ay_max), its ay does not scatter, and the NLP's
    # gate sets day*/dp to 0 (the interior formula would give a sigma the forward check rejects)
    short = replace(problem, load_case=replace(problem.load_case, ay_max_mps2=6.5),
                    performance=replace(problem.performance, drop_window_mps2=(6.0, 6.5)))  # fmt: skip
    doc = {
        "targets": {F: {"value": 1800, "sigma_max": 40}},
        "constraints": {"ay_at_max_mps2": {"sigma_max": 0.01}},
    }
    result = _solve(short, doc, starts=1, monte_carlo=0)
    assert result.status == "solved" and result.agree
    assert result.scatter["maximum_at_ay_max"] and "monte_carlo" not in result.scatter
    runs = [s for s in result.starts + result.smallest_change if s["accepted"]]
    assert runs and all(s["maximum"] == "at ay_max" for s in runs)
    ay, f = _entry(result, "ay_at_max_mps2"), _entry(result)
    assert ay["sigma"] == 0.0 and ay["sigma_optimiser"] < 1e-9 and ay["sigma_monte_carlo"] is None
    assert f["sigma_optimiser"] == pytest.approx(f["sigma"], rel=1e-6)
    assert _sigma_by_differences(short, result.offsets_mm) == pytest.approx(f["sigma"], rel=1e-4)


# ----------------------------------------------------------------------------------------------
# inputs


@pytest.mark.parametrize(
    "spec,message",
    [
        ({"targets": {F: {"value": 1900, "sigmas": 3}}},
         "targets.max_rack_force_N.sigmas: a band of sigmas standard deviations needs a range "
         "{min = ..., max = ..., sigmas = ...}; a value target takes sigma_max"),
        ({"targets": {F: {"sigmas": 3}}},
         "targets.max_rack_force_N.sigmas: a band of sigmas standard deviations needs a min or a max"),
        ({"targets": {F: {"min": 1800, "sigmas": 0}}}, "targets.max_rack_force_N.sigmas: must be > 0, got 0"),
        ({"targets": {F: {"min": 1800, "sigmas": "3"}}},
         "targets.max_rack_force_N.sigmas: must be a finite number, got '3'"),
        ({"targets": {F: {"min": 1800, "sigmas": True}}},
         "targets.max_rack_force_N.sigmas: must be a finite number, got True"),
        ({"targets": {F: {"value": 1900, "sigma_max": -1}}},
         "targets.max_rack_force_N.sigma_max: must be > 0, got -1"),
        ({"targets": {F: {"min": 1800, "sigma": 3}}},
         "targets.max_rack_force_N: unknown key 'sigma' (expected value, weight, min, max); did you mean "
         "'sigmas'?; a scatter requirement takes sigmas (with a range) or sigma_max"),
        ({"targets": {F: {"value": 1900, "sigma_mx": 3}}},
         "targets.max_rack_force_N: a value target takes only value and weight, not 'sigma_mx'; did you "
         "mean 'sigma_max'? (and sigma_max, a scatter requirement)"),
        ({"targets": {F: 1900}, "constraints": {"kpi_deg": {"sigmas": 3}}},
         "constraints.kpi_deg: give at least one of min, max for the band of sigmas"),
        ({"targets": {F: 1900}, "constraints": {"kpi_deg": {"max": 13, "sigma_max": float("inf")}}},
         "constraints.kpi_deg.sigma_max: must be a finite number, got inf"),
    ],
)  # fmt: skip
def test_bad_scatter_requirements(spec, message):
    with pytest.raises(ProblemError) as err:
        targets_from_dict(spec, "t.toml")
    assert str(err.value) == f"t.toml: {message}"


def test_scatter_requirements_parse():
    t = targets_from_dict({"targets": {F: {"min": 1800, "max": 1950, "sigmas": 3},
                                       "kpi_deg": {"value": 13, "weight": 2, "sigma_max": 0.05},
                                       "castor_deg": {"sigma_max": 0.1}},
                           "constraints": {"scrub_radius_mm": {"sigma_max": 1.0}}})  # fmt: skip
    f, kpi, castor = t.targets
    assert (f.low, f.high, f.sigmas, f.sigma_max) == (1800, 1950, 3, None)
    assert (kpi.value, kpi.weight, kpi.sigma_max, kpi.sigmas) == (13, 2, 0.05, None)
    assert (castor.low, castor.high, castor.value, castor.sigma_max) == (None, None, None, 0.1)
    assert [g.name for g in t.robust] == [F, "kpi_deg", "castor_deg", "scrub_radius_mm"]
    example = load_targets(ROOT / "problems" / "targets_robust.toml")
    assert {g.name for g in example.robust} == {F, "on_centre_rate_N_per_deg", "kpi_deg"}
    plain = load_targets(ROOT / "problems" / "targets_example.toml")
    assert plain.robust == ()


def test_scatter_requirement_needs_tolerances(problem, tmp_path, capsys, monkeypatch):
    import importlib

    def refuse(*args, **kwargs):
        raise AssertionError("the computation started before the options were checked")

    path = tmp_path / "t.toml"
    path.write_text("[targets]\nmax_rack_force_N = { value = 1900, sigma_max = 15 }\n")
    want = (
        f"{path}: targets.max_rack_force_N.sigma_max is a scatter requirement, which needs hardpoint "
        "tolerances: give --tolerances T.toml (the format of problems/tolerances_example.toml)"
    )
    with pytest.raises(ProblemError) as err:
        inverse(problem, load_targets(path))
    assert str(err.value) == want
    monkeypatch.setattr(importlib.import_module("suspopt.studies.optimise.inverse"), "inverse", refuse)
    assert main(["inverse", "--targets", str(path), "--out", str(tmp_path / "o")]) == 2
    assert capsys.readouterr().err == f"error: {want}\n"
    for n, why in (("1", "one sample has no standard deviation; give 0 or at least 2, got 1"),
                   ("-3", "must be an integer in 0..1000000, got -3")):  # fmt: skip
        code = main(["inverse", "--targets", str(path), "--tolerances", str(TOLERANCES), "--monte-carlo", n,
                     "--out", str(tmp_path / "o")])  # fmt: skip
        assert code == 2
        assert capsys.readouterr().err == f"error: --monte-carlo: {why}\n"
    bad = tmp_path / "tol.toml"
    bad.write_text("[tolerances]\nh9 = 1\n")
    assert (
        main(["inverse", "--targets", str(path), "--tolerances", str(bad), "--out", str(tmp_path / "o")]) == 2
    )
    assert capsys.readouterr().err.startswith(f"error: {bad}: tolerances.h9: 'h9' is not a point")
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    "n,why",
    [(1, "one sample has no standard deviation"), (-1, "must be an integer in 0..1000000, got -1"),
     (True, "must be an integer in 0..1000000, got True"), (2.5, "got 2.5"), (10**6 + 1, "got 1000001")],
)  # fmt: skip
def test_monte_carlo_count_in_python(problem, n, why):
    t = targets_from_dict({"targets": {"kpi_deg": {"min": 12, "sigmas": 3}}})
    with pytest.raises(ProblemError, match=rf"^monte_carlo: .*{why}"):
        inverse(problem, t, tolerances=TOL, monte_carlo=n)


def test_cli_reports_the_scatter(tmp_path, capsys):
    # the base design meets this band, so no IPOPT run: the report is what is tested
    path = tmp_path / "t.toml"
    path.write_text("[targets]\nkpi_deg = { min = 12.5, max = 13.5, sigmas = 3 }\n"
                    "[constraints]\ncastor_deg = { max = 4 }\n")  # fmt: skip
    out = tmp_path / "o"
    code = main(["inverse", "--targets", str(path), "--tolerances", str(TOLERANCES), "--starts", "2",
                 "--monte-carlo", "60", "--out", str(out)])  # fmt: skip
    assert code == 0
    text = capsys.readouterr().out
    row = r"  target     kpi_deg {22}want 12\.5\.\.13\.5 deg \+-3 sigma +got 13\.0343      met"
    assert re.search(row, text)
    assert (
        f"scatter under {TOLERANCES}: sigma first order, Monte Carlo (60 samples, seed 0, 0 failed)" in text
    )
    doc = json.loads((out / "inverse.json").read_text())
    kpi, castor = doc["targets"]
    assert kpi["band_inside"] and kpi["band"] == pytest.approx(
        [kpi["achieved"] - 3 * kpi["sigma"], kpi["achieved"] + 3 * kpi["sigma"]], rel=1e-15
    )
    assert f"kpi_deg                      sigma {kpi['sigma']:.4f}  MC mean" in text
    # every goal has its sigma, the plain constraint too, and the summary the whole table
    assert castor["sigma"] == doc["scatter"]["first_order"]["castor_deg"] > 0 and "band" not in castor
    assert doc["scatter"]["monte_carlo"]["samples"] == 60
    assert doc["scatter"]["sigmas_mm"]["h4_dz_mm"] == 1.0 and doc["scatter"]["sigmas_mm"]["h3_dx_mm"] == 0.3
    assert np.isclose(doc["scatter"]["monte_carlo"]["sigma_relative_standard_error"], 1 / math.sqrt(118))
