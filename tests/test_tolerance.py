"""Tolerance analysis: the tolerances file, the AD Jacobian, first-order sigma against Monte Carlo."""

import json
import math

import numpy as np
import pytest

from suspopt import ProblemError, load_problem
from suspopt.cli import main
from suspopt.corners.hardpoints import ALL_OFFSETS, offsets_of
from suspopt.studies.tolerance import (
    QUANTITIES,
    as_tolerances,
    evaluate_offsets,
    linearise,
    load_tolerances,
    tolerance,
    tolerances_from_dict,
)

# ----------------------------------------------------------------------------------------------
# the tolerances file


def test_precedence_coordinate_over_point_over_default():
    tol = tolerances_from_dict({"tolerances": {"default_sigma_mm": 0.5, "h3": 0.3, "h3_dz_mm": 1.0}})
    assert list(tol.sigmas_mm) == list(ALL_OFFSETS)
    assert tol.sigmas_mm["h3_dx_mm"] == tol.sigmas_mm["h3_dy_mm"] == 0.3
    assert tol.sigmas_mm["h3_dz_mm"] == 1.0
    assert tol.sigmas_mm["h1_dx_mm"] == tol.sigmas_mm["h8_dz_mm"] == 0.5


def test_no_default_means_only_named_coordinates_scatter():
    tol = tolerances_from_dict({"tolerances": {"h4_dz_mm": 1.0}})
    assert sum(v > 0 for v in tol.sigmas_mm.values()) == 1


def test_example_file_reads(tmp_path):
    tol = load_tolerances("problems/tolerances_example.toml")
    assert tol.sigmas_mm["h4_dz_mm"] == 1.0 and tol.sigmas_mm["h3_dy_mm"] == 0.3
    assert tol.sigmas_mm["h6_dx_mm"] == 0.5


@pytest.mark.parametrize(
    ("table", "message"),
    [
        ({"h9": 0.3}, "t.toml: tolerances.h9: 'h9' is not a point of this McPherson corner"),
        (
            {"h3_dw_mm": 0.3},
            "t.toml: tolerances.h3_dw_mm: 'h3_dw_mm' is not a point of this McPherson corner",
        ),
        ({"lower_ball_joint": 0.3}, "t.toml: tolerances.lower_ball_joint: 'lower_ball_joint' is not a point"),
        ({"h3": -0.1}, "t.toml: tolerances.h3: a standard deviation cannot be negative, got -0.1 mm"),
        (
            {"default_sigma_mm": -1},
            "t.toml: tolerances.default_sigma_mm: a standard deviation cannot be negative",
        ),
        ({"h4_dz_mm": "1"}, "t.toml: tolerances.h4_dz_mm: must be a finite number of millimetres, got '1'"),
        ({"h4_dz_mm": True}, "t.toml: tolerances.h4_dz_mm: must be a finite number of millimetres, got True"),
        ({"h4_dz_mm": math.nan}, "t.toml: tolerances.h4_dz_mm: must be a finite number of millimetres"),
    ],
)
def test_bad_entries_name_file_and_key(table, message):
    with pytest.raises(ProblemError) as err:
        tolerances_from_dict({"tolerances": table}, "mcpherson", "t.toml")
    assert str(err.value).startswith(message)


def test_bad_files(tmp_path):
    bad = tmp_path / "t.toml"
    bad.write_text("[tolerance]\nh3 = 1\n")
    with pytest.raises(ProblemError, match=r"t.toml: tolerance: unknown table"):
        load_tolerances(bad)
    bad.write_text("h3 = 1\n")
    with pytest.raises(ProblemError, match=r"t.toml: h3: unknown table"):
        load_tolerances(bad)
    bad.write_text("[tolerances\n")
    with pytest.raises(ProblemError, match=r"t.toml: not valid TOML"):
        load_tolerances(bad)
    with pytest.raises(ProblemError, match=r"missing.toml: no such file"):
        load_tolerances(tmp_path / "missing.toml")


def test_double_wishbone_points():
    tol = tolerances_from_dict({"tolerances": {"lower_ball_joint": 0.2}}, "double_wishbone")
    assert list(tol.sigmas_mm) == list(offsets_of("double_wishbone"))
    assert tol.sigmas_mm["lower_ball_joint_dz_mm"] == 0.2 and tol.sigmas_mm["spindle_dx_mm"] == 0.0
    with pytest.raises(ProblemError, match="'h3' is not a point of this double wishbone corner"):
        tolerances_from_dict({"tolerances": {"h3": 0.2}}, "double_wishbone")


# ----------------------------------------------------------------------------------------------
# the Jacobian


@pytest.fixture(scope="module")
def lin(problem):
    return linearise(problem)


def test_linearisation_is_at_the_forward_model(lin, problem):
    from suspopt import evaluate
    from suspopt.core import maths as m
    from suspopt.corners.hardpoints import flat_m
    from suspopt.model.engine import engine_for
    from suspopt.studies.optimise.targets import QUANTITIES
    from suspopt.studies.tolerance import _chain

    assert lin.agree and not lin.at_end
    fwd = evaluate(problem)
    forward = {**fwd.design_factors, **fwd.performance}
    for k, v in forward.items():  # the nominal is the forward row, under the right names
        assert lin.nominal[k] == pytest.approx(v, rel=1e-12, abs=1e-12)
    # the differentiated chain (its own rootfinders, not the forward model's) has the same values
    chain = _chain(engine_for(problem), "iso", False)
    q = m.to_numpy(chain(flat_m(problem.hardpoints_mm), forward["ay_at_max_mps2"])[0]).ravel()
    for k, v in zip(QUANTITIES, q, strict=True):
        assert v == pytest.approx(forward[k], rel=1e-12, abs=1e-12), k


COORDS = ("h3_dx_mm", "h4_dz_mm", "h6_dy_mm", "h7_dx_mm", "h8_dx_mm")


def test_jacobian_matches_central_differences_of_the_forward_model(lin, problem):
    """Central differences of the batch forward model (evaluate_offsets) at +-h.

    h = 0.02 mm: the truncation error h² f'''/6 is below 1e-6 of the derivative for curvatures of
    the size seen in the Monte Carlo (first-order and sampled sigma agree to 4e-4 at 0.1 mm),
    and the forward model's own precision (kinematics to 1e-12 m, ay* to 1e-12 relative) gives a
    round-off below 1e-8 of |F| / h. So 1e-5 relative plus a small absolute floor.
    """
    import pandas as pd

    h = 0.02
    table = pd.DataFrame(
        [{c: (s * h if c == name else 0.0) for c in COORDS} for name in COORDS for s in (1, -1)]
    )
    rows = evaluate_offsets(problem, table)
    assert rows["converged"].all()
    for i, name in enumerate(COORDS):
        up, down = rows.iloc[2 * i], rows.iloc[2 * i + 1]
        for q in QUANTITIES:
            fd = (float(up[q]) - float(down[q])) / (2 * h)
            ad = lin.jacobian_per_mm.loc[q, name]
            size = max(abs(lin.nominal[q]), 1.0)
            assert ad == pytest.approx(fd, rel=1e-5, abs=1e-7 * size), (q, name)


def test_castor_and_kpi_depend_only_on_the_steering_axis(lin):
    """The McPherson steering axis is the line h3-h4: no other point moves castor or KPI."""
    for q in ("castor_deg", "kpi_deg"):
        row = lin.jacobian_per_mm.loc[q]
        for name, v in row.items():
            if name[:2] in ("h3", "h4"):
                continue
            assert v == 0.0, (q, name)
        assert np.abs(row[[c for c in row.index if c[:2] in ("h3", "h4")]]).max() > 1e-3


def test_shares_sum_to_one_and_scale_free(problem):
    r1 = tolerance(problem, 0.5)
    r2 = tolerance(problem, {"default_sigma_mm": 1.0})
    for q in QUANTITIES:
        fo1, fo2 = r1.first_order[q], r2.first_order[q]
        if fo1["sigma"] == 0:
            assert q in ("camber_deg", "toe_deg")  # set by the problem's static angles
            continue
        assert sum(fo1["contributions"].values()) == pytest.approx(1.0, abs=1e-12)
        assert fo2["sigma"] == pytest.approx(2 * fo1["sigma"], rel=1e-12)
        for c, s in fo1["contributions"].items():
            assert fo2["contributions"][c] == pytest.approx(s, abs=1e-12)


def test_one_coordinate_gives_its_own_derivative(lin, problem):
    """Only h4_dz_mm at 1 mm: sigma = |dq/dh4z| x 1 mm and the whole variance is h4_dz_mm's."""
    r = tolerance(problem, {"h4_dz_mm": 1.0})
    q = "max_rack_force_N"
    assert r.first_order[q]["sigma"] == pytest.approx(abs(lin.jacobian_per_mm.loc[q, "h4_dz_mm"]), rel=1e-12)
    assert r.first_order[q]["contributions"]["h4_dz_mm"] == 1.0


# ----------------------------------------------------------------------------------------------
# first order against Monte Carlo

N_MC = 800
SIGMA_MM = 0.1


@pytest.fixture(scope="module")
def mc(problem):
    return tolerance(problem, SIGMA_MM, monte_carlo=N_MC, seed=2024)


@pytest.mark.slow  # over 3 s: the fast subset keeps to its 2 minutes
def test_monte_carlo_sigma_agrees_with_first_order(mc):
    """Sample sigma against the first-order sigma, every quantity the hardpoints move.

    Statistics: for a normal quantity the sample standard deviation of N draws has a relative
    standard error of 1/sqrt(2 (N - 1)) = 2.5 % at N = 800; a tolerance of 10 % is four standard
    errors, so a correct first-order sigma fails with probability below 1e-4 (and the seed is
    fixed). At 0.1 mm the curvature terms are below 1 % (see the paired test). A first-order sigma
    10 % off (a coordinate carrying a fifth of the variance left out, a missing rootfinder
    sensitivity, a unit slip) fails.
    """
    assert mc.failed_samples == 0
    for q in QUANTITIES:
        fo, got = mc.first_order[q]["sigma"], mc.monte_carlo[q]
        assert got["samples"] == N_MC
        if fo == 0:
            assert got["sigma"] < 1e-9 * max(1.0, abs(mc.nominal[q]))
            continue
        assert got["sigma"] / fo == pytest.approx(1.0, abs=0.10), q
        # the mean: standard error sigma / sqrt(N), four of them plus the second-order bias
        assert abs(got["mean"] - mc.nominal[q]) <= 4 * fo / math.sqrt(N_MC) + 0.01 * fo, q


def test_monte_carlo_matches_the_linear_model_sample_by_sample(mc):
    """On the same samples, q(p + d) - q(p) against J d: the sampling noise cancels.

    The ratio of their sample standard deviations is 1 up to the curvature of the chain, which
    at 0.1 mm is a few 1e-4 (the largest, ay*, 4e-4); 0.2 % is the tolerance, so a Jacobian
    wrong by more than that in any direction that carries variance fails.
    """
    rows = mc.samples
    d = rows[list(mc.sigmas_mm)].to_numpy(float)
    for q in QUANTITIES:
        if mc.first_order[q]["sigma"] == 0:
            continue
        lin_pred = d @ mc.jacobian_per_mm.loc[q, list(mc.sigmas_mm)].to_numpy(float)
        got = rows[q].to_numpy(float) - mc.nominal[q]
        assert np.std(got) / np.std(lin_pred) == pytest.approx(1.0, abs=0.002), q
        assert np.corrcoef(got, lin_pred)[0, 1] > 0.999, q


# ----------------------------------------------------------------------------------------------
# the command


def test_cli_writes_json_and_tornado(tmp_path, capsys):
    out = tmp_path / "tol"
    code = main(["tolerance", "--tolerances", "problems/tolerances_example.toml", "--monte-carlo", "8",
                 "--out", str(out)])  # fmt: skip
    assert code == 0
    doc = json.loads((out / "tolerance.json").read_text())
    assert set(doc["nominal"]) == set(QUANTITIES) == set(doc["first_order"]) == set(doc["monte_carlo"])
    contributions = doc["first_order"]["max_rack_force_N"]["contributions"]
    assert set(contributions) == set(ALL_OFFSETS)
    assert (out / "tornado.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    printed = capsys.readouterr().out
    assert "max_rack_force_N" in printed and "Monte Carlo: 8 samples, seed 0, 0 failed" in printed


def test_cli_bad_input(tmp_path, capsys):
    assert main(["tolerance", "--out", str(tmp_path)]) == 2
    assert "--tolerances: a tolerances file is required" in capsys.readouterr().err
    bad = tmp_path / "t.toml"
    bad.write_text("[tolerances]\nh3 = -1\n")
    assert main(["tolerance", "--tolerances", str(bad), "--out", str(tmp_path)]) == 2
    assert f"{bad}: tolerances.h3: a standard deviation cannot be negative" in capsys.readouterr().err
    assert main(["tolerance", "--tolerances", "problems/tolerances_example.toml", "--monte-carlo", "1",
                 "--out", str(tmp_path)]) == 2  # fmt: skip


def test_python_api_sigma_forms(problem):
    with pytest.raises(ProblemError, match="monte_carlo: one sample has no standard deviation"):
        tolerance(problem, 0.5, monte_carlo=1)
    with pytest.raises(ProblemError, match="sigmas: expected a number of mm"):
        as_tolerances("0.5", "mcpherson")


def test_double_wishbone_first_order():
    dw = load_problem("problems/lotus_double_wishbone.toml")
    r = tolerance(dw, 0.5)
    assert r.agree and set(r.first_order["max_rack_force_N"]["contributions"]) == set(
        offsets_of(dw.suspension)
    )
