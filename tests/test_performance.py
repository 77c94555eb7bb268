"""Steering performance parameters: the maximum located on the model, the window rates."""

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from suspopt import evaluate
from suspopt.loadcases.steady_turn import slip_angle_deg


@pytest.fixture(scope="module")
def base(problem):
    return evaluate(problem)


def test_maximum_located_to_1e6_relative(base, engine, hp, problem):
    def force(ay):
        return engine.points(hp[None, :], np.array([ay])).column("rack_force_N")[0]

    grid = problem.ay_grid_mps2
    f = [force(a) for a in grid]
    k = int(np.argmax(f))
    # an independent search: bounded Brent on the force itself, no derivatives
    res = minimize_scalar(
        lambda a: -force(a),
        bounds=(grid[k - 1], grid[k + 1]),
        method="bounded",
        options={"xatol": 1e-9},
    )
    perf = base.performance
    assert perf["ay_at_max_mps2"] == pytest.approx(res.x, rel=1e-6)
    assert perf["max_rack_force_N"] == pytest.approx(-res.fun, rel=1e-9)
    fine = np.linspace(grid[k - 1], grid[k + 1], 201)
    assert max(force(a) for a in fine) <= perf["max_rack_force_N"] * (1 + 1e-12)
    slip = slip_angle_deg(problem.vehicle, problem.tyre, perf["ay_at_max_mps2"])
    assert perf["slip_at_max_deg"] == pytest.approx(slip, abs=1e-8)


def test_window_rates(base, engine, hp, problem):
    perf = base.performance
    for name, (a0, a1) in (
        ("on_centre_rate", problem.performance.on_centre_window_mps2),
        ("drop_rate", problem.performance.drop_window_mps2),
    ):
        f0, f1 = engine.points(np.vstack([hp, hp]), np.array([a0, a1])).column("rack_force_N")
        assert perf[f"{name}_N_per_mps2"] == pytest.approx((f1 - f0) / (a1 - a0), rel=1e-12)
        vehicle, tyre = problem.vehicle, problem.tyre
        d_slip = slip_angle_deg(vehicle, tyre, a1) - slip_angle_deg(vehicle, tyre, a0)
        assert perf[f"{name}_N_per_deg"] == pytest.approx((f1 - f0) / d_slip, rel=1e-8)
    assert perf["on_centre_rate_N_per_deg"] > 0 > perf["drop_rate_N_per_deg"]


def test_curve_columns_and_grid(base, problem):
    c = base.curve
    assert list(c.columns[:3]) == ["ay_mps2", "slip_deg", "rack_force_N"]
    np.testing.assert_allclose(c["ay_mps2"], problem.ay_grid_mps2)
    assert len(c) == 21 and c["ay_mps2"].iloc[-1] == pytest.approx(20 * 0.42819)
    assert (c["travel_inner_mm"].iloc[1:] < 0).all() and (c["travel_outer_mm"].iloc[1:] > 0).all()


def test_result_to_dict_is_the_promised_shape(base):
    d = base.to_dict()
    assert list(d) == ["design_factors", "performance", "converged", "error", "centring", "notes"]
    assert d["converged"] is True and d["error"] == ""
    assert set(d["performance"]) == {
        "max_rack_force_N", "slip_at_max_deg", "ay_at_max_mps2", "on_centre_rate_N_per_deg",
        "on_centre_rate_N_per_mps2", "drop_rate_N_per_deg", "drop_rate_N_per_mps2",
    }  # fmt: skip


def test_a_peak_inside_the_last_grid_interval_is_found(problem):
    # ay_max just past the base design's peak (7.0244 m/s²): the largest grid value is the last
    # one, but the slope there is already negative, so the true maximum lies inside the last
    # interval and must equal the one found on the full grid
    from dataclasses import replace

    from suspopt import evaluate

    base = evaluate(problem).performance
    short = replace(
        problem,
        load_case=replace(problem.load_case, ay_max_mps2=7.05),
        performance=replace(problem.performance, drop_window_mps2=(6.9, 7.05)),
    )
    assert short.ay_grid_mps2[-2] < base["ay_at_max_mps2"] < short.ay_grid_mps2[-1]
    got = evaluate(short).performance
    assert got["ay_at_max_mps2"] == pytest.approx(base["ay_at_max_mps2"], rel=1e-9)
    assert got["max_rack_force_N"] == pytest.approx(base["max_rack_force_N"], rel=1e-12)
