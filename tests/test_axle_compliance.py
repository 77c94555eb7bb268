"""The front-axle load case with compliant corners (docs/model.md §12.5): the rigid limit, the
static state, statics against virtual work, the scaling with the rates and the derivatives."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import suspopt
from suspopt.core import maths as m
from suspopt.corners.hardpoints import flat_m
from suspopt.model.axle import POINT, AxleGraph
from tests.test_compliance import DW_BUSHINGS, central_difference

ROOT = Path(__file__).resolve().parents[1]
BUSHED = ROOT / "problems" / "thesis_mcpherson_bushings.toml"
MF61 = ROOT / "problems" / "thesis_mcpherson_mf61.toml"
LOTUS = ROOT / "problems" / "lotus_double_wishbone.toml"
COLUMNS = ("rack_force_N", "slip_deg", "travel_inner_mm", "travel_outer_mm", "fy_inner_N", "fy_outer_N",
           "mz_inner_Nm", "mz_outer_Nm", "strut_inner_mm", "strut_outer_mm")  # fmt: skip


@pytest.fixture(scope="module",
                params=["mcpherson", "mcpherson_turning", "mcpherson_mf61", "double_wishbone"])
def problem(request):
    """The thesis corner in its bushings (with the thesis tyre; with made-up torsional and conical
    rates at its wishbone pivots, which load the wishbone, not the knuckle, so statics about the
    steering axis still holds; with the MF 6.1 tyre, whose camber couples the slip root to the
    compliant poses) and the Lotus double wishbone in made-up ones."""
    if request.param == "mcpherson":
        return suspopt.load_problem(BUSHED)
    if request.param == "mcpherson_turning":
        bushed = suspopt.load_problem(BUSHED)
        turns = {"h1": (60.0, 40.0), "h2": (30.0, 20.0)}
        return replace(bushed, bushings=tuple(
            replace(b, torsional_Nm_per_deg=turns[b.joint][0], conical_Nm_per_deg=turns[b.joint][1])
            if b.joint in turns else b for b in bushed.bushings))
    if request.param == "mcpherson_mf61":
        return replace(suspopt.load_problem(MF61), bushings=suspopt.load_problem(BUSHED).bushings)
    return replace(suspopt.load_problem(LOTUS), bushings=DW_BUSHINGS)


def scaled(problem, factor):
    return replace(problem, bushings=tuple(b.scaled(factor) for b in problem.bushings))


def point(graph, hp, ay):
    return POINT.unpack(m.to_numpy(graph.point(hp, ay, 0.0)).ravel())


def test_without_bushings_the_file_evaluates_as_the_thesis_file():
    bushed = suspopt.evaluate(replace(suspopt.load_problem(BUSHED), bushings=()))
    assert bushed.performance == suspopt.evaluate(suspopt.load_problem()).performance


def test_stiff_bushings_give_the_rigid_axle(problem):
    """Rates x 1e6: the deflections shrink a million times, so every value is the rigid one to 1e-6
    of its scale; with the rates as given the corner visibly gives."""
    rigid = suspopt.evaluate(replace(problem, bushings=()))
    stiff = suspopt.evaluate(scaled(problem, 1e6))
    soft = suspopt.evaluate(problem)
    for key, value in rigid.performance.items():
        assert stiff.performance[key] == pytest.approx(value, rel=1e-6, abs=1e-6), key
    for col in COLUMNS:
        scale = np.abs(rigid.curve[col]).max()
        np.testing.assert_allclose(stiff.curve[col], rigid.curve[col], atol=1e-6 * scale, err_msg=col)
    change = abs(soft.performance["max_rack_force_N"] - rigid.performance["max_rack_force_N"])
    assert change > 1.0  # N


def test_the_change_goes_as_the_compliance(problem):
    """The change of every curve value from the rigid one is first order in 1/k: at ten and a
    hundred times the rates the change times the factor is the same (to the 3 % the second-order
    terms leave at ten times), and it is not zero."""
    variants = (replace(problem, bushings=()), scaled(problem, 10), scaled(problem, 100))
    graphs = [(AxleGraph(p), p.design_vector()) for p in variants]
    for ay in (2.0, 6.0):
        r, s10, s100 = (point(g, hp, ay) for g, hp in graphs)
        for col in ("rack_force_N", "travel_outer_mm", "strut_outer_mm"):  # the slip: the tyre's alone
            first = (s10[col] - r[col]) * 10
            assert first != 0
            assert (s100[col] - r[col]) * 100 == pytest.approx(first, rel=0.03), (ay, col)


def test_statics_about_the_steering_axis_equals_virtual_work(problem):
    """Two methods of the rack force of a compliant corner: -J_s^T lam (the multipliers) and the
    tyre loads' moment about the displaced corner's steering axis over its track-rod lever arm."""
    graph, hp = AxleGraph(problem), problem.design_vector()
    for ay in (1.0, 4.0, 7.0):
        v = point(graph, hp, ay)
        assert v["residual"] < 1e-12
        assert v["rack_force_moment_N"] == pytest.approx(v["rack_force_N"], rel=1e-10)
        assert abs(v["rack_force_N"]) > 100


def test_statics_about_the_steering_axis_with_a_conical_top_mount():
    """A conical rate at the strut top mount loads the knuckle (the strut turns with it about the
    steering axis): the moment method takes its moment -dU/dphi about the axis and agrees with
    -J_s^T lam still, and the moment is not negligible (the rack force moves by more than 1 N)."""
    bushed = suspopt.load_problem(BUSHED)
    cone = replace(bushed, bushings=tuple(replace(b, conical_Nm_per_deg=25.0) if b.joint == "h4" else b
                                          for b in bushed.bushings))  # fmt: skip
    plain, graph, hp = AxleGraph(bushed), AxleGraph(cone), cone.design_vector()
    for ay in (1.0, 4.0, 7.0):
        v = point(graph, hp, ay)
        assert v["residual"] < 1e-12
        assert v["rack_force_moment_N"] == pytest.approx(v["rack_force_N"], rel=1e-10)
        if ay > 1:
            assert abs(v["rack_force_N"] - point(plain, hp, ay)["rack_force_N"]) > 1.0


def test_the_static_state_is_the_rigid_one(problem):
    """At ay = 0 the bushings carry their static forces undeflected (the deflections are measured
    from the static state, whose tyre loads a tyre with camber thrust makes lateral too): every
    value of the point is the rigid axle's, while at 4 m/s² the compliant axle differs."""
    hp, hp_soft = flat_m(problem.hardpoints_mm), problem.design_vector()
    rigid, soft = AxleGraph(replace(problem, bushings=())), AxleGraph(problem)
    for col in COLUMNS:
        assert point(soft, hp_soft, 0.0)[col] == pytest.approx(point(rigid, hp, 0.0)[col], abs=1e-9), col
    travel = point(soft, hp_soft, 4.0)["travel_outer_mm"] - point(rigid, hp, 4.0)["travel_outer_mm"]
    assert abs(travel) > 1e-3


def test_derivatives_flow_through_the_compliant_axle():
    """d(rack force)/d(hardpoints) at ay = 5 m/s² by AD through the coupled rootfinder, against
    central differences of the numeric point."""
    problem = suspopt.load_problem(BUSHED)
    graph, hp = AxleGraph(problem), problem.design_vector()
    h = m.MX.sym("h", hp.size)
    force = graph.point(h, 5.0, 0.0)[POINT.index("rack_force_N")]
    exact = m.to_numpy(m.Function("d", [h], [m.jacobian(force, h)])(hp)).ravel()
    for i in (6, 8, 11, 20):  # h3x, h3z, h4z, h7z
        diff = central_difference(lambda v: point(graph, v, 5.0)["rack_force_N"], hp, i, 1e-6)
        assert exact[i] == pytest.approx(diff, rel=1e-5, abs=1e-6 * np.abs(exact).max())
    assert np.abs(exact).max() > 1e3  # N/m


def test_evaluate_says_the_corners_are_compliant():
    bushed = suspopt.evaluate(suspopt.load_problem(BUSHED))
    rigid = suspopt.evaluate(suspopt.load_problem())
    assert bushed.performance["max_rack_force_N"] != rigid.performance["max_rack_force_N"]
    assert any(n.startswith("bushings: the corners in bushings are compliant") for n in bushed.notes)
    assert not any(n.startswith("bushings") for n in rigid.notes)
