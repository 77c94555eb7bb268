"""Bushing rates as design variables and tolerances (docs/model.md §12.8): the design vector, the
graph against problems with their bushings scaled, the Jacobian's rate columns, the scatter, the
inverse design on rates only, and the messages for bad names and bounds."""

from __future__ import annotations

import math
import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import suspopt
from suspopt.cli.common import offset_problem, parse_offsets
from suspopt.core import maths as m
from suspopt.corners.compliance import Bushing, CompliantCorner
from suspopt.corners.hardpoints import flat_m
from suspopt.errors import ProblemError
from suspopt.io.problem import problem_from_dict
from suspopt.model.axle import AxleGraph
from suspopt.studies.optimise.inverse import inverse
from suspopt.studies.optimise.targets import targets_from_dict
from suspopt.studies.tolerance import linearise, tolerance, tolerances_from_dict
from tests.test_compliance import DW_BUSHINGS, central_difference

ROOT = Path(__file__).resolve().parents[1]
BUSHED = ROOT / "problems" / "thesis_mcpherson_bushings.toml"
LOTUS = ROOT / "problems" / "lotus_double_wishbone.toml"
VEHICLE = ROOT / "problems" / "thesis_vehicle.toml"
# a change of several rates at once: stiffer, softer, both of a bushing, one of another
CHANGES = {"h1_radial_pct": 40.0, "h1_axial_pct": -30.0, "h2_radial_pct": 20.0, "h4_radial_pct": 150.0,
           "h7_axial_pct": -50.0}  # fmt: skip
FIXED = {f"{h}_d{c}_mm": [0.0, 0.0] for h, cs in (("h3", "xyz"), ("h4", "xyz"), ("h8", "xy")) for c in cs}


@pytest.fixture(scope="module")
def bushed():
    return suspopt.load_problem(BUSHED)


def by_hand(problem, changes):
    """The problem with its bushings' rates changed by ``changes`` [%], written out rate by rate."""
    out = []
    for b in problem.bushings:
        radial = b.radial_N_per_mm * (1 + changes.get(f"{b.joint}_radial_pct", 0.0) / 100)
        axial = b.axial_N_per_mm * (1 + changes.get(f"{b.joint}_axial_pct", 0.0) / 100)
        out.append(Bushing(b.joint, radial, axial, b.axis))
    return replace(problem, bushings=tuple(out))


def test_without_bushings_the_design_vector_is_the_hardpoints():
    """No bushings: no rate names, the
    design vector is flat_m bit for bit and the graph's input is the 3 x points coordinates."""
    for problem in (suspopt.load_problem(), suspopt.load_problem(LOTUS)):
        assert problem.rate_names() == ()
        assert np.array_equal(problem.design_vector(), flat_m(problem.hardpoints_mm))
        moved = problem.design_vector({"h3_dz_mm": 5.0} if problem.suspension == "mcpherson"
                                      else {"lower_ball_joint_dz_mm": 5.0})  # fmt: skip
        assert np.array_equal(moved, flat_m(problem.with_offsets(
            {"h3_dz_mm": 5.0} if problem.suspension == "mcpherson" else {"lower_ball_joint_dz_mm": 5.0}
        ).hardpoints_mm))  # fmt: skip
        assert AxleGraph(problem).n_hp == len(flat_m(problem.hardpoints_mm))


def test_the_design_vector_holds_one_factor_per_rate(bushed):
    names = bushed.rate_names()
    assert names == ("h1_radial_pct", "h1_axial_pct", "h2_radial_pct", "h2_axial_pct", "h4_radial_pct",
                     "h4_axial_pct", "h7_radial_pct", "h7_axial_pct")  # fmt: skip
    hp = bushed.design_vector(CHANGES)
    assert len(hp) == 24 + 8 == AxleGraph(bushed).n_hp
    assert np.array_equal(hp[:24], flat_m(bushed.hardpoints_mm))
    assert hp[24:] == pytest.approx([1.4, 0.7, 1.2, 1.0, 2.5, 1.0, 1.0, 0.5], rel=1e-15)


@pytest.mark.parametrize("kind", ["mcpherson", "double_wishbone"])
def test_factors_scale_each_coordinate_rate(bushed, kind):
    """A corner's coordinate rates at factors f are those of its bushings scaled by f; a wishbone's
    shared axial coordinate has k_ax,front f_front + k_ax,rear f_rear [N/m]."""
    problem = bushed if kind == "mcpherson" else replace(suspopt.load_problem(LOTUS), bushings=DW_BUSHINGS)
    corner = AxleGraph(replace(problem, bushings=())).corner
    factors = np.linspace(0.5, 2.0, 2 * len(problem.bushings))
    changes = {n: 100 * (f - 1) for n, f in zip(problem.rate_names(), factors, strict=True)}
    with_factors = CompliantCorner(corner, problem.bushings, factors).coordinates
    scaled = CompliantCorner(corner, by_hand(problem, changes).bushings).coordinates
    assert [c[0] for c in with_factors] == [c[0] for c in scaled]
    for (name, k, _), (_, k_scaled, _) in zip(with_factors, scaled, strict=True):
        assert k == pytest.approx(k_scaled, rel=1e-14), name
    front, rear = problem.bushings[0], problem.bushings[1]
    shared = dict((c[0], c[1]) for c in with_factors)["_".join((front.joint, rear.joint)) + "_axial"]
    hand = 1e3 * (front.axial_N_per_mm * factors[1] + rear.axial_N_per_mm * factors[3])
    assert shared == pytest.approx(hand, rel=1e-14)


def test_the_graph_at_factors_is_the_problem_with_its_bushings_scaled(bushed):
    """evaluate(problem, rate changes) runs the problem's graph at the factor vector; the problem
    with its bushings scaled by hand, evaluated on its own graph (factors 1), gives the same curve
    and performance to 1e-12 relative; and the change is not nil."""
    on_graph = suspopt.evaluate(bushed, CHANGES)
    own = by_hand(bushed, CHANGES)
    alone = suspopt.evaluate(own)
    assert np.all(own.design_vector()[24:] == 1.0)
    assert on_graph.converged and alone.converged
    for k, v in alone.performance.items():
        assert on_graph.performance[k] == pytest.approx(v, rel=1e-12, abs=1e-12), k
    for col in ("rack_force_N", "slip_deg", "travel_outer_mm", "strut_outer_mm"):
        np.testing.assert_allclose(on_graph.curve[col], alone.curve[col], rtol=1e-12, atol=1e-12,
                                   err_msg=col)  # fmt: skip
    base = suspopt.evaluate(bushed).performance["max_rack_force_N"]
    assert abs(on_graph.performance["max_rack_force_N"] - base) > 0.1  # N
    assert suspopt.evaluate(bushed.with_offsets(CHANGES)).performance == alone.performance


@pytest.mark.slow  # over 3 s: the fast subset keeps to its 2 minutes
def test_rate_columns_are_central_differences_of_the_forward_model(bushed):
    """The Jacobian's rate columns [per %] by AD through the compliant rootfinder and the nested
    maximum equal central differences (+-0.1 %) of problems with that rate scaled, each evaluated on
    its own, to 1e-5; a rate moves no design factor (those are geometry) at all."""
    lin = linearise(bushed)
    assert lin.agree
    jac = lin.jacobian_per_mm
    assert list(jac.columns[-8:]) == list(bushed.rate_names())
    step = 0.1
    quantities = ("max_rack_force_N", "ay_at_max_mps2", "on_centre_rate_N_per_mps2")
    for name in ("h1_radial_pct", "h2_radial_pct", "h4_axial_pct", "h7_axial_pct"):
        up = suspopt.evaluate(by_hand(bushed, {name: step})).performance
        down = suspopt.evaluate(by_hand(bushed, {name: -step})).performance
        for q in quantities:
            diff = (up[q] - down[q]) / (2 * step)
            floor = 1e-9 * abs(lin.nominal[q])
            assert jac.loc[q, name] == pytest.approx(diff, rel=1e-5, abs=floor), (name, q)
        assert abs(jac.loc["max_rack_force_N", name]) > 1e-3  # N per %: the rate matters
        assert (jac.loc[["castor_deg", "kpi_deg", "scrub_radius_mm"], name] == 0).all()


@pytest.mark.slow
def test_first_order_sigma_of_rates_against_a_monte_carlo(bushed):
    """Rate-only tolerances (10 % on three rates, no coordinate scatter): the first-order sigma of
    the maximum rack force against the sample sigma of 400 normal samples. The sample sigma's own
    standard error is sigma / sqrt(2 (n - 1)) = 3.5 %; they must agree within four of it (14 %)."""
    tol = tolerances_from_dict(
        {"tolerances": {"h1_radial_pct": 10.0, "h2_radial_pct": 10.0, "h7_axial_pct": 10.0}}, bushed
    )
    assert set(tol.sigmas_mm.values()) == {0.0}
    n = 400
    result = tolerance(bushed, tol, monte_carlo=n, seed=3)
    fo = result.first_order["max_rack_force_N"]
    assert fo["sigma"] > 0.1  # N
    shares = fo["contributions"]
    assert sum(shares[k] for k in ("h1_radial_pct", "h2_radial_pct", "h7_axial_pct")) == pytest.approx(1.0)
    assert result.failed_samples == 0
    mc = result.monte_carlo["max_rack_force_N"]
    assert mc["samples"] == n
    assert mc["sigma"] / fo["sigma"] == pytest.approx(1.0, abs=4 / math.sqrt(2 * (n - 1)))
    assert "h1_radial_pct" in result.table() or "h7_axial_pct" in result.table()
    assert result.to_dict()["sigmas_pct"]["h1_radial_pct"] == 10.0


def test_inverse_on_rates_only_reaches_a_force_between_rigid_and_compliant(bushed):
    """The compliant axle's maximum rack force lies above the rigid one's; stiffer bushings move
    it toward the rigid value, so a target between the two is reached by stiffening. With only two
    rates in the design space the inverse design meets it, and a problem with the reported rates
    [N/mm], written out by hand, gives that force on its own graph."""
    rigid = suspopt.evaluate(replace(bushed, bushings=())).performance["max_rack_force_N"]
    soft = suspopt.evaluate(bushed).performance["max_rack_force_N"]
    assert rigid < soft
    target = rigid + 0.55 * (soft - rigid)
    doc = {"targets": {"max_rack_force_N": target},
           "design_space": {**FIXED, "h1_radial_pct": [0.0, 300.0],
                            "h7_axial_pct": [0.0, 300.0]}}  # fmt: skip
    result = inverse(bushed, targets_from_dict(doc, "rates.toml"), starts=2)
    assert result.status == "solved", result.message
    assert result.agree
    assert set(result.rates) == {"h1_radial_pct", "h7_axial_pct"}
    assert result.chosen.startswith("smallest change")  # its message: the norm's mixed units named
    norm = math.hypot(*(v["change_pct"] for v in result.rates.values()))
    assert f"of the hardpoints and bushing rates found ({norm:.4g}: mm and %" in result.message
    assert all(v["change_pct"] > 0 for v in result.rates.values())  # stiffer
    assert result.achieved["max_rack_force_N"] == pytest.approx(target, rel=1e-3)
    rates = {b.joint: b for b in bushed.bushings}
    rates["h1"] = replace(rates["h1"], radial_N_per_mm=result.rates["h1_radial_pct"]["N_per_mm"])
    rates["h7"] = replace(rates["h7"], axial_N_per_mm=result.rates["h7_axial_pct"]["N_per_mm"])
    change = result.rates["h1_radial_pct"]["change_pct"]
    assert rates["h1"].radial_N_per_mm == pytest.approx(6000.0 * (1 + change / 100), rel=1e-14)
    again = suspopt.evaluate(replace(bushed, bushings=tuple(rates.values()))).performance["max_rack_force_N"]
    assert again == pytest.approx(result.achieved["max_rack_force_N"], rel=1e-9)
    assert [b.radial_N_per_mm for b in result.problem.bushings][0] == rates["h1"].radial_N_per_mm


def _message(call) -> str:
    with pytest.raises(ProblemError) as info:
        call()
    return str(info.value)


def test_bad_rate_names_and_bounds_are_named(bushed):
    thesis = suspopt.load_problem()
    space = {"targets": {"max_rack_force_N": 1850.0}}
    # a bound that takes the rate to zero, in the targets file
    bad = {**space, "design_space": {"h1_radial_pct": [-100, 20]}}
    msg = _message(lambda: targets_from_dict(bad, "t.toml"))
    assert "t.toml" in msg and "design_space.h1_radial_pct" in msg and "-100" in msg
    # a joint without a bushing: the file, the key and the rates there are
    targets = targets_from_dict({**space, "design_space": {"h5_radial_pct": [0, 20]}}, "t.toml")
    msg = _message(lambda: inverse(bushed, targets, starts=1))
    assert "t.toml" in msg and "design_space.h5_radial_pct" in msg and "h7_axial_pct" in msg
    # no bushings at all
    targets = targets_from_dict({**space, "design_space": {"h1_radial_pct": [0, 20]}}, "t.toml")
    msg = _message(lambda: inverse(thesis, targets, starts=1))
    assert "design_space.h1_radial_pct" in msg and "no bushings" in msg
    # a tolerances file
    msg = _message(lambda: tolerances_from_dict({"tolerances": {"h5_axial_pct": 5}}, bushed, "tol.toml"))
    assert "tol.toml" in msg and "tolerances.h5_axial_pct" in msg and "h1_radial_pct" in msg
    msg = _message(lambda: tolerances_from_dict({"tolerances": {"h1_axial_pct": -5}}, bushed, "tol.toml"))
    assert "tolerances.h1_axial_pct" in msg
    # --offset
    msg = _message(lambda: parse_offsets(["h5_radial_pct=5"], bushed))
    assert msg.startswith("--offset h5_radial_pct") and "h4_axial_pct" in msg
    msg = _message(lambda: parse_offsets(["h1_radial_pct=-100"], bushed))
    assert msg.startswith("--offset h1_radial_pct") and "-100" in msg
    assert offset_problem(bushed, ["h1_radial_pct=20"]).bushings[0].radial_N_per_mm == pytest.approx(7200.0)
    # a sweep takes no rate as a factor
    from suspopt.studies.sweep.run import factors_for

    msg = _message(lambda: factors_for(bushed, ["h1_radial_pct"]))
    assert "h1_radial_pct" in msg and "bushing rate" in msg


@pytest.mark.slow  # over 3 s: the fast subset keeps to its 2 minutes
def test_a_whole_car_takes_its_front_rates():
    """A whole car's front bushings are variables too (its rear's are not, as its rear hardpoints
    are not): the graph at a factor vector solves the car of the scaled bushings (1e-12), and the
    derivative of the rack force at 4 m/s² in a factor, by AD through the car's rootfinder, equals
    central differences of the numeric solves (1e-5)."""
    from suspopt.model.vehicle import OUT, VehicleGraph

    doc = tomllib.loads(VEHICLE.read_text("utf-8"))
    doc["bushings"] = {"h1": {"radial_N_per_mm": 6000.0, "axial_N_per_mm": 1000.0},
                       "h7": {"radial_N_per_mm": 5000.0, "axial_N_per_mm": 4000.0}}  # fmt: skip
    doc["rear"]["bushings"] = {"inner_track_rod": {"radial_N_per_mm": 15000.0, "axial_N_per_mm": 7500.0}}
    car = problem_from_dict(doc, "car.toml")
    assert car.rate_names() == ("h1_radial_pct", "h1_axial_pct", "h7_radial_pct", "h7_axial_pct")
    msg = _message(lambda: car.with_offsets({"inner_track_rod_radial_pct": 10.0}))
    assert "inner_track_rod_radial_pct" in msg and "h7_axial_pct" in msg
    assert "car.toml" in msg and "rear rates are no variables" in msg  # not "no bushing at"
    case = car.load_case

    def graph(problem, factors):
        return VehicleGraph(problem.suspension, problem.tyre, problem.vehicle, case.front, case.rear,
                            case.steering, problem.static_camber_deg, problem.static_toe_deg,
                            front_bushings=problem.bushings, rate_factors=factors)  # fmt: skip

    change = {"h1_radial_pct": 40.0, "h7_axial_pct": -30.0}
    grid = np.array([0.0, 2.0, 4.0])
    at_factors = graph(car, True).solve(car.design_vector(change), grid, grip=False, performance=False)
    scaled = car.with_offsets(change)
    assert scaled.bushings[0].radial_N_per_mm == pytest.approx(8400.0)
    plain = graph(scaled, False).solve(flat_m(scaled.hardpoints_mm), grid, grip=False, performance=False)
    for key in ("rack_force_N", "sw_angle_deg", "roll_deg", "fl_steer_deg"):
        np.testing.assert_allclose(at_factors.columns[key], plain.columns[key], rtol=1e-12, atol=1e-12)
    g, hp = graph(car, True), car.design_vector()
    h = m.MX.sym("h", g.n_hp)
    z = g.design_guess(h)
    for k in range(1, 5):
        z = g.rootfinder(z, 1.0 * k, h)
    force = g.outputs(z, 4.0, h)[0][OUT.index("rack_force_N")]
    exact = m.to_numpy(m.Function("d", [h], [m.jacobian(force, h)])(hp)).ravel()
    n = len(flat_m(car.hardpoints_mm))
    def force_at_4(v):
        return g.solve(v, grid, grip=False, performance=False).columns["rack_force_N"][-1]

    for j in (n, n + 3):  # the factors of h1's radial and h7's axial rate
        assert exact[j] == pytest.approx(central_difference(force_at_4, hp, j, 1e-4), rel=1e-5)
        assert abs(exact[j]) > 0.1


def test_hardpoint_rows_take_rate_columns(bushed):
    """The Monte Carlo's rows: a rate column [%] moves only its factor, by change / 100."""
    from suspopt.studies.sweep.chunks import hardpoint_rows

    rows = hardpoint_rows(bushed, pd.DataFrame({"h3_dz_mm": [0.0, 2.0], "h4_axial_pct": [10.0, -20.0]}))
    base = bushed.design_vector()
    assert rows[0, 24 + 5] == pytest.approx(1.1) and rows[1, 24 + 5] == pytest.approx(0.8)
    assert rows[1, 8] == pytest.approx(base[8] + 2e-3)
    np.testing.assert_array_equal(np.delete(rows[0], 24 + 5), np.delete(base, 24 + 5))


@pytest.mark.slow
def test_a_robust_inverse_takes_the_rate_tolerances(bushed):
    """A band of two sigmas under 10 % rate tolerances: the NLP's first-order sigma (its variance
    function, with the rate columns) equals the tolerance analysis' at the chosen design to 1e-9,
    the band lies inside the range, and the sigma is not nil."""
    doc = {"targets": {"max_rack_force_N": {"min": 1846.0, "max": 1849.5, "sigmas": 2}},
           "design_space": {**FIXED, "h1_radial_pct": [0.0, 300.0],
                            "h7_axial_pct": [0.0, 300.0]}}  # fmt: skip
    tol = {"h1_radial_pct": 10.0, "h7_axial_pct": 10.0, "h2_radial_pct": 10.0}
    targets = targets_from_dict(doc, "robust.toml")
    result = inverse(bushed, targets, starts=2, tolerances=tol, monte_carlo=0)
    assert result.status == "solved", result.message
    e = result.targets[0]
    assert e["sigma"] > 0.1  # N
    assert e["sigma_optimiser"] == pytest.approx(e["sigma"], rel=1e-9)
    assert 1846.0 <= e["band"][0] and e["band"][1] <= 1849.5


def test_a_pareto_front_takes_rates_in_its_design_space(bushed):
    """`suspopt pareto` with two rates and one offset free: every point lists the rates' changes [%]
    inside their bounds, and its two objectives are those of the problem with its bushings scaled
    by hand and its point moved, on its own graph, to 1e-9. Stiffer h1 radial and h7 axial rates
    bring the maximum rack force toward the rigid corner's lower one (their Jacobian columns are
    negative), so the anchor of the least force holds both at their upper bound."""
    from suspopt.studies.optimise.pareto import pareto

    objectives = "max_rack_force_N:min,on_centre_rate_N_per_deg:max"
    rates = {"h1_radial_pct": [-50.0, 100.0], "h7_axial_pct": [-50.0, 100.0]}
    space = {**FIXED, "h3_dx_mm": [-5.0, 5.0], **rates}
    targets = targets_from_dict({"design_space": space}, "rates.toml", require_targets=False)
    result = pareto(bushed, objectives, targets, points=3, starts=1, seed=0)
    front = result.front()
    assert len(front) == 3
    for _, row in front.iterrows():
        changes = {k: row[k] for k in ("h1_radial_pct", "h7_axial_pct")}
        assert all(-50.0 - 1e-6 <= v <= 100.0 + 1e-6 for v in changes.values())
        alone = suspopt.evaluate(by_hand(bushed, changes), {"h3_dx_mm": row["h3_dx_mm"]}).performance
        for q in ("max_rack_force_N", "on_centre_rate_N_per_deg"):
            assert row[q] == pytest.approx(alone[q], rel=1e-9), q
    jac = linearise(bushed).jacobian_per_mm.loc["max_rack_force_N"]
    assert jac["h1_radial_pct"] < 0 and jac["h7_axial_pct"] < 0
    least = front.loc[front["max_rack_force_N"].idxmin()]
    assert least["h1_radial_pct"] == pytest.approx(100.0, abs=1e-5)
    assert least["h7_axial_pct"] == pytest.approx(100.0, abs=1e-5)


def test_a_sample_that_takes_a_rate_below_zero_is_a_failed_sample(bushed):
    """A Monte Carlo sample beyond -100 % of a rate (1 in 44 at the largest sigma, 50 %) is a
    negative stiffness: no design, though its solve closes on a number (1805 N for h1 radial at
    -110 %). It fails, naming the rate(s); the other rows keep the forward model's values."""
    from suspopt.studies.tolerance import evaluate_offsets

    samples = pd.DataFrame({"h1_radial_pct": [0.0, -110.0, -150.0, 20.0],
                            "h7_axial_pct": [0.0, 0.0, -120.0, -100.0]})  # fmt: skip
    rows = evaluate_offsets(bushed, samples)
    assert rows["converged"].tolist() == [True, False, False, False]
    assert rows["max_rack_force_N"].isna().tolist() == [False, True, True, True]
    base = suspopt.evaluate(bushed).performance["max_rack_force_N"]
    assert rows["max_rack_force_N"][0] == pytest.approx(base, rel=1e-12)
    assert "h1_radial_pct" in rows["error"][1] and "h7_axial_pct" not in rows["error"][1]
    assert "h1_radial_pct" in rows["error"][2] and "h7_axial_pct" in rows["error"][2]
    assert rows["error"][3].startswith("h7_axial_pct: a change of -100 %")


def test_a_tolerance_result_keeps_rate_changes_apart_from_offsets(bushed):
    """tolerance.json at a design with a point moved and a rate changed: the offset under
    offsets_mm, the rate's change [%] under rate_changes_pct (not listed as millimetres)."""
    result = tolerance(bushed, {"h1_radial_pct": 10.0}, offsets={"h3_dz_mm": 2.0, "h7_axial_pct": 30.0})
    doc = result.to_dict()
    assert doc["offsets_mm"] == {"h3_dz_mm": 2.0}
    assert doc["rate_changes_pct"] == {"h7_axial_pct": 30.0}
    assert doc["sigmas_pct"]["h1_radial_pct"] == 10.0


def test_tolerances_of_a_bushed_problem_serve_one_without_its_bushings(bushed):
    """Tolerances read for the bushed problem but naming no rate (its rates at sigma 0) on the rigid
    problem: the same first order and Monte Carlo as tolerances read for the rigid problem itself
    (the Monte Carlo failed on the rates' columns before); a rate with a sigma is still refused."""
    rigid = suspopt.load_problem()
    doc = {"tolerances": {"default_sigma_mm": 0.5}}
    theirs = tolerance(rigid, tolerances_from_dict(doc, bushed, "tol.toml"), monte_carlo=3, seed=1)
    own = tolerance(rigid, tolerances_from_dict(doc, rigid, "tol.toml"), monte_carlo=3, seed=1)
    assert theirs.failed_samples == 0
    assert theirs.first_order == own.first_order
    assert theirs.monte_carlo == own.monte_carlo
    with_rate = tolerances_from_dict({"tolerances": {"h1_radial_pct": 5.0}}, bushed, "tol.toml")
    msg = _message(lambda: tolerance(rigid, with_rate))
    assert "tol.toml" in msg and "h1_radial_pct" in msg and "no bushings" in msg
