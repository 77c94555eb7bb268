"""Rotational bushing rates (docs/model.md §12.1): torsional and conical rates at the wishbone
pivots, a conical rate at the strut top mount; a hand value of the wheel rate they give, an
independent energy minimisation of the rig, Maxwell-Betti, the file's keys."""

from __future__ import annotations

import math
import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from suspopt import corners
from suspopt.core import maths as m
from suspopt.corners.base import material_velocity
from suspopt.corners.compliance import Bushing, CompliantCorner
from suspopt.corners.hardpoints import flat_m
from suspopt.errors import ProblemError
from suspopt.io.problem import load_problem, problem_from_dict, problem_to_toml
from suspopt.model.compliant import KCRig, load_vector
from tests.test_compliance import _angles_deg, _energy_minimum

ROOT = Path(__file__).resolve().parents[1]
BUSHED = ROOT / "problems" / "thesis_mcpherson_bushings.toml"
LOTUS = ROOT / "problems" / "lotus_double_wishbone.toml"
TURNING = (  # made up: the thesis corner's bushings with rotational rates added
    Bushing("h1", 6000.0, 1000.0, None, 60.0, 40.0), Bushing("h2", 1500.0, 500.0, None, 30.0, 20.0),
    Bushing("h4", 1500.0, 800.0, None, 0.0, 25.0), Bushing("h7", 5000.0, 4000.0),
)  # fmt: skip


def corner_of(problem):
    hp = m.DM(flat_m(problem.hardpoints_mm))
    return corners.get(problem.suspension).corner.build(
        hp, problem.vehicle.loaded_radius_mm * 1e-3, math.radians(problem.static_camber_deg),
        math.radians(problem.static_toe_deg), outboard=-1.0)  # fmt: skip


@pytest.mark.parametrize("kind", ["mcpherson", "double_wishbone"])
def test_the_torsional_rate_gives_the_hand_wheel_rate(kind):
    """Only the pivots' torsional rates (the translational ones a million times stiffer than
    usual), the held coordinate free, a small vertical force F at the contact patch: the wheel
    rises by F / K with K = k_t (dtheta/dz)^2, k_t the sum of the wishbone's pivot rates [N m/rad]
    and dtheta/dz the wishbone's swing per unit rise of the contact point, from the rigid corner's
    own kinematics by central differences (to 1e-3: the second order in F)."""
    problem = load_problem(BUSHED) if kind == "mcpherson" else load_problem(LOTUS)
    pivots = ("h1", "h2") if kind == "mcpherson" else ("lower_front_pivot", "lower_rear_pivot")
    ball = "h3" if kind == "mcpherson" else "lower_ball_joint"
    rates = (80.0, 40.0)  # N m/deg
    bushings = [Bushing(j, 6e9, 1e9, None, k, 0.0) for j, k in zip(pivots, rates, strict=True)]
    corner = corner_of(problem)
    cc = CompliantCorner(corner, bushings)
    n_q = cc.n_q
    force = 10.0  # N, up
    u = m.sym("u", 15 + n_q)
    x, length, q, lam = u[0:7], u[7], u[8:8 + n_q], u[8 + n_q:]
    contact0, _ = cc.material_points(corner.design_pose())
    contact, _ = cc.material_points(x)

    def power(xd):
        return force * material_velocity(x, xd, contact)[2]

    eq = cc.loaded_equations(x, length, q, lam, 0.0, power)
    rows = m.vertcat(eq["closure"], eq["pose"], eq["bushings"], eq["length"] / 1e3)
    solve = m.rootfinder("wheel_rate", m.Function("g", [u, m.sym("p")], [rows]), tol=1e-14, max_iter=40)
    start = m.vertcat(corner.design_pose(), corner.design_coordinate, m.DM.zeros(n_q + 7))
    sol = solve(start, 0)
    assert float(m.norm_inf(m.Function("r", [u], [rows])(sol))) < 1e-12
    rise = float(m.Function("z", [u], [contact[2] - contact0[2]])(sol))
    # the hand side: the rigid corner swung by its held coordinate
    xs, ls = m.sym("xs", 7), m.sym("ls")
    kin = m.rootfinder("kin", m.Function("k", [xs, ls], [corner.residual(xs, ls, 0)]), tol=1e-14, max_iter=40)
    p1, p2 = (np.array(corner.points[h], dtype=float).ravel() for h in pivots)
    axis = (p1 - p2) / np.linalg.norm(p1 - p2)

    def swing_and_rise(length_m):
        pose = kin(corner.design_pose(), length_m)
        arm = m.to_numpy(corner.knuckle_points(pose)[ball]).ravel() - p1
        arm0 = np.array(corner.points[ball], dtype=float).ravel() - p1
        arm, arm0 = (a - np.dot(a, axis) * axis for a in (arm, arm0))
        angle = math.atan2(np.dot(axis, np.cross(arm0, arm)), np.dot(arm0, arm))
        z = float(m.to_numpy(cc.material_points(pose)[0])[2, 0] - float(contact0[2]))
        return angle, z

    h = 1e-5
    (a1, z1), (a2, z2) = swing_and_rise(float(corner.design_coordinate) + h), swing_and_rise(
        float(corner.design_coordinate) - h)
    stiffness = sum(rates) * 180 / math.pi * ((a1 - a2) / (z1 - z2)) ** 2
    assert rise > 0
    assert rise == pytest.approx(force / stiffness, rel=1e-3)


def _turning(kind):
    if kind == "mcpherson":
        return replace(load_problem(BUSHED), bushings=TURNING)
    dw = (Bushing("lower_front_pivot", 15000, 3000, None, 50.0, 30.0),
          Bushing("lower_rear_pivot", 5000, 1500),
          Bushing("upper_front_pivot", 9000, 2500, None, 20.0, 10.0), Bushing("upper_rear_pivot", 9000, 2500),
          Bushing("inner_track_rod", 15000, 12000))  # fmt: skip
    return replace(load_problem(LOTUS), bushings=dw)


@pytest.mark.parametrize("kind", ["mcpherson", "double_wishbone"])
def test_the_rig_with_rotational_rates_agrees_with_an_energy_minimisation(kind):
    """The rig's equilibrium with rotational rates against SLSQP on the same total potential (the
    rotational energy in it), to 1e-6 deg and mm; and the rates do change the rig's result."""
    problem = _turning(kind)
    loads = load_vector("lateral", 2000.0) + load_vector("aligning", 150.0)
    (axle0, contact0), (axle, contact) = _energy_minimum(problem, loads)
    toe, camber = np.subtract(_angles_deg(axle), _angles_deg(axle0))
    hp = flat_m(problem.hardpoints_mm)
    out = KCRig(problem).pose(hp, loads)[0]
    assert abs(out["toe_deg"] - toe) < 1e-6 and abs(out["camber_deg"] - camber) < 1e-6
    moved = [out[f"contact_d{c}_mm"] for c in "xyz"]
    np.testing.assert_allclose(moved, (contact - contact0) * 1e3, atol=1e-6)
    plain = [replace(b, torsional_Nm_per_deg=0.0, conical_Nm_per_deg=0.0) for b in problem.bushings]
    assert abs(KCRig(problem, plain).pose(hp, loads)[0]["camber_deg"] - out["camber_deg"]) > 1e-4


def test_the_compliance_matrix_with_rotational_rates_is_symmetric():
    problem = _turning("mcpherson")
    c = KCRig(problem).compliance_matrix(flat_m(problem.hardpoints_mm), load_vector("lateral", 1500.0))
    assert np.abs(c - c.T).max() <= 1e-9 * np.abs(c).max()


def test_the_rotational_rates_are_read_written_and_checked():
    doc = tomllib.loads(BUSHED.read_text())
    doc["bushings"]["h1"]["torsional_Nm_per_deg"] = 60.0
    doc["bushings"]["h4"]["conical_Nm_per_deg"] = 25.0
    problem = problem_from_dict(doc, "p.toml")
    assert problem.bushings[0].torsional_Nm_per_deg == 60.0 and problem.bushings[2].conical_Nm_per_deg == 25.0
    assert problem_from_dict(tomllib.loads(problem_to_toml(problem))).bushings == problem.bushings
    for joint, key, says in (("h4", "torsional_Nm_per_deg", "the top mount's bearing"),
                             ("h7", "conical_Nm_per_deg", "this joint stays a ball joint"),
                             ("h1", "conical_Nm_per_deg", "must be a finite rate >= 0")):  # fmt: skip
        bad = tomllib.loads(BUSHED.read_text())
        bad["bushings"][joint][key] = -1.0 if joint == "h1" else 10.0
        with pytest.raises(ProblemError, match=f"p.toml: bushings.{joint}.{key}: .*{says}"):
            problem_from_dict(bad, "p.toml")


def test_the_top_mount_cone_resists_the_steering_at_the_rigid_limit():
    """The strut turns with the knuckle about the steering axis, not about its own, so steering tilts
    it: with the translational rates a million times stiffer the axle's poses are the rigid ones,
    and the conical rate k_c at h4 adds -dU/ds of each wheel to the rack force, U = 1/2 k_c
    |a0 x a|^2 with a the strut axis of the rigid corner at the rack travel s (its held coordinate
    held), by central differences of the rigid kinematics."""
    from suspopt.loadcases.steady_turn import G
    from suspopt.model.axle import POINT, AxleGraph

    bushed, k_c, ay = load_problem(BUSHED), 25.0, 7.0
    stiff = tuple(b.scaled(1e6) for b in bushed.bushings)
    cone = tuple(replace(b, conical_Nm_per_deg=k_c) if b.joint == "h4" else b for b in stiff)
    force = [POINT.unpack(m.to_numpy(AxleGraph(p).point(p.design_vector(), ay, 0.0)).ravel())["rack_force_N"]
             for p in (replace(bushed, bushings=cone), replace(bushed, bushings=stiff))]  # fmt: skip
    rigid = replace(bushed, bushings=())
    g, hp = AxleGraph(rigid), flat_m(rigid.hardpoints_mm)
    h4, h5 = (np.array(rigid.hardpoints_mm[k], dtype=float) for k in ("h4", "h5"))
    a0 = (h4 - h5) / np.linalg.norm(h4 - h5)

    def energy(y, s):
        x = m.to_numpy(g.kinematics(hp, float(y[7]), s, y[:7])).ravel()
        e0, ev = x[3], x[4:7]  # the strut axis turned by the pose's quaternion (Euler-Rodrigues)
        a = a0 + 2 * e0 * np.cross(ev, a0) + 2 * np.cross(ev, np.cross(ev, a0))
        return 0.5 * k_c * 180 / math.pi * np.sum(np.cross(a0, a) ** 2)

    roll, h = math.radians(rigid.vehicle.roll_gradient_deg_per_g) / G * ay, 1e-6
    rates = []
    for r in (roll, -roll):  # inner, outer (the mirrored corner on the ground rolled the other way)
        y = m.to_numpy(g.roll_solver(g.design_guess(hp), r, hp)).ravel()
        rates.append((energy(y, h) - energy(y, -h)) / (2 * h))
        if r == roll:
            steer = np.sign(float(g.corner_values(hp, y, r, m.DM([0, 1, 0]))["steer_rate_rad_per_m"]))
    change = -steer * (-rates[0] + rates[1])
    assert abs(change) > 5.0  # N: not the rigid corner's
    assert force[0] - force[1] == pytest.approx(change, rel=1e-5)
