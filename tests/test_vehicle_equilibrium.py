"""The whole car in a steady turn (suspopt.model.vehicle): balances, statics, bicycle model, mirror.

The car: the thesis' McPherson front corner and tyre, and as the rear the Lotus double wishbone
moved back by the wheelbase (and up, so that both axles stand on one level ground), its inner
track-rod point fixed; springs, bars and mass invented but plausible (1500 kg, 945 kg on the front
axle as in the thesis).
"""

import math
from pathlib import Path

import numpy as np
import pytest

import suspopt
from suspopt.core import maths as m
from suspopt.corners.base import POSE_SIZE
from suspopt.corners.hardpoints import flat_m
from suspopt.loadcases.whole_car import AxleSetup, Car, RearAxle, Steering
from suspopt.model.vehicle import WHEELS, VehicleGraph
from suspopt.tyres.linear import LinearTyre

ROOT = Path(__file__).resolve().parents[1]
G = 9.81
MASS, FRONT_MASS, WHEELBASE_MM, COG_HEIGHT_MM = 1500.0, 945.0, 2600.0, 500.0
A_MM = WHEELBASE_MM * (1 - FRONT_MASS / MASS)  # the CoG behind the front axle
C_WHEEL = 1000.0  # N/deg, the linear tyre's cornering stiffness per wheel
BAR_F, BAR_R = 500.0, 200.0  # N m/deg


def build(tyre=None, stiff=1.0):
    """The test car and its front hardpoints [m]; springs and bars times ``stiff``."""
    fp = suspopt.load_problem(ROOT / "problems" / "thesis_mcpherson.toml")
    rp = suspopt.load_problem(ROOT / "problems" / "lotus_double_wishbone.toml")
    front = fp.hardpoints_mm
    rear = rp.hardpoints_mm
    dx = front["h8"][0] + WHEELBASE_MM - rear["wheel_centre"][0]
    dz = (front["h8"][2] - 289.0) - (rear["wheel_centre"][2] - 270.0)  # both contacts at one z
    points = tuple((k, (v[0] + dx, v[1], v[2] + dz)) for k, v in rear.items())
    tyre = tyre or fp.tyre
    rear_axle = RearAxle("double_wishbone", points, tyre, 270.0, AxleSetup(40.0 * stiff, None, BAR_R * stiff))
    car = Car(MASS, COG_HEIGHT_MM, A_MM, WHEELBASE_MM, 289.0)
    graph = VehicleGraph("mcpherson", tyre, car, AxleSetup(25.0 * stiff, None, BAR_F * stiff), rear_axle,
                         Steering(50.0))  # fmt: skip
    cog = np.array([front["h8"][0] + A_MM, 0.0, front["h8"][2] - 289.0 + COG_HEIGHT_MM]) * 1e-3
    return graph, flat_m(front), cog


@pytest.fixture(scope="module")
def car():
    return build()


@pytest.fixture(scope="module")
def curve(car):
    graph, hp, _ = car
    return graph.solve(hp, np.linspace(0.0, 8.0, 9), grip=False)


def unit(v):
    return v / np.linalg.norm(v)


def ground_frame(roll_deg, pitch_deg):
    """Ground normal, the body's forward and left on the ground, as docs/model.md defines them."""
    r, p = math.radians(roll_deg), math.radians(pitch_deg)
    n = np.array([math.sin(p) * math.cos(r), -math.sin(r), math.cos(p) * math.cos(r)])
    fwd = unit(np.array([-1.0, 0, 0]) + n[0] * n)  # -x projected on the ground
    return n, fwd, np.cross(n, fwd)


def wheel_loads(row, w, lateral_axis="body"):
    """Force and moment on wheel w in the body frame, from the reported numbers alone.

    Fy acts toward the turn centre along the ground: across the wheel (ISO-W, ``"wheel"``) or
    along the body's lateral (the thesis' tables, ``"body"``)."""
    n, fwd, left = ground_frame(row["roll_deg"], row["pitch_deg"])
    d = math.radians(row[f"{w}_steer_deg"])
    heading = math.cos(d) * fwd + math.sin(d) * left
    lateral = np.cross(n, heading) if lateral_axis == "wheel" else unit(np.array([0, -1.0, 0]) + n[1] * n)
    force = row[f"{w}_fy_N"] * lateral + row[f"{w}_fz_N"] * n
    contact = 1e-3 * np.array([row[f"{w}_contact_{c}_mm"] for c in "xyz"])
    return force, row[f"{w}_mz_Nm"] * n, contact


def row_at(curve, i):
    return {k: v[i] for k, v in curve.columns.items()}


def test_ground_frame_is_orthonormal():
    n, fwd, left = ground_frame(3.0, -2.0)
    assert np.allclose([n @ n, fwd @ fwd, n @ fwd], [1, 1, 0], atol=1e-15)
    assert left[1] < 0  # left is -y


def test_static_design_is_the_equilibrium(car, curve):
    graph, hp, _ = car
    row = row_at(curve, 0)
    for k in ("heave_mm", "roll_deg", "pitch_deg", "rack_travel_mm", "body_slip_deg"):
        assert abs(row[k]) < 1e-10, k
    design = m.to_numpy(graph.design_guess(hp)).ravel()
    assert np.max(np.abs(curve.states[0][:-4] - design[:-4])) < 1e-12
    front = row["fl_fz_N"] + row["fr_fz_N"]
    expected = MASS * G * (WHEELBASE_MM - A_MM) / WHEELBASE_MM
    assert abs(front - expected) < 1e-9 * MASS * G
    assert abs(front - FRONT_MASS * G) < 1e-9 * MASS * G  # the thesis' front-axle load


def balanced_rows(curve, cog, mass, cog_height_mm):
    """Each point of ``curve`` (row, ground normal n, unit velocity of G, tyre force resultant),
    after checking from its per-wheel outputs alone, to 1e-9 of m g, the five whole-car balances
    (the force normal to G's velocity m ay, the vertical m g, no moment about G in yaw, roll and
    pitch [N m]) and each contact point on the ground, n . (P - G) = -d (1e-12 m)."""
    assert curve.converged.all()
    weight = mass * G
    for i, ay in enumerate(curve.ay_mps2):
        row = row_at(curve, i)
        n, fwd, left = ground_frame(row["roll_deg"], row["pitch_deg"])
        b = math.radians(row["body_slip_deg"])
        v_hat = math.cos(b) * fwd + math.sin(b) * left
        total, moment = np.zeros(3), np.zeros(3)
        for w in WHEELS:
            force, mz, contact = wheel_loads(row, w)
            total += force
            moment += np.cross(contact - cog, force) + mz
        assert abs(total @ np.cross(n, v_hat) - mass * ay) < 1e-9 * weight
        assert abs(total @ n - weight) < 1e-9 * weight
        assert np.max(np.abs(moment)) < 1e-9 * weight
        d = 1e-3 * (cog_height_mm + row["heave_mm"])
        for w in WHEELS:
            assert abs(n @ (wheel_loads(row, w)[2] - cog) + d) < 1e-12
        yield row, n, v_hat, total


def test_five_whole_car_balances(car, curve):
    for row, _, v_hat, total in balanced_rows(curve, car[2], MASS, COG_HEIGHT_MM):
        # the drag the model leaves unbalanced is the force along the velocity
        assert abs(-(total @ v_hat) - row["drag_N"]) < 1e-9 * MASS * G


def _closure_solver(graph, corner):
    x, length, rack = m.sym("x", POSE_SIZE), m.sym("L"), m.sym("s")
    g = m.Function("g", [x, m.vertcat(length, rack, graph.hp)], [corner.residual(x, length, rack)])
    return m.rootfinder("fd", g, tol=1e-15, max_iter=30)


def corner_in_own_frame(graph, curve, i, k):
    """Wheel k of solution i: its corner, state, rack travel and loads in the corner's own frame."""
    w = WHEELS[k]
    row, z = row_at(curve, i), curve.states[i]
    axle = "front" if w[0] == "f" else "rear"
    y = z[5 + 8 * k : 13 + 8 * k]
    rack = 0.0 if axle == "rear" else (1e-3 * row["rack_travel_mm"] * (-1 if w[1] == "r" else 1))
    force, moment, contact = wheel_loads(row, w)
    mirror = np.array([1.0, -1.0, 1.0])
    if w[1] == "r":  # into the corner's own (left) frame; a moment mirrors with a minus
        force, moment, contact = mirror * force, -mirror * moment, mirror * contact
    return graph.axles[axle], y[:POSE_SIZE], y[POSE_SIZE], rack, force, moment, contact


def virtual_work(graph, hp, corner, x, length, rack, force, moment, contact, along, step=1e-6):
    """Work of the loads per unit ``along`` ("L" or "s", the other held), with the material
    displacement of the contact point and the knuckle's rotation by central differences of the
    corner's own closure (a second method to the graph's implicit-function theorem)."""
    solver = _closure_solver(graph, corner)
    xs = m.sym("x", POSE_SIZE)
    orient = m.Function("R", [xs, graph.hp], [corner.orientation(xs)])
    r0 = m.to_numpy(orient(x, hp))
    moved, turned = [], []
    for d in (step, -step):
        held = [length + d, rack] if along == "L" else [length, rack + d]
        xn = m.to_numpy(solver(x, np.concatenate([held, hp]))).ravel()
        rot = m.to_numpy(orient(xn, hp)) @ r0.T
        moved.append(xn[:3] + rot @ (contact - x[:3]))
        turned.append(0.5 * np.array([rot[2, 1] - rot[1, 2], rot[0, 2] - rot[2, 0], rot[1, 0] - rot[0, 1]]))
    v = (moved[0] - moved[1]) / (2 * step)
    omega = (turned[0] - turned[1]) / (2 * step)
    return force @ v + moment @ omega, v


def test_each_corner_generalised_force_by_finite_differences(car, curve):
    """Q on L from the reported loads, the spring and the bar is zero at every corner."""
    graph, hp, _ = car
    i = 6  # ay = 6 m/s²
    row = row_at(curve, i)
    track = {a: -2e-3 * row_at(curve, 0)[f"{a[0]}l_contact_y_mm"] for a in ("front", "rear")}
    for k, w in enumerate(WHEELS):
        ax, x, length, rack, force, moment, contact = corner_in_own_frame(graph, curve, i, k)
        q_tyre, v = virtual_work(graph, hp, ax.corner, x, length, rack, force, moment, contact, "L")
        axle = "front" if w[0] == "f" else "rear"
        k_bar = (BAR_F if axle == "front" else BAR_R) * 180 / math.pi / track[axle] ** 2
        bar = -k_bar * 1e-3 * (row[f"{w}_travel_mm"] - row[f"{WHEELS[k ^ 1]}_travel_mm"])
        free = m.to_float(m.Function("f", [graph.hp], [ax.free_length_m])(hp))
        q = q_tyre + bar * v[2] + ax.spring_N_per_m * (free - length)
        assert abs(q) < 1e-9 * MASS * G, (w, q)


def test_rack_force_by_finite_differences(car, curve):
    """The rack force: the front tyres' work per unit rack travel at fixed L, the right wheel's
    rack travel being -s in its mirror frame; positive (centring) in the left turn."""
    graph, hp, _ = car
    for i in (2, 6):
        work = 0.0
        for k, sign in ((0, 1.0), (1, -1.0)):
            ax, x, length, rack, force, moment, contact = corner_in_own_frame(graph, curve, i, k)
            work += sign * virtual_work(graph, hp, ax.corner, x, length, rack, force, moment, contact, "s")[0]
        # the front-left wheel steers left (its yaw rate is positive) as s grows: centring is -Q_s
        reported = curve.columns["rack_force_N"][i]
        assert curve.columns["rack_travel_mm"][i] > 0 and curve.columns["sw_angle_deg"][i] > 0
        assert reported > 100.0
        assert abs(reported - (-work)) < 1e-6 * abs(reported)


def roll_steer(graph, hp, axle):
    """The axle's mean steer per unit body roll [rad/rad] from its corner alone: its bump steer
    b (steer toward the left per metre of wheel-centre travel, central differences of the closure
    at fixed rack) times the travel per roll, -track/2 (the left wheel drops as the body rolls
    right; the mirrored right wheel rises and steers the same way)."""
    ax = graph.axles[axle]
    c = ax.corner
    solver = _closure_solver(graph, c)
    xs = m.sym("x", POSE_SIZE)
    probe = m.Function(
        "p", [xs, graph.hp], [c.wheel_centre(xs), c.spin_axis(xs), c.contact_point(xs, m.vertcat(0, 0, 1))]
    )
    x0 = m.to_numpy(m.Function("x0", [graph.hp], [c.design_pose()])(hp)).ravel()
    l0 = m.to_float(m.Function("l0", [graph.hp], [c.design_coordinate])(hp))
    step = 1e-5
    z, steer = [], []
    for dl in (step, -step):
        x = m.to_numpy(solver(x0, np.concatenate([[l0 + dl, 0.0], hp]))).ravel()
        centre, spin, _ = (m.to_numpy(v).ravel() for v in probe(x, hp))
        heading = np.cross(spin, [0, 0, 1.0])
        z.append(centre[2])
        steer.append(math.atan2(-heading[1], -heading[0]))
    bump = (steer[0] - steer[1]) / (z[0] - z[1])
    track = -2 * m.to_numpy(probe(x0, hp)[2]).ravel()[1]
    return -bump * track / 2


@pytest.fixture(scope="module")
def linear_car():
    graph, hp, cog = build(LinearTyre(C_WHEEL))
    return graph, hp, cog, graph.solve(hp, np.linspace(0.0, 2.0, 5), grip=False)


def test_linear_tyre_is_the_bicycle_model(linear_car):
    graph, hp, cog, curve = linear_car
    assert curve.converged.all()
    p = curve.performance
    roll_per_g = p["roll_gradient_deg_per_g"]
    eps_f, eps_r = roll_steer(graph, hp, "front"), roll_steer(graph, hp, "rear")
    c_axle = 2 * C_WHEEL
    bicycle = FRONT_MASS * G / c_axle - (MASS - FRONT_MASS) * G / c_axle
    road = bicycle + eps_r * roll_per_g
    assert p["road_wheel_understeer_gradient_deg_per_g"] == pytest.approx(road, rel=1e-6)
    assert p["understeer_gradient_deg_per_g"] == pytest.approx(road - eps_f * roll_per_g, rel=1e-6)
    print(
        f"bicycle {bicycle:.6f}, road wheel {p['road_wheel_understeer_gradient_deg_per_g']:.6f} "
        f"(expected {road:.6f}), steering wheel {p['understeer_gradient_deg_per_g']:.6f} "
        f"(expected {road - eps_f * roll_per_g:.6f}); roll steer front {eps_f:.5f}, rear {eps_r:.5f}"
    )
    # the balances hold with the ISO-W lateral axis too
    row = row_at(curve, 4)
    total = sum(wheel_loads(row, w, "wheel")[0] for w in WHEELS)
    n, fwd, left = ground_frame(row["roll_deg"], row["pitch_deg"])
    b = math.radians(row["body_slip_deg"])
    assert abs(total @ np.cross(n, math.cos(b) * fwd + math.sin(b) * left) - MASS * 2.0) < 1e-9 * MASS * G


def test_stiff_springs_and_bars_leave_the_bicycle_model(linear_car):
    """Springs and bars x 1e6: the heave is only the steering's own lift (KPI, second order in the
    rack travel, micrometres) and the road-wheel understeer gradient the bicycle model's."""
    soft = linear_car[3]
    graph, hp, _ = build(LinearTyre(C_WHEEL), stiff=1e6)
    curve = graph.solve(hp, np.linspace(0.0, 2.0, 5), grip=False)
    assert curve.converged.all()
    assert abs(soft.columns["heave_mm"][-1]) > 0.3  # the soft car sinks visibly at 2 m/s²
    assert abs(curve.columns["heave_mm"][-1]) < 1e-3
    bicycle = (FRONT_MASS - (MASS - FRONT_MASS)) * G / (2 * C_WHEEL)
    p = curve.performance
    assert p["road_wheel_understeer_gradient_deg_per_g"] == pytest.approx(bicycle, rel=1e-5)
    assert p["understeer_gradient_deg_per_g"] == pytest.approx(bicycle, rel=1e-4)
    # what is left of the roll: the castor lifts one steered front wheel and drops the other
    assert 0 < p["roll_gradient_deg_per_g"] < 0.01
    print(
        f"stiff: roll {p['roll_gradient_deg_per_g']:.5f} deg/g, heave {curve.columns['heave_mm'][-1]:.2e} mm"
    )


ODD = ("sw_angle_deg", "rack_travel_mm", "body_slip_deg", "roll_deg", "rack_force_N",
       "mean_front_steer_deg", "mean_rear_steer_deg", "fy_N", "mz_Nm", "slip_deg", "steer_deg",
       "contact_y_mm")  # fmt: skip
PARTNER = {"fl": "fr", "fr": "fl", "rl": "rr", "rr": "rl"}


def test_right_turn_mirrors_the_left_one(car, curve):
    graph, hp, _ = car
    right = graph.solve(hp, -curve.ay_mps2, grip=False)
    assert right.converged.all()
    for k, values in right.columns.items():
        wheel, _, quantity = k.partition("_")
        mirrored = f"{PARTNER[wheel]}_{quantity}" if wheel in PARTNER else k
        sign = -1.0 if (quantity if wheel in PARTNER else k) in ODD else 1.0
        scale = 1.0 + np.max(np.abs(curve.columns[mirrored]))
        assert np.max(np.abs(values - sign * curve.columns[mirrored])) < 1e-9 * scale, k


def test_grip_limit_is_a_fold(car):
    """Beyond the grip limit the points fail (NaN, flagged); below it the solution's rate in ay
    grows as (ay* - ay)^(-1/2), the signature of the fold where the equilibrium ends."""
    graph, hp, _ = car
    beyond = graph.solve(hp, np.linspace(0.0, 10.0, 11))
    limit = beyond.grip_limit_mps2
    assert 8.0 < limit < 9.0
    assert list(beyond.converged) == [True] * 9 + [False] * 2
    assert np.isnan(beyond.columns["sw_angle_deg"][9:]).all()
    rates = []
    for gap in (1e-3, 1e-4):
        below = graph.solve(
            hp, np.concatenate([np.linspace(0.0, limit - 1e-2, 20), [limit - gap]]), grip=False
        )
        assert below.converged.all()
        dz, _ = graph.tangent(below.states[-1], limit - gap, hp)
        rates.append(np.linalg.norm(m.to_numpy(dz)))
    assert rates[1] / rates[0] == pytest.approx(math.sqrt(10.0), rel=0.05)
    print(f"grip limit {limit:.6f} m/s²")


def test_derivatives_reach_the_front_hardpoints(car, curve):
    """d(steering-wheel angle, roll at ay = 4)/d(hp) by AD through the rootfinder = central
    differences of solved curves (the design preload moves with the hardpoints)."""
    from suspopt.model.vehicle import OUT

    graph, hp, _ = car
    i, ay = 4, 4.0
    z0, hp_x = m.msym("z0", len(curve.states[i])), m.msym("hp", graph.n_hp)
    z = graph.rootfinder(z0, ay, hp_x)
    out = graph.outputs(z, ay, hp_x)[0]
    picks = [OUT.index("sw_angle_deg"), OUT.index("roll_deg")]
    jac = m.Function("j", [z0, hp_x], [m.jacobian(m.vertcat(*[out[k] for k in picks]), hp_x)])
    ad = m.to_numpy(jac(curve.states[i], hp))
    step = 1e-6
    for coord in (2, 3 * 2 + 2, 3 * 3 + 1):  # h1 z, h3 z, h4 y
        values = []
        for d in (step, -step):
            moved = hp.copy()
            moved[coord] += d
            c = graph.solve(moved, curve.ay_mps2[: i + 1], grip=False)
            values.append([c.columns["sw_angle_deg"][i], c.columns["roll_deg"][i]])
        fd = (np.array(values[0]) - np.array(values[1])) / (2 * step)
        assert np.allclose(ad[:, coord], fd, rtol=1e-5, atol=1e-6), (coord, ad[:, coord], fd)
