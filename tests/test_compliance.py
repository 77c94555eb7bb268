"""The compliant corner (docs/model.md §12): bushings in the problem file, the rig's equilibrium
against its limits, a hand solution, Maxwell-Betti and an independent energy minimisation."""

from __future__ import annotations

import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import minimize

from suspopt import corners
from suspopt.core import maths as m
from suspopt.corners.compliance import Bushing, CompliantCorner
from suspopt.corners.hardpoints import flat_m
from suspopt.errors import ProblemError
from suspopt.io.problem import load_problem, problem_from_dict, problem_to_toml
from suspopt.model.compliant import KCRig, kc_tests, load_vector

ROOT = Path(__file__).resolve().parents[1]
RIGID = ROOT / "problems" / "thesis_mcpherson.toml"
BUSHED = ROOT / "problems" / "thesis_mcpherson_bushings.toml"
DOUBLE_WISHBONE = ROOT / "problems" / "lotus_double_wishbone.toml"
DW_BUSHINGS = (
    Bushing("lower_front_pivot", 15000, 3000), Bushing("lower_rear_pivot", 5000, 1500),
    Bushing("upper_front_pivot", 9000, 2500), Bushing("upper_rear_pivot", 9000, 2500),
    Bushing("inner_track_rod", 15000, 12000), Bushing("rack", 24000, 18000, (0.0, 1.0, 0.1)),
)  # fmt: skip


@pytest.fixture(scope="module")
def bushed():
    return load_problem(BUSHED)


@pytest.fixture(scope="module")
def rig(bushed):
    return KCRig(bushed)


def doc_with(bushings: dict) -> dict:
    doc = tomllib.loads(RIGID.read_text())
    doc["bushings"] = bushings
    return doc


# -- the problem file -----------------------------------------------------------------------------


def test_without_bushings_the_problem_keys_as_before():
    plain = load_problem(RIGID)
    assert plain.bushings == ()
    fields = ("suspension", "vehicle", "tyre", "load_case", "performance", "static_camber_deg",
              "static_toe_deg")  # fmt: skip
    assert plain.model_key() == tuple(getattr(plain, k) for k in fields)
    same = load_problem(BUSHED)
    assert same.hardpoints_mm == plain.hardpoints_mm
    assert same.model_key()[:-1] == plain.model_key() and same.model_key()[-1] == same.bushings


def test_bushings_are_read_written_and_turned_with_the_frame():
    doc = doc_with({"h4": {"radial_N_per_mm": 1500, "axial_N_per_mm": 800, "axis": [0.1, -0.2, 1.0]}})
    problem = problem_from_dict(doc, "p.toml")
    assert problem.bushings == (Bushing("h4", 1500, 800, (0.1, -0.2, 1.0)),)
    assert problem_from_dict(tomllib.loads(problem_to_toml(problem))).bushings == problem.bushings
    iso = tomllib.loads(problem_to_toml(problem))
    iso["problem"]["frame"] = "iso8855"
    iso["hardpoints"] = {h: [-p[0], -p[1], p[2]] for h, p in iso["hardpoints"].items()}
    iso["bushings"]["h4"]["axis"] = [-0.1, 0.2, 1.0]
    assert problem_from_dict(iso).bushings == problem.bushings


@pytest.mark.parametrize("bushings, says", [
    ({"h3": {"radial_N_per_mm": 1, "axial_N_per_mm": 1}}, "p.toml: bushings.h3: not a bushed joint"),
    ({"h1": {"radial_N_per_mm": 1}}, "bushings.h1.axial_N_per_mm: missing"),
    ({"h1": {"radial_N_per_mm": 0, "axial_N_per_mm": 1}}, "bushings.h1.radial_N_per_mm: must be a finite"),
    ({"h1": {"radial_N_per_mm": 1, "axial_N_per_mm": 1, "conical": 3}}, "bushings.h1.conical: unknown key"),
    ({"h1": {"radial_N_per_mm": 1, "axial_N_per_mm": 1, "axis": [1, 0, 0]}}, "pivot axis; leave it out"),
    ({"h4": {"radial_N_per_mm": 1, "axial_N_per_mm": 1, "axis": [0, 0, 0]}}, "bushings.h4.axis: must not"),
    ({"h4": {"radial_N_per_mm": 1, "axial_N_per_mm": 1, "axis": [0, 1]}}, "bushings.h4.axis: expected"),
    ({"h4": 3}, "bushings.h4: expected a table"),
])  # fmt: skip
def test_bad_bushings_are_named(bushings, says):
    with pytest.raises(ProblemError, match=says.replace("(", r"\(").replace(".", r"\.")):
        problem_from_dict(doc_with(bushings), "p.toml")


# -- the equilibrium ------------------------------------------------------------------------------


@pytest.fixture(scope="module", params=["mcpherson", "double_wishbone"])
def case(request, bushed, rig):
    """(problem with bushings, its rig) of each corner type; the double wishbone's rates made up."""
    if request.param == "mcpherson":
        return bushed, rig
    problem = replace(load_problem(DOUBLE_WISHBONE), bushings=DW_BUSHINGS)
    return problem, KCRig(problem)


def test_the_rigid_corner_is_the_limit(case):
    """Body held, held coordinate and rack held: the rigid corner does not move under the loads, so
    the compliant one must move as 1/rates and vanish at rates x 1e6 (to 1e-6 of its own motion, in
    deg and mm)."""
    problem, rig = case
    hp = flat_m(problem.hardpoints_mm)
    loads = load_vector("lateral", 2000.0) + load_vector("aligning", 200.0)

    def outputs(r):
        return np.array(list(r.pose(hp, loads)[0].values()))

    base = outputs(rig)
    stiff = {f: outputs(KCRig(problem, [b.scaled(f) for b in problem.bushings])) for f in (1e3, 1e6)}
    assert np.abs(base).max() > 0.01
    assert np.abs(stiff[1e6]).max() < 1e-6 * max(1.0, np.abs(base).max())
    # as 1/rates: the same to within the geometric nonlinearity of the softest corner
    np.testing.assert_allclose(stiff[1e3] * 1e3, base, atol=0.02 * np.abs(base).max())
    np.testing.assert_allclose(stiff[1e6] * 1e6, stiff[1e3] * 1e3, rtol=1e-3, atol=1e-6)
    assert np.abs(list(KCRig(problem, ()).pose(hp, loads)[0].values())).max() < 1e-12  # no bushing


def test_the_compliance_matrix_is_symmetric(case):
    problem, rig = case
    hp = flat_m(problem.hardpoints_mm)
    for loads in (np.zeros(9), load_vector("lateral", 2000.0) + load_vector("aligning", -150.0)):
        c = rig.compliance_matrix(hp, loads)
        assert np.abs(c).max() > 1e-6
        assert np.abs(c - c.T).max() <= 1e-9 * np.abs(c).max()


def _unit(v):
    return v / np.linalg.norm(v)


@pytest.mark.parametrize("kind, series",
                         [("mcpherson", False), ("mcpherson", True), ("double_wishbone", False)])  # fmt: skip
def test_a_single_bushing_in_the_track_rod_gives_the_hand_value(bushed, kind, series):
    """Only the inner track-rod joint in an isotropic bushing of rate k: the knuckle can only turn
    about the steering axis (unit u, through the lower point a: h3-h4, or the two ball joints), by
    psi = M_u / (k l^2) with l = ((o - a) x t) . u the steering arm about it (o the outer track-rod
    joint, t the track rod's direction), so the contact-patch compliance is g g^T / (k l^2) with
    g = (u x (c0 - a), u), c0 the design contact point (the wheel centre plus the loaded radius
    toward the ground across the spin axis). Two bushings of 2k in series (the joint and the rack
    housing, which moves it too) are one of k."""
    k = 2000.0  # N/mm
    problem = bushed if kind == "mcpherson" else load_problem(DOUBLE_WISHBONE)
    p = {h: np.array(v) * 1e-3 for h, v in problem.hardpoints_mm.items()}
    if kind == "mcpherson":
        lower, upper, outer, inner, centre = (p[h] for h in ("h3", "h4", "h6", "h7", "h8"))
        axle = np.array([0.0, -1.0, 0.0])  # no static camber or toe
    else:
        lower, upper, outer, inner, centre = (p[h] for h in (
            "lower_ball_joint", "upper_ball_joint", "outer_track_rod", "inner_track_rod", "wheel_centre"))
        axle = _unit(p["wheel_centre"] - p["spindle"])
    u, t = _unit(upper - lower), _unit(outer - inner)
    arm = np.dot(np.cross(outer - lower, t), u)
    up = np.array([0.0, 0.0, 1.0])
    c0 = centre - problem.vehicle.loaded_radius_mm * 1e-3 * _unit(up - np.dot(up, axle) * axle)
    g = np.concatenate([np.cross(u, c0 - lower), u])
    hand = np.outer(g, g) / (k * 1e3 * arm**2)
    joint = "h7" if kind == "mcpherson" else "inner_track_rod"
    pair = [Bushing(joint, 2 * k, 2 * k), Bushing("rack", 2 * k, 2 * k)]
    rig = KCRig(problem, pair if series else [Bushing(joint, k, k)])
    np.testing.assert_allclose(rig.compliance_matrix(flat_m(problem.hardpoints_mm), np.zeros(9)), hand,
                               rtol=1e-9, atol=1e-12 * np.abs(hand).max())  # fmt: skip


def _energy_minimum(problem, loads):
    """The same equilibrium found independently: the total potential minimised over (pose,
    deflections) subject to the closure, by SLSQP (mm and milli-quaternion units). Returns the
    spin axis and the contact-patch point, at the design and at the minimum."""
    hp = m.DM(flat_m(problem.hardpoints_mm))
    kind = corners.get(problem.suspension).corner
    corner = kind.build(hp, problem.vehicle.loaded_radius_mm * 1e-3, np.radians(problem.static_camber_deg),
                        np.radians(problem.static_toe_deg), outboard=-1.0)  # fmt: skip
    cc = CompliantCorner(corner, problem.bushings)
    v = m.sym("v", 7 + cc.n_q)
    x = corner.design_pose() + v[0:7] * 1e-3
    q = v[7:] * 1e-3
    energy = cc.potential(x, q, m.DM(loads))
    closure = cc.residual(x, q, corner.design_coordinate, 0.0) * 1e3
    f = m.Function("f", [v], [energy, m.jacobian(energy, v)])
    g = m.Function("g", [v], [closure, m.jacobian(closure, v)])
    result = minimize(
        lambda s: float(f(s)[0]), np.zeros(7 + cc.n_q), jac=lambda s: m.to_numpy(f(s)[1]).ravel(),
        constraints={"type": "eq", "fun": lambda s: m.to_numpy(g(s)[0]).ravel(),
                     "jac": lambda s: m.to_numpy(g(s)[1])},
        method="SLSQP", options={"ftol": 1e-12, "maxiter": 500},
    )  # fmt: skip
    assert result.success, result.message
    pose = m.Function("pose", [v], [corner.spin_axis(x), cc.material_points(x)[0]])
    return [[m.to_numpy(a).ravel() for a in pose(s)] for s in (np.zeros(7 + cc.n_q), result.x)]


def _angles_deg(axle):
    """Toe and camber [deg] of an outboard spin axis (docs/model.md §2.6)."""
    toe = np.arctan2(-axle[0], abs(axle[1]))
    return np.degrees(toe), -np.degrees(np.arcsin(axle[2] / np.linalg.norm(axle)))


@pytest.mark.parametrize("test, value", [("lateral", 2000.0), ("aligning", -200.0), ("longitudinal", 2000.0)])
def test_the_rig_agrees_with_an_energy_minimisation(case, test, value):
    problem, rig = case
    loads = load_vector(test, value)
    (axle0, contact0), (axle, contact) = _energy_minimum(problem, loads)
    toe, camber = np.subtract(_angles_deg(axle), _angles_deg(axle0))
    out = rig.pose(flat_m(problem.hardpoints_mm), loads)[0]
    assert abs(out["toe_deg"] - toe) < 1e-6 and abs(out["camber_deg"] - camber) < 1e-6
    moved = [out[f"contact_d{c}_mm"] for c in "xyz"]
    np.testing.assert_allclose(moved, (contact - contact0) * 1e3, atol=1e-6)
    assert abs(out["toe_deg"]) > 1e-3


# -- the command ----------------------------------------------------------------------------------


def test_suspopt_kc_writes_the_rig_values_and_refuses_bad_input(tmp_path, bushed, rig, capsys):
    import pandas as pd

    from suspopt.cli import main

    out = tmp_path / "kc"
    assert main(["kc", str(BUSHED), "--out", str(out), "--points", "3", "--aligning-Nm", "100"]) == 0
    names = {p.name for p in out.iterdir()}
    assert names == {"kc.csv", "kc_values.csv", "kc_steer_lateral.png", "kc_steer_aligning.png"}
    values = dict(pd.read_csv(out / "kc_values.csv").itertuples(index=False))
    hp = flat_m(bushed.hardpoints_mm)
    # a rig's number is the slope between the two end loads, per kN (kN m)
    plus, minus = (rig.pose(hp, load_vector("aligning", s))[0]["toe_deg"] for s in (100.0, -100.0))
    assert values["aligning_steer_deg_per_kNm"] == pytest.approx((plus - minus) / 0.2, rel=1e-9)
    plus, minus = (rig.pose(hp, load_vector("lateral", s))[0]["contact_dy_mm"] for s in (2000.0, -2000.0))
    assert values["lateral_compliance_mm_per_kN"] == pytest.approx((plus - minus) / 4.0, rel=1e-9)
    points = pd.read_csv(out / "kc.csv")
    assert len(points) == 4 * 3
    assert points.converged.all() and (points.residual < 1e-9).all()
    capsys.readouterr()
    assert main(["kc", str(BUSHED), "--out", str(out), "--lateral-N", "0"]) == 2
    assert "--lateral-N: must be in (0, 20000]" in capsys.readouterr().err
    assert main(["kc", str(RIGID), "--out", str(out)]) == 2
    assert "no [bushings.JOINT] tables" in capsys.readouterr().err


def test_suspopt_kc_gives_no_number_for_a_rig_that_does_not_hold(tmp_path, capsys):
    """Bushings of 1 N/mm under 20 kN: the rig's equilibrium does not close at every load (the slopes
    were printed as numbers, 1.6e8 mm/kN). Exit 1, every value empty in kc_values.csv and null in
    the JSON, no figures."""
    import json

    import pandas as pd

    from suspopt.cli import main

    text = BUSHED.read_text("utf-8")
    soft = tmp_path / "soft.toml"
    soft.write_text("\n".join(
        f"{line.split('=')[0].strip()} = 1.0" if line.startswith(("radial_N_per_mm", "axial_N_per_mm"))
        else line for line in text.splitlines()
    ))  # fmt: skip
    assert load_problem(soft).bushings and all(b.radial_N_per_mm == 1.0 for b in load_problem(soft).bushings)
    out = tmp_path / "kc"
    capsys.readouterr()
    assert main(["kc", str(soft), "--lateral-N", "20000", "--points", "3", "--out", str(out), "--json"]) == 1
    doc = json.loads(capsys.readouterr().out)
    assert doc["converged"] is False and set(doc["values"].values()) == {None}
    assert pd.read_csv(out / "kc_values.csv")["number"].isna().all()
    assert not pd.read_csv(out / "kc.csv").converged.all()  # the points say which did not close
    assert {p.name for p in out.iterdir()} == {"kc.csv", "kc_values.csv"}


def test_derivatives_flow_through_the_rootfinder(bushed, rig):
    """d(toe)/d(hardpoints) of the solved pose (implicit-function theorem) against central differences."""
    hp = flat_m(bushed.hardpoints_mm)
    loads = load_vector("lateral", 2000.0)
    h = m.MX.sym("h", hp.size)
    toe = rig.solve(h, loads[0:3], loads[3:6], loads[6:9])[0][0]
    exact = m.to_numpy(m.Function("d", [h], [m.jacobian(toe, h)])(hp)).ravel()
    for i in (0, 5, 11, 20):  # h1x, h2z, h4z, h7z
        diff = central_difference(lambda v: rig.pose(v, loads)[0]["toe_deg"], hp, i, 1e-6)
        assert exact[i] == pytest.approx(diff, rel=1e-5, abs=1e-6 * np.abs(exact).max())
    assert np.abs(exact).max() > 0.1


def central_difference(f, hp, i, step):
    """(f(hp + step e_i) - f(hp - step e_i)) / (2 step), hp a NumPy vector."""
    up, down = hp.copy(), hp.copy()
    up[i] += step
    down[i] -= step
    return (f(up) - f(down)) / (2 * step)


def test_a_double_wishbone_file_takes_its_own_joints():
    doc = tomllib.loads(DOUBLE_WISHBONE.read_text())
    doc["bushings"] = {"upper_rear_pivot": {"radial_N_per_mm": 900, "axial_N_per_mm": 250}}
    assert problem_from_dict(doc, "dw.toml").bushings == (Bushing("upper_rear_pivot", 900, 250),)
    doc["bushings"] = {"h4": {"radial_N_per_mm": 900, "axial_N_per_mm": 250}}
    with pytest.raises(ProblemError, match=r"dw\.toml: bushings\.h4: not a bushed joint of a .*upper_rear"):
        problem_from_dict(doc, "dw.toml")


# -- the rack force of the compliant corner ---------------------------------------------------------


@pytest.mark.parametrize("kind", ["mcpherson", "mcpherson_turning", "double_wishbone"])
def test_the_rack_force_is_the_energy_rate_of_the_rack(bushed, kind):
    """Virtual work: with the loads constant at the knuckle's material points (a potential), the
    compliant corner's rack force -J_s^T lam of :meth:`CompliantCorner.loaded_equations` equals
    -dPi*/ds, Pi* the stored elastic energy minus the loads' work at the equilibrium with the rack
    held at s, by a central difference of two independent solves at s = +-h (to 1e-6)."""
    problem = bushed if kind == "mcpherson" else replace(load_problem(DOUBLE_WISHBONE), bushings=DW_BUSHINGS)
    if kind == "mcpherson_turning":  # made-up rotational rates, the top mount's conical one too
        turns = {"h1": (60.0, 40.0), "h2": (30.0, 20.0), "h4": (0.0, 25.0)}
        problem = replace(bushed, bushings=tuple(
            replace(b, torsional_Nm_per_deg=turns[b.joint][0], conical_Nm_per_deg=turns[b.joint][1])
            if b.joint in turns else b for b in bushed.bushings))
    hp = m.DM(flat_m(problem.hardpoints_mm))
    corner = corners.get(problem.suspension).corner.build(
        hp, problem.vehicle.loaded_radius_mm * 1e-3, np.radians(problem.static_camber_deg),
        np.radians(problem.static_toe_deg), outboard=-1.0)  # fmt: skip
    cc = CompliantCorner(corner, problem.bushings)
    loads = m.DM([0, 2500.0, 4000.0, 300.0, 0, 0, 0, 0, -150.0])  # at the contact, at the centre, moment
    z, s = m.sym("z", 14 + cc.n_q), m.sym("s")
    coordinate = corner.design_coordinate
    x, q, lam = cc.unpack(z)
    g = m.Function("g", [z, s], [cc.equilibrium(z, loads, coordinate, s)])
    solve = m.rootfinder("rf", g, tol=1e-14, max_iter=40)
    start = cc.start()
    pi = m.Function("pi", [z], [cc.potential(x, q, loads)])

    def power(xd):  # the rate of the loads' work, as cc.load_work differentiates it
        c_x, w_x = (m.jacobian(p, x) for p in cc.material_points(x))
        return m.dot(loads[0:3], c_x @ xd) + m.dot(loads[3:6], w_x @ xd) + m.dot(loads[6:9], 2 * xd[4:7])

    rack = m.Function("rack", [z], [cc.loaded_equations(x, coordinate, q, lam, 0.0, power)["rack_force"]])
    z0 = solve(start, 0.0)
    assert float(m.norm_inf(g(z0, 0.0))) < 1e-12
    h = 1e-6
    energy = [float(pi(solve(z0, v))) for v in (h, -h)]
    by_energy = -(energy[0] - energy[1]) / (2 * h)
    assert abs(by_energy) > 50.0  # a real rack force [N]
    assert float(rack(z0)) == pytest.approx(by_energy, rel=1e-6)


def test_a_pose_that_is_not_finite_is_not_converged(bushed, rig):
    """CasADi's inf-norm of a residual skips NaN, so a failed Newton's NaN pose would show a zero
    residual: the rig reports it as NaN, and its tests as not converged."""
    hp = flat_m(bushed.hardpoints_mm)
    out, _, res = rig.pose(hp, load_vector("lateral", 1000.0))
    assert np.isfinite(res) and res < 1e-9

    class Failed:  # the rig's own solve, but the pose of a failed Newton
        joints = rig.joints

        @staticmethod
        def solve(*args):
            values, residual = rig.solve(*args)
            return values * np.nan, residual * 0

        pose = KCRig.pose

    assert np.isnan(Failed().pose(hp, load_vector("lateral", 1000.0))[2])
    assert kc_tests(Failed(), hp, 1000.0, 100.0, 1000.0, points=3)[2] is False
