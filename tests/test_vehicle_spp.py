"""The thesis' SPPs of the whole car's rack-force curve (VehicleGraph.spp) and its figures.

The maximum is checked against the tangent at a solution of our own at its ay, the window rates
against solutions of our own at the window ends, and the on-centre rate of the linear-tyre car
against the exact on-centre gradient.
"""

import json

import numpy as np
import pytest
from test_vehicle_equilibrium import C_WHEEL, build

import suspopt
from suspopt.cli import main
from suspopt.corners.hardpoints import flat_m
from suspopt.model.vehicle import OUT, VEHICLE_PERFORMANCE, graph_for, vehicle_curve
from suspopt.tyres.linear import LinearTyre

FILE = "problems/thesis_vehicle.toml"
SPPS = ("max_rack_force_N", "slip_at_max_deg", "ay_at_max_mps2", "on_centre_rate_N_per_deg",
        "on_centre_rate_N_per_mps2", "drop_rate_N_per_deg", "drop_rate_N_per_mps2")  # fmt: skip


@pytest.fixture(scope="module")
def thesis():
    problem = suspopt.load_problem(FILE)
    hp = flat_m(problem.hardpoints_mm)
    return problem, graph_for(problem), hp, vehicle_curve(problem, hp)


def slope(graph, z, ay, hp):
    """dF_rack/day from the tangent at a solution [N per m/s²]."""
    return float(np.asarray(graph.tangent(z, ay, hp)[1]).ravel()[OUT.index("rack_force_N")])


def front_slip(curve, i):
    return (curve.columns["fl_slip_deg"][i] + curve.columns["fr_slip_deg"][i]) / 2


def test_the_spps_are_whole_car_performance(thesis):
    _, _, _, curve = thesis
    assert VEHICLE_PERFORMANCE[:7] == (
        "understeer_gradient_deg_per_g", "road_wheel_understeer_gradient_deg_per_g",
        "steering_sensitivity_g_per_100deg", "roll_gradient_deg_per_g", "front_roll_stiffness_share",
        "overall_steering_ratio", "grip_limit_mps2",
    )  # fmt: skip
    assert VEHICLE_PERFORMANCE[7:] == SPPS  # the axle's names: analyze reads a whole-car sweep alike
    assert all(isinstance(curve.performance[k], float) for k in SPPS) and curve.failures == {}


def test_the_maximum_is_stationary_and_the_largest(thesis):
    problem, graph, hp, curve = thesis
    perf = curve.performance
    ay = perf["ay_at_max_mps2"]
    grid = curve.ay_mps2
    assert curve.maximum_at == "stationary" and not np.isclose(grid, ay, rtol=0, atol=1e-3).any()
    # our own solution at ay*: along the grid up to it, then ay* itself
    own = graph.solve(hp, np.append(grid[grid < ay], ay), grip=False)
    assert own.converged.all()
    assert abs(slope(graph, own.states[-1], ay, hp)) < 1e-6  # N per m/s²
    force = own.columns["rack_force_N"][-1]
    assert perf["max_rack_force_N"] == pytest.approx(force, rel=1e-9)
    assert force >= np.max(curve.columns["rack_force_N"])
    assert perf["slip_at_max_deg"] == pytest.approx(front_slip(own, -1), abs=1e-9)
    # a maximum, not a minimum: the force rises at the grid point below and falls at the one above
    below, above = np.nonzero(grid < ay)[0][-1], np.nonzero(grid > ay)[0][0]
    rising, falling = (slope(graph, curve.states[i], grid[i], hp) for i in (below, above))
    assert rising > 0 > falling


@pytest.mark.parametrize("name", ["on_centre_rate", "drop_rate"])
def test_the_rates_are_the_differences_at_the_window_ends(thesis, name):
    problem, graph, hp, curve = thesis
    window = "on_centre_window_mps2" if name == "on_centre_rate" else "drop_window_mps2"
    a0, a1 = getattr(problem.performance, window)
    assert a1 < curve.ay_mps2[-1]
    own = graph.solve(hp, np.append(np.linspace(0.0, a0, 20 if a0 > 0 else 1), a1), grip=False)
    assert own.converged.all() and own.ay_mps2[-2] == a0
    df = own.columns["rack_force_N"][-1] - own.columns["rack_force_N"][-2]
    d_slip = front_slip(own, -1) - front_slip(own, -2)
    assert curve.performance[f"{name}_N_per_mps2"] == pytest.approx(df / (a1 - a0), rel=1e-9)
    assert curve.performance[f"{name}_N_per_deg"] == pytest.approx(df / d_slip, rel=1e-9)


def test_a_window_beyond_the_curve_is_no_number(thesis):
    _, graph, hp, curve = thesis
    grid = np.linspace(0.0, 9.0, 10)  # 9 m/s² lies beyond the grip limit (8.517): the curve stops at 8
    windows = {"on_centre_rate": (0.0, 0.395), "drop_rate": (8.6, 8.8)}
    cut = graph.solve(hp, grid, grip=False, windows=windows)
    assert cut.converged.sum() == 9 and cut.ay_mps2[cut.converged][-1] == 8.0
    for k in ("drop_rate_N_per_deg", "drop_rate_N_per_mps2"):
        assert cut.performance[k] is None
        assert "[8.6, 8.8] m/s² reaches beyond the curve's last converged ay = 8 m/s²" in cut.failures[k]
    # the rest stand: the same on-centre rate, and the same maximum from a coarser grid
    assert cut.performance["on_centre_rate_N_per_mps2"] == pytest.approx(
        curve.performance["on_centre_rate_N_per_mps2"], rel=1e-9
    )
    assert cut.performance["ay_at_max_mps2"] == pytest.approx(curve.performance["ay_at_max_mps2"], rel=1e-9)


def test_the_linear_tyre_cars_on_centre_rate_is_its_on_centre_gradient():
    """The secant over the window [0, a] against the tangent dF/day at 0.

    F is odd in ay (a right turn mirrors a left one), so F = F'(0) ay + c3 ay³ + O(ay⁵): the secant
    slope is F'(0) + c3 a², while F'(a) = F'(0) + 3 c3 a². Hence the tolerance: the secant lies
    within |F'(a) - F'(0)| of F'(0) (the window's curvature, from the tangent at both ends), and
    its offset is a third of that change, to the O(a⁴) term (5 % of it here).
    """
    graph, hp, _ = build(LinearTyre(C_WHEEL))
    a = 0.395
    curve = graph.solve(hp, np.array([0.0, a]), grip=False, windows={"on_centre_rate": (0.0, a)})
    rate = curve.performance["on_centre_rate_N_per_mps2"]
    d0, d1 = (slope(graph, curve.states[i], curve.ay_mps2[i], hp) for i in (0, 1))
    assert abs(rate - d0) <= abs(d1 - d0) < 1e-3 * abs(d0)
    assert rate - d0 == pytest.approx((d1 - d0) / 3, rel=0.05)
    # a two-point curve that still rises at its end: the maximum is its end, and says so
    assert curve.maximum_at == "end" and curve.performance["ay_at_max_mps2"] == a
    assert curve.performance["max_rack_force_N"] == curve.columns["rack_force_N"][-1]


def test_evaluate_notes_a_window_beyond_the_grip_limit(tmp_path, capsys):
    text = open(FILE).read().replace("drop_window_mps2 = [8.0, 8.4]", "drop_window_mps2 = [8.6, 8.8]")
    assert "[8.6, 8.8]" in text
    (tmp_path / "car.toml").write_text(text)
    assert main(["evaluate", str(tmp_path / "car.toml"), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["performance"]["drop_rate_N_per_deg"] is None and out["performance"]["max_rack_force_N"] > 0
    assert any(n.startswith("drop_rate_N_per_deg failed: its window [8.6, 8.8]") for n in out["notes"])


def test_evaluate_plots_the_whole_car(tmp_path, capsys):
    from PIL import Image

    assert main(["evaluate", FILE, "--plot", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    for name in ("vehicle_steering.png", "vehicle_loads.png"):
        path = tmp_path / name
        assert str(path) in out  # it says what it wrote
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 20_000
        with Image.open(path) as image:
            assert image.size == (768, 768)  # 6.4 in at 120 dpi
