"""Load case and rack force: symmetry, force balance, second method, AD against differences."""

import math

import numpy as np
import pytest

from suspopt.loadcases.steady_turn import G, slip_angle_deg
from suspopt.tyres.pacejka87 import lateral_force


def test_rack_force_exactly_zero_straight_ahead(engine, hp):
    out = engine.points(hp[None, :], np.array([0.0]))
    assert out.ok[0]
    assert out.column("rack_force_N")[0] == 0.0
    assert out.column("travel_inner_mm")[0] == 0.0


def test_virtual_work_equals_moment_about_steering_axis(engine, hp, problem):
    ay = problem.ay_grid_mps2
    rng = np.random.default_rng(3)
    configs = np.vstack([hp, hp + rng.uniform(-0.01, 0.01, (3, 24))])
    rows = np.repeat(configs, len(ay), axis=0)
    out = engine.points(rows, np.tile(ay, len(configs)))
    assert out.ok.all()
    f_work, f_moment = out.column("rack_force_N"), out.column("rack_force_moment_N")
    # both vanish at ay = 0; elsewhere they agree to round-off of the two routes
    np.testing.assert_allclose(f_work, f_moment, rtol=1e-6, atol=1e-9)
    assert np.abs(f_work).max() > 1000  # the check is not on zeros


def test_loads_balance_the_turn(engine, hp, problem):
    ay = problem.ay_grid_mps2[1:]
    out = engine.points(np.repeat(hp[None, :], len(ay), 0), ay)
    mass = problem.vehicle.front_axle_mass_kg
    h_w = problem.vehicle.cog_height_m / problem.vehicle.track_width_m
    fz_in, fz_out = out.column("fz_inner_N"), out.column("fz_outer_N")
    np.testing.assert_allclose(fz_in + fz_out, mass * G, rtol=1e-14)
    np.testing.assert_allclose(fz_out - fz_in, 2 * mass * ay * h_w, rtol=1e-12)
    np.testing.assert_allclose(out.column("fy_inner_N") + out.column("fy_outer_N"), mass * ay, rtol=1e-9)
    # the slip angle is the smallest root: compare with bracketing (brentq) on the tyre model
    for a, alpha in zip(ay, out.column("slip_deg"), strict=True):
        assert alpha == pytest.approx(slip_angle_deg(problem.vehicle, problem.tyre, a), abs=1e-8)
    alpha = out.column("slip_deg")
    fy = lateral_force(fz_in / 1e3, alpha, problem.lateral)
    np.testing.assert_allclose(fy, out.column("fy_inner_N"), rtol=1e-12)


def test_roll_puts_both_contact_points_on_the_rolled_ground(graph, hp, problem, col):
    ay = 6.0
    roll = math.radians(problem.vehicle.roll_gradient_deg_per_g) * ay / G
    y0 = col(graph.design_guess(hp))
    y_in = col(graph.roll_solver(y0, roll, hp))
    y_out = col(graph.roll_solver(y0, -roll, hp))
    n = np.array([0.0, -math.sin(roll), math.cos(roll)])

    # contact points from the poses, computed here with numpy: lowest point of the wheel circle
    def contact(y, normal):
        pts = graph.pose_points(hp, y[:7])
        h8, axle = col(pts[3]), col(pts[4])
        down = -(normal - np.dot(normal, axle) * axle)
        return h8 + problem.vehicle.loaded_radius_mm * 1e-3 * down / np.linalg.norm(down)

    left = contact(y_in, n)
    n_mirror = n * np.array([1, -1, 1])
    right = contact(y_out, n_mirror) * np.array([1, -1, 1])
    slope = (right[2] - left[2]) / (right[1] - left[1])
    # the body rolls toward the outside, so seen from the body the ground drops on the left
    assert math.atan(slope) == pytest.approx(roll, abs=1e-12)
    assert y_in[7] > y0[7] > y_out[7]  # inner wheel rebounds (strut extends), outer bumps


def test_rack_force_is_centring_and_peaks_before_grip_is_lost(engine, hp, problem):
    ay = problem.ay_grid_mps2
    f = engine.points(np.repeat(hp[None, :], len(ay), 0), ay).column("rack_force_N")
    assert (f[1:] > 0).all()
    k = int(np.argmax(f))
    assert 0 < k < len(ay) - 1


def test_ay_derivative_by_ad_matches_central_differences(engine, hp):
    ay = np.array([0.5, 3.0, 6.5, 8.0])
    rows = np.repeat(hp[None, :], len(ay), 0)
    at = engine.slopes(rows, ay)
    slope = at.slope_N_per_mps2
    assert at.ok.all()
    h = 1e-5
    fd = (
        engine.points(rows, ay + h).column("rack_force_N")
        - engine.points(rows, ay - h).column("rack_force_N")
    ) / (2 * h)
    np.testing.assert_allclose(slope, fd, rtol=1e-6)


def test_hardpoint_derivatives_by_ad_match_central_differences(graph, hp, engine, col):
    from suspopt.core import maths as m

    ay = 6.0
    alpha0 = float(engine.slip.start(ay))
    hps = m.msym("hp", 24)
    jac = m.Function("j", [hps], [m.jacobian(graph.point(hps, ay, alpha0)[0], hps)])
    g = col(jac(hp))
    h = 1e-7
    for i in (6, 7, 8, 9, 10, 11, 21, 22, 16):
        e = np.zeros(24)
        e[i] = h
        fp = col(graph.point(hp + e, ay, alpha0))[0]
        fm = col(graph.point(hp - e, ay, alpha0))[0]
        assert g[i] == pytest.approx((fp - fm) / (2 * h), rel=2e-5, abs=1e-3), i


def test_rack_velocity_by_ift_matches_differences_of_the_kinematics(graph, hp, col):
    """The pose rate per unit rack travel (implicit function theorem) against re-solving."""
    from suspopt.core import maths as m

    y0 = col(graph.design_guess(hp))
    h = 1e-6
    xp = col(graph.kinematics(hp, y0[7], h, y0[:7]))
    xm = col(graph.kinematics(hp, y0[7], -h, y0[:7]))
    fd = (xp - xm) / (2 * h)
    x, s = m.msym("x", 7), m.msym("s")
    sol = graph.kinematics(hp, y0[7], s, x)
    rate = m.Function("r", [x, s], [m.jacobian(sol, s)])
    np.testing.assert_allclose(col(rate(y0[:7], 0.0)), fd, rtol=1e-6, atol=1e-9)
