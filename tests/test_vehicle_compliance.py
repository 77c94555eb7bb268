"""The whole car with its corners in bushings (docs/model.md §12.7): the rigid limit, the static
state, the balances and the compliance steer against the K&C rig.

The car is problems/thesis_vehicle.toml with the front bushings of
problems/thesis_mcpherson_bushings.toml (or some of them), solved by graphs in CasADi's virtual
machine (no compilation); the rear bushings are made up.
"""

import math
import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from test_vehicle_equilibrium import balanced_rows, row_at

from suspopt.core import maths as m
from suspopt.corners.compliance import Bushing
from suspopt.corners.hardpoints import flat_m
from suspopt.errors import ProblemError
from suspopt.io.problem import load_problem, problem_from_dict, problem_to_toml, rear_corner_problem
from suspopt.model.compliant import KCRig
from suspopt.model.vehicle import OUT, WHEELS, VehicleGraph

ROOT = Path(__file__).resolve().parents[1]
CAR = ROOT / "problems" / "thesis_vehicle.toml"
G = 9.81
GRID = np.linspace(0.0, 8.0, 9)  # m/s², below the grip limit of 8.52
REAR_TOE_LINK = Bushing("inner_track_rod", 2000.0, 1000.0)  # made up: a soft toe-link bushing
TOL_STEER = 0.005  # the rig deflected by the static load against the car preloaded undeflected (0.1 %)


@pytest.fixture(scope="module")
def problem():
    return load_problem(CAR)


@pytest.fixture(scope="module")
def bushings():
    return load_problem(ROOT / "problems" / "thesis_mcpherson_bushings.toml").bushings


def graph(problem, front=(), rear=(), stiff=1.0):
    """The car with these front and rear bushings, its springs and bars times ``stiff``."""
    case = problem.load_case

    def setup(s):
        return replace(s, spring_rate_N_per_mm=s.spring_rate_N_per_mm * stiff,
                       anti_roll_bar_Nm_per_deg=s.anti_roll_bar_Nm_per_deg * stiff)  # fmt: skip

    rear_axle = replace(case.rear, bushings=tuple(rear), setup=setup(case.rear.setup))
    return VehicleGraph(problem.suspension, problem.tyre, problem.vehicle, setup(case.front), rear_axle,
                        case.steering, problem.static_camber_deg, problem.static_toe_deg,
                        front_bushings=tuple(front))  # fmt: skip


@pytest.fixture(scope="module")
def hp(problem):
    return flat_m(problem.hardpoints_mm)


@pytest.fixture(scope="module")
def rigid(problem, hp):
    g = graph(problem)
    return g, g.solve(hp, GRID, grip=False)


@pytest.fixture(scope="module")
def compliant(problem, hp, bushings):
    g = graph(problem, bushings)
    return g, g.solve(hp, GRID, grip=False)


def test_the_problem_file_takes_rear_bushings(problem):
    doc = tomllib.loads(CAR.read_text())
    doc["rear"]["bushings"] = {"inner_track_rod": {"radial_N_per_mm": 2000.0, "axial_N_per_mm": 1000.0}}
    bushed = problem_from_dict(doc, "car.toml")
    assert bushed.load_case.rear.bushings == (REAR_TOE_LINK,)
    again = problem_from_dict(tomllib.loads(problem_to_toml(bushed)), "again.toml")
    assert again.load_case.rear.bushings == (REAR_TOE_LINK,)
    assert again.model_key() == bushed.model_key() != problem.model_key()
    doc["rear"]["bushings"] = {"h7": {"radial_N_per_mm": 2000.0, "axial_N_per_mm": 1000.0}}
    with pytest.raises(ProblemError, match=r"car\.toml: rear\.bushings\.h7: not a bushed joint of a double"):
        problem_from_dict(doc, "car.toml")
    doc["rear"]["bushings"] = {"inner_track_rod": {"radial_N_per_mm": 0.0, "axial_N_per_mm": 1000.0}}
    with pytest.raises(ProblemError, match=r"rear\.bushings\.inner_track_rod\.radial_N_per_mm: must be a"):
        problem_from_dict(doc, "car.toml")


def test_no_bushings_keeps_the_rigid_unknowns(rigid, compliant, bushings):
    g, _ = rigid
    assert g.n_unknowns == 41 and g._w == 42 and g._out_end == 42 + len(OUT)
    n_q = compliant[0].axles["front"].compliant.n_q
    assert compliant[0].n_unknowns == 41 + 2 * (n_q + 7)


def test_stiff_bushings_give_the_rigid_car(problem, hp, bushings, rigid):
    """Rates x 1e6: the deflections are 1e-6 of the real ones, and the curve is the rigid car's."""
    stiff = graph(problem, [b.scaled(1e6) for b in bushings], [REAR_TOE_LINK.scaled(1e6)])
    curve = stiff.solve(hp, GRID, grip=False)
    reference = rigid[1]
    assert curve.converged.all()
    keys = ["rack_force_N", "sw_angle_deg", "roll_deg", *(f"{w}_fz_N" for w in WHEELS)]
    for k in keys:
        scale = np.max(np.abs(reference.columns[k]))
        assert np.max(np.abs(curve.columns[k] - reference.columns[k])) < 1e-6 * scale, k


def test_the_static_state_is_the_rigid_one(rigid, compliant):
    """The bushings' preload is their force at the static design state: at ay = 0 nothing deflects."""
    (g, curve), (gc, soft) = compliant, rigid
    z, zr = curve.states[0], soft.states[0]
    for i, w in enumerate(WHEELS):
        a, ar = g._starts[i], gc._starts[i]
        assert np.max(np.abs(z[a : a + 8] - zr[ar : ar + 8])) < 1e-12, w  # pose and held coordinate
        cc = g._corner_of(w).compliant
        if cc is not None:
            assert np.max(np.abs(z[a + 8 : a + 8 + cc.n_q])) < 1e-12, w  # deflections [m]
    assert np.max(np.abs(z[-4:] - zr[-4:])) < 1e-12  # the loads [kN]
    # ...and in the turn the bushings do deflect, by tenths of a millimetre
    a, cc = g._starts[1], g._corner_of("fr").compliant
    assert 1e-5 < np.max(np.abs(curve.states[6][a + 8 : a + 8 + cc.n_q])) < 1e-2


def test_the_static_state_is_the_rigid_one_with_rear_bushings(problem, hp, bushings, rigid):
    """Front and rear corners in bushings, each right one the mirrored left: every corner's
    preload is its own static force, so at ay = 0 none deflects and the state is the rigid car's,
    while at 4 m/s² all four deflect."""
    g = graph(problem, bushings, [REAR_TOE_LINK])
    curve, reference = g.solve(hp, np.array([0.0, 4.0]), grip=False), rigid[1].states[0]
    z, g_rigid = curve.states[0], rigid[0]
    for i, w in enumerate(WHEELS):
        a, ar, n_q = g._starts[i], g_rigid._starts[i], g._corner_of(w).compliant.n_q
        assert np.max(np.abs(z[a : a + 8] - reference[ar : ar + 8])) < 1e-12, w
        assert np.max(np.abs(z[a + 8 : a + 8 + n_q])) < 1e-12, w
        assert np.max(np.abs(curve.states[1][a + 8 : a + 8 + n_q])) > 1e-5, w
    assert np.max(np.abs(z[-4:] - reference[-4:])) < 1e-12


def test_five_whole_car_balances(problem, compliant):
    """From the reported loads and contact points alone, as tests/test_vehicle_equilibrium.py."""
    g, curve = compliant
    car = problem.vehicle
    h8 = np.array(problem.hardpoints_mm["h8"])
    # a level design ground: the front and rear contact points at one height
    rear_centre = dict(problem.load_case.rear.hardpoints_mm)["wheel_centre"]
    ground = h8[2] - car.loaded_radius_mm
    cog = 1e-3 * np.array([h8[0] + car.cog_behind_front_axle_mm, 0, ground + car.cog_height_mm])
    assert rear_centre[2] - problem.load_case.rear.loaded_radius_mm == pytest.approx(ground, abs=1e-9)
    weight = car.mass_kg * G
    rows = 0
    for row, _, _, _ in balanced_rows(curve, cog, car.mass_kg, car.cog_height_mm):
        rows += 1
        for w in WHEELS:
            assert abs(row[f"{w}_q_N"]) < 1e-9 * weight  # each held coordinate's balance
    assert rows == len(curve.ay_mps2)


# -- compliance steer against the rig --------------------------------------------------------------


def _rig_steer_per_load(problem, bushings, fz):
    """The rig's toe change [rad] per unit load on the left corner under the static load ``fz``
    [N] (as the car's corner at ay = 0): a force at the contact point (x, y, z) [N], a moment (x,
    y, z) [N m], by central differences of the rig's solutions."""
    rig = KCRig(problem, bushings)
    hp = flat_m(problem.hardpoints_mm)
    out = []
    for k in (0, 1, 2, 6, 7, 8):
        step = 100.0 if k < 3 else 10.0
        loads = [np.zeros(9), np.zeros(9)]
        loads[0][2] = loads[1][2] = fz
        loads[0][k], loads[1][k] = loads[0][k] + step, loads[1][k] - step
        toe = [rig.pose(hp, v)[0]["toe_deg"] for v in loads]
        out.append(math.radians(toe[0] - toe[1]) / (2 * step))
    return np.array(out)


def _patch_shift(g, z, hp, w):
    """Where the contact point (the wheel circle's lowest point on the ground) is on the wheel:
    its offset from the knuckle's material point that was there at design [m], corner frame."""
    from suspopt.model.vehicle import BODY, ground_normal

    i, cc = WHEELS.index(w), g._corner_of(w).compliant
    zs = m.sym("z", g.n_unknowns)
    x = zs[g._starts[i] : g._starts[i] + 7]
    n = ground_normal(zs[BODY.index("roll_rad")], g.design_pitch + zs[BODY.index("pitch_rad")])
    n = m.vertcat(n[0], -n[1], n[2]) if w[1] == "r" else n
    shift = cc.corner.contact_point(x, n) - cc.material_points(x)[0]
    return m.to_numpy(m.Function("shift", [zs, g.hp], [shift])(z, hp)).ravel()


def _load_rates(g, curve, hp, axle):
    """Each wheel's load on its knuckle per m/s² at ay = 0 in its corner's own frame, as the rig
    takes it (a force at the material point at the design contact point, a moment): (Fx, Fy, Fz,
    Mx, My, Mz) rates of the tyre's force and moment and of the bar's force, from the reported
    rates, and the moment of the static load as the contact point moves round the wheel (it stays
    the lowest point as the wheel steers and the ground tilts)."""
    dz, dout = g.tangent(curve.states[0], 0.0, hp)
    d, dz = OUT.unpack(m.to_numpy(dout).ravel()), m.to_numpy(dz).ravel()
    row = row_at(curve, 0)
    bar = float(m.Function("k", [g.hp], [m.SX(g.axles[axle].bar_N_per_m)])(hp))
    rates = {}
    for w in [w for w in WHEELS if w[0] == axle[0]]:
        other = WHEELS[WHEELS.index(w) ^ 1]
        roll, pitch = math.radians(d["roll_deg"]), math.radians(d["pitch_deg"])
        fz = row[f"{w}_fz_N"]
        # F = Fy lat + Fz n: at ay = 0, n = z, lat = -y (the thesis tyre's body axis), Fy = 0
        force = np.array([fz * pitch, -d[f"{w}_fy_N"] - fz * roll, d[f"{w}_fz_N"]])
        force[2] += -bar * 1e-3 * (d[f"{w}_travel_mm"] - d[f"{other}_travel_mm"])
        moment = np.array([0.0, 0.0, d[f"{w}_mz_Nm"]])
        if w[1] == "r":  # the mirror frame: F -> (Fx, -Fy, Fz), a moment -> -(Mx, -My, Mz)
            force, moment = force * np.array([1, -1, 1]), -moment * np.array([1, -1, 1])
        eps = 1e-3  # [m/s²] along the tangent: the shift is smooth, its central difference exact to 1e-6
        shift = (_patch_shift(g, curve.states[0] + eps * dz, hp, w)
                 - _patch_shift(g, curve.states[0] - eps * dz, hp, w)) / (2 * eps)  # fmt: skip
        moment += np.cross(shift, [0.0, 0.0, fz])
        rates[w] = np.concatenate([force, moment])
    return rates


def _static_toe_per_rack(problem, bushings, fz):
    """d/ds of the toe [rad] that the static load ``fz`` [N] at the contact point adds on the rig
    with its rack at travel s (the load's moment about the steering axis changes as the wheel
    steers: its jacking torque), by central differences of the rig's equilibrium."""
    from suspopt import corners
    from suspopt.core.geometry import wheel_angles
    from suspopt.corners.compliance import CompliantCorner

    corner = corners.get(problem.suspension).corner.build(
        m.DM(flat_m(problem.hardpoints_mm)), problem.vehicle.loaded_radius_mm * 1e-3,
        math.radians(problem.static_camber_deg), math.radians(problem.static_toe_deg), outboard=-1.0,
    )  # fmt: skip
    cc = CompliantCorner(corner, bushings)
    z, rack = m.sym("z", 14 + cc.n_q), m.sym("s")

    def rig(load):
        eq = cc.equilibrium(z, m.DM([0, 0, load, 0, 0, 0, 0, 0, 0]), corner.design_coordinate, rack)
        return m.rootfinder("rig", m.Function("g", [z, rack], [eq]), tol=1e-14, max_iter=40)

    toe = m.Function("toe", [z], [wheel_angles(corner.spin_axis(cc.unpack(z)[0]))[1]])
    # with no load the rig's pose is the rigid corner's at that rack travel: its kinematic toe
    loaded, kinematic, h = rig(fz), rig(0.0), 1e-5
    added = [float(toe(loaded(cc.start(), v))) - float(toe(kinematic(cc.start(), v))) for v in (h, -h)]
    return (added[0] - added[1]) / (2 * h)


def _compliance_steer_rate(problem, g, curve, hp, axle, rig_problem, bushings):
    """The axle's mean road-wheel steer [deg] per m/s² from its bushings: the rig's toe per unit
    load times each wheel's load per m/s², and for the steered front the static load's toe per
    rack travel times the rack's rate (the right wheel's rack travel is -s in its mirror frame);
    toe-in of the left wheel steers right, of the right wheel left."""
    wheels = [w for w in WHEELS if w[0] == axle[0]]
    fz = curve.columns[f"{wheels[0]}_fz_N"][0]
    per_load = _rig_steer_per_load(rig_problem, bushings, fz)
    rates = _load_rates(g, curve, hp, axle)
    left, right = (per_load @ rates[w] for w in wheels)
    if axle == "front":
        rack = 1e-3 * _rate(g, curve, hp, "rack_travel_mm")  # [m per m/s²]
        jacking = _static_toe_per_rack(rig_problem, bushings, fz)
        left, right = left + jacking * rack, right - jacking * rack
    return math.degrees(-left + right) / 2


@pytest.fixture(scope="module")
def stiff_rigid(problem, hp):
    """The car on springs and bars x 1e3: a thousandth of the travel and roll, so the rig (held at its design
    travel, loads at the design contact point) sees what the car's corners see."""
    g = graph(problem, stiff=1e3)
    return g, g.solve(hp, GRID[:3], grip=False)


def test_front_compliance_steer_is_the_rigs(problem, hp, bushings, stiff_rigid):
    """With the inner track-rod bushing alone (one degree of freedom: the knuckle turns about the
    steering axis against it) the front wheels steer by the rig's toe per load times their loads.
    The road-wheel steer still comes from the tyres' slip (it barely moves); the rack, and so the
    steering wheel, makes up the compliance steer: the ISO understeer gradient changes by minus
    G times its rate (plus the road-wheel gradient's own small change)."""
    h7 = [b for b in bushings if b.joint == "h7"]
    g = graph(problem, h7, stiff=1e3)
    curve = g.solve(hp, GRID[:3], grip=False)
    assert curve.converged.all()
    p, p0 = curve.performance, stiff_rigid[1].performance
    steer = _compliance_steer_rate(problem, g, curve, hp, "front", problem, h7)
    road = p["road_wheel_understeer_gradient_deg_per_g"] - p0["road_wheel_understeer_gradient_deg_per_g"]
    change = p["understeer_gradient_deg_per_g"] - p0["understeer_gradient_deg_per_g"]
    print(f"front compliance steer {G * steer:.6f} deg/g; understeer "
          f"{p0['understeer_gradient_deg_per_g']:.6f} -> {p['understeer_gradient_deg_per_g']:.6f} deg/g "
          f"(change {change:.6f}, expected "
          f"{road - G * steer:.6f}); road wheel change {road:.6f}")
    assert abs(G * steer) > 0.01  # a real compliance steer [deg/g]
    assert abs(road) < 0.05 * abs(G * steer)
    assert change == pytest.approx(road - G * steer, rel=TOL_STEER)


def test_rear_toe_link_compliance_steer(problem, hp, stiff_rigid):
    """A rear toe-link bushing: the rear wheels steer by the rig's toe per load times their loads.
    The outer (right) rear wheel's lateral force points inboard, and this toe link, ahead of the
    wheel centre, gives way to it: the wheel toes out, steering out of the turn, as the inner one
    toes in; the rear steers against the front, which is oversteer: the road-wheel understeer
    gradient (the bicycle model's, plus the rear steer per g) falls by G times that steer."""
    g = graph(problem, rear=[REAR_TOE_LINK], stiff=1e3)
    curve = g.solve(hp, GRID[:3], grip=False)
    assert curve.converged.all()
    p, p0 = curve.performance, stiff_rigid[1].performance
    steer = _compliance_steer_rate(problem, g, curve, hp, "rear", rear_corner_problem(problem),
                                   [REAR_TOE_LINK])  # fmt: skip
    d_rear = G * (_rate(g, curve, hp, "mean_rear_steer_deg") - _rate(*stiff_rigid, hp, "mean_rear_steer_deg"))
    change = p["road_wheel_understeer_gradient_deg_per_g"] - p0["road_wheel_understeer_gradient_deg_per_g"]
    print(f"rear compliance steer {G * steer:.6f} deg/g (model {d_rear:.6f}); road-wheel understeer "
          f"{p0['road_wheel_understeer_gradient_deg_per_g']:.6f} -> "
          f"{p['road_wheel_understeer_gradient_deg_per_g']:.6f} deg/g (change {change:.6f})")
    toe_link = dict(problem.load_case.rear.hardpoints_mm)
    assert toe_link["inner_track_rod"][0] < toe_link["wheel_centre"][0]  # ahead of the axle (x rearward)
    assert G * steer < -0.01  # out of the turn
    assert d_rear == pytest.approx(G * steer, rel=TOL_STEER)
    assert change == pytest.approx(G * steer, rel=TOL_STEER)


def _rate(g, curve, hp, key):
    _, dout = g.tangent(curve.states[0], 0.0, hp)
    return OUT.unpack(m.to_numpy(dout).ravel())[key]


def uncommented_example(text: str) -> str:
    """The car file with its commented example bushings (the block from ``# [bushings.h1]`` on) live."""
    start = text.index("# [bushings.h1]")
    lines = [line[2:] if line.startswith("# ") else ("" if line == "#" else line)
             for line in text[start:].splitlines()]  # fmt: skip
    return text[:start] + "\n".join(lines) + "\n"


def test_the_car_file_example_bushings_solve(bushings):
    """problems/thesis_vehicle.toml carries example bushings as a commented block: made live they
    are the front corner's of thesis_mcpherson_bushings.toml and five rear ones, and the car solves
    with them, its rear steering out of the turn more than the rigid car's (the rig's negative
    lateral-force steer of the rear, the comment's compliance oversteer)."""
    doc = tomllib.loads(uncommented_example(CAR.read_text()))
    live = problem_from_dict(doc, "thesis_vehicle.toml (example bushings)")
    assert live.bushings == bushings
    rear = live.load_case.rear.bushings
    assert [b.joint for b in rear] == ["lower_front_pivot", "lower_rear_pivot", "upper_front_pivot",
                                       "upper_rear_pivot", "inner_track_rod"]  # fmt: skip
    corner = rear_corner_problem(live)
    rear_rig, rear_hp = KCRig(replace(corner, bushings=rear)), flat_m(corner.hardpoints_mm)
    toe = [rear_rig.pose(rear_hp, np.array([0, f, 0, 0, 0, 0, 0, 0, 0]))[0]["toe_deg"] for f in (-1e3, 1e3)]
    assert toe[1] - toe[0] < 0  # toe-out under the outer wheel's inboard force
    hp = flat_m(live.hardpoints_mm)
    grid = np.array([0.0, 2.0, 4.0])
    rigid = graph(live).solve(hp, grid, grip=False)
    soft = graph(live, live.bushings, rear).solve(hp, grid, grip=False)
    assert soft.converged.all()
    steer = [c.columns["mean_rear_steer_deg"][-1] for c in (rigid, soft)]
    assert steer[1] < steer[0]


def test_suspopt_kc_puts_the_rear_corner_on_the_rig(tmp_path, capsys):
    """`suspopt kc --axle rear` tests the whole car's rear corner in its [rear.bushings.JOINT]: the
    values are those of the rig built on the rear corner as a problem of its own."""
    import pandas as pd

    from suspopt.cli import main

    live = tmp_path / "car.toml"
    live.write_text(uncommented_example(CAR.read_text()))
    out = tmp_path / "kc"
    assert main(["kc", str(live), "--axle", "rear", "--out", str(out), "--points", "3"]) == 0
    values = dict(pd.read_csv(out / "kc_values.csv").itertuples(index=False))
    problem = load_problem(live)
    corner = rear_corner_problem(problem)
    rig, hp = KCRig(replace(corner, bushings=problem.load_case.rear.bushings)), flat_m(corner.hardpoints_mm)
    plus, minus = (rig.pose(hp, np.array([0, f, 0, 0, 0, 0, 0, 0, 0]))[0]["toe_deg"] for f in (2e3, -2e3))
    assert values["lateral_steer_deg_per_kN"] == pytest.approx((plus - minus) / 4.0, rel=1e-9)
    capsys.readouterr()
    assert main(["kc", str(CAR), "--axle", "rear", "--out", str(out)]) == 2
    assert "no [rear.bushings.JOINT] tables" in capsys.readouterr().err
    assert main(["kc", str(live), "--axle", "rear", "--offset", "h3_dz_mm=1", "--out", str(out)]) == 2
    assert "--offset: the rear corner's hardpoints and bushing rates are not design variables" in (
        capsys.readouterr().err)
    assert main(["kc", str(live), "--axle", "rear", "--offset", "h1_radial_pct=10", "--out", str(out)]) == 2
    assert "hardpoints and bushing rates are not design variables" in capsys.readouterr().err
