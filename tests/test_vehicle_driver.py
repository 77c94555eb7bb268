"""The whole car's numeric driver: the 7x7 eliminations of its residual against CasADi's QR, the cubic
predictors, and its curve's points against Newton from other starts."""

import math

import numpy as np
import pytest

import suspopt
from suspopt import corners
from suspopt.core import maths as m
from suspopt.corners.base import POSE_SIZE
from suspopt.corners.hardpoints import flat_m
from suspopt.model.vehicle import _cubic, closure_pivots, graph_for, vehicle_curve


def test_elimination_with_its_pivots_equals_a_dense_solve():
    # a leading zero: elimination in the natural order would divide by it
    rng = np.random.default_rng(4)
    a = rng.normal(size=(7, 7))
    a[0, 0] = 0.0
    b = rng.normal(size=(7, 2))
    rows = m.pivot_rows(a)
    assert rows[0] != 0 and sorted(rows) == list(range(7))
    sa, sb = m.sym("a", 49), m.sym("b", 14)
    solve = m.Function("lu", [sa, sb], [m.lu_solve(m.reshape(sa, 7, 7), m.reshape(sb, 7, 2), rows)])
    x = m.to_numpy(solve(a.ravel(order="F"), b.ravel(order="F")))
    assert np.allclose(x, np.linalg.solve(a, b), rtol=0, atol=1e-12)


@pytest.mark.parametrize("travel_m", [-0.03, 0.03])
def test_a_corners_pose_rate_by_elimination_equals_casadis_qr(travel_m):
    # dx/dL of the thesis car's corners (a McPherson front with its rack moved, a double wishbone
    # rear) 30 mm from design in the held coordinate: the elimination in the design's pivot order
    # against CasADi's symbolic QR
    problem = suspopt.load_problem("problems/thesis_vehicle.toml")
    rear = problem.load_case.rear
    for kind_name, hp, rack in ((problem.suspension, flat_m(problem.hardpoints_mm), 0.01),
                                (rear.suspension, flat_m(rear.points_mm), 0.0)):  # fmt: skip
        corner = corners.get(kind_name).corner.build(m.DM(hp), 0.3, 0.0, 0.0, outboard=-1.0)
        rows = closure_pivots(corner)
        xs, ls = m.sym("xs", POSE_SIZE), m.sym("ls")
        cl = corner.residual(xs, ls, rack)
        jx, jl = m.jacobian(cl, xs), m.jacobian(cl, ls)
        rate = m.Function("rates", [xs, ls], [m.lu_solve(jx, jl, rows), m.solve(jx, jl)])
        find = m.rootfinder("pose", m.Function("closure", [xs, ls], [cl]), tol=1e-14, max_iter=30)
        length = corner.design_coordinate + travel_m
        pose = find(corner.design_pose(), length)
        assert np.max(np.abs(m.to_numpy(m.Function("r", [xs, ls], [cl])(pose, length)))) < 1e-12
        lu, qr = (m.to_numpy(v) for v in rate(pose, length))
        assert np.allclose(lu, qr, rtol=1e-11, atol=1e-13)


def test_the_cubic_predictor_is_exact_for_a_cubic():
    f = lambda s: np.array([2 - s + 0.5 * s**2 - 0.25 * s**3, 3 * s**3])  # noqa: E731
    df = lambda s: np.array([-1 + s - 0.75 * s**2, 9 * s**2])  # noqa: E731
    for s in (0.3, 1.0, 1.7, 2.6):  # inside and beyond [0.5, 1.5]
        assert np.allclose(_cubic(0.5, f(0.5), df(0.5), 1.5, f(1.5), df(1.5), s), f(s), rtol=0, atol=1e-12)


@pytest.mark.slow
def test_each_curve_point_is_reached_from_another_start():
    # the curve's points come from cubic guesses; Newton from the previous point itself (no
    # predictor) or from the design guess must find the same equilibrium
    problem = suspopt.load_problem("problems/thesis_vehicle.toml")
    graph, hp = graph_for(problem), flat_m(problem.hardpoints_mm)
    curve = vehicle_curve(problem, hp)
    z0 = m.to_numpy(graph.design_guess(hp)).ravel()
    for i in (0, 5, 10, 15):
        ay = curve.ay_mps2[i]
        pt = graph._at(z0 if i == 0 else curve.points[i - 1].z, ay, hp)
        assert pt.ok and np.allclose(pt.z, curve.states[i], rtol=0, atol=1e-9)
    assert math.isfinite(curve.grip_limit_mps2)


def test_the_pivoted_solve_pivots_at_every_value():
    # zeros and a tiny entry where a fixed order would pivot; then a permuted identity
    rng = np.random.default_rng(5)
    sa, sb = m.sym("a", 36), m.sym("b", 12)
    solve = m.Function("pivoted", [sa, sb], [m.pivoted_solve(m.reshape(sa, 6, 6), m.reshape(sb, 6, 2))])
    for a in (rng.normal(size=(6, 6)), np.eye(6)[[3, 0, 5, 1, 4, 2]]):
        a[0, 0], a[1, 1] = 0.0, 1e-14
        b = rng.normal(size=(6, 2))
        x = m.to_numpy(solve(a.ravel(order="F"), b.ravel(order="F")))
        assert np.allclose(a @ x, b, rtol=0, atol=1e-12)


@pytest.mark.slow
def test_the_block_newton_solves_as_fast_newton():
    # the driver's Newton by blocks against CasADi's fast_newton (its QR) from the same guesses:
    # a curve point from a poor guess, and a fold-search step in a family along the curve
    from suspopt.model.vehicle import VehicleGraph

    problem = suspopt.load_problem("problems/thesis_vehicle.toml")
    case = problem.load_case
    graph = VehicleGraph(problem.suspension, problem.tyre, problem.vehicle, case.front, case.rear,
                         case.steering, problem.static_camber_deg, problem.static_toe_deg,
                         front_design_hp=problem.design_vector())  # fmt: skip
    assert graph._block is not None
    hp = problem.design_vector()
    start = graph._at(m.to_numpy(graph.design_guess(hp)).ravel(), 0.0, hp)
    near = graph._at(start.z, 6.0, hp)
    e = near.dw / np.linalg.norm(near.dw)
    w = np.append(near.z, near.ay)
    asks = [(np.append(start.z, 6.0), graph._e_ay, 6.0, False), (w + 0.3 * e, e, float(e @ w) + 0.3, True)]
    block = graph._solve_columns(asks, np.tile(hp, (2, 1)))
    qr = graph._points(graph._arc_columns(asks, graph._inputs(asks, np.tile(hp, (2, 1))), 1))
    for a, b in zip(block, qr, strict=True):
        assert a.ok and b.ok
        assert np.allclose(a.z, b.z, rtol=0, atol=1e-10) and abs(a.ay - b.ay) < 1e-10
        assert np.allclose(a.dw, b.dw, rtol=1e-8, atol=1e-10)
        assert np.allclose(a.dout, b.dout, rtol=1e-8, atol=1e-9)


def test_a_structural_order_and_its_pivots():
    # the pattern's order skips a structural zero on the diagonal; its quality is 1 where it is
    # also partial pivoting's, and the ratio of the pivot to its column's largest otherwise
    pattern = np.array([[0, 1, 1], [1, 1, 0], [1, 0, 1]], dtype=bool)
    order = m.structural_rows(pattern)
    assert order == (1, 0, 2)
    a = np.array([[0.0, 2.0, 1.0], [4.0, 1.0, 0.0], [1.0, 0.0, 3.0]])
    assert m.pivot_quality(a, order) == pytest.approx(1.0)
    assert m.pivot_quality(a, (2, 0, 1)) == pytest.approx(0.25)  # 1 against the column's 4


def test_a_moved_design_shares_its_models_graph():
    # the pivot orders are the pattern's (or threshold pivoting's): a design moved by a few mm keeps
    # them, so it shares the graph and its compiled code, and the offsets evaluate in it
    from suspopt.model.vehicle import graph_for

    problem = suspopt.load_problem("problems/thesis_vehicle.toml")
    moved = problem.with_offsets({"h3_dz_mm": 5.0, "h4_dx_mm": -5.0})
    assert graph_for(moved) is graph_for(problem)
