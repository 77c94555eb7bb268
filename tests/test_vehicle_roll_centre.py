"""The whole car's kinematic roll centres at the solved state, against a second construction."""

import numpy as np
import pytest

from suspopt.core import maths as m
from suspopt.corners.base import POSE_SIZE, STATE_SIZE, pose_origin, pose_quaternion, quaternion_matrix
from suspopt.corners.hardpoints import flat_m
from suspopt.io.problem import rear_corner_problem
from suspopt.model.kinematic_sweeps import travel_curves
from suspopt.model.vehicle import BODY, WHEELS, graph_for, ground_normal


@pytest.fixture(scope="module")
def car(evaluated_car):
    return evaluated_car


def test_straight_ahead_they_are_the_corners_static_roll_centres(car):
    # at ay = 0 the car stands in its design pose: each axle's roll centre is the one the kinematic
    # bump sweep of its corner gives at zero travel
    problem, result = car
    first = result.curve.iloc[0]
    front = travel_curves(problem, travel_mm=[0.0])["roll_centre_height_mm"].iloc[0]
    rear = travel_curves(rear_corner_problem(problem), travel_mm=[0.0])["roll_centre_height_mm"].iloc[0]
    assert first["front_roll_centre_height_mm"] == pytest.approx(front, abs=1e-9)
    assert first["rear_roll_centre_height_mm"] == pytest.approx(rear, abs=1e-9)


def _material_point_velocity(corner, hp_sym, hp, x, length, rack, point, h=1e-6):
    """Velocity per unit held coordinate of the wheel's material point at ``point`` (corner frame), by
    central differences of the closure solved afresh (Newton in NumPy) at length +- h."""
    xs = m.sym("x", POSE_SIZE)
    ends = []
    for dl in (h, -h):
        res = corner.residual(xs, length + dl, rack)
        f = m.Function("f", [xs, hp_sym], [res, m.jacobian(res, xs)])
        y = np.array(x, float)
        for _ in range(30):
            r, j = (m.to_numpy(v) for v in f(y, hp))
            y = y - np.linalg.solve(j, r.ravel())
        ends.append(y)
    e0 = m.to_numpy(quaternion_matrix(pose_quaternion(m.DM(x))))
    local = e0.T @ (point - m.to_numpy(pose_origin(m.DM(x))).ravel())
    pos = [m.to_numpy(pose_origin(m.DM(y))).ravel()
           + m.to_numpy(quaternion_matrix(pose_quaternion(m.DM(y)))) @ local for y in ends]  # fmt: skip
    return (pos[0] - pos[1]) / (2 * h)


@pytest.mark.parametrize("index", [10, 20])
def test_in_the_turn_they_are_where_the_instant_centre_lines_meet(car, index):
    # a second construction from the solved state alone: each wheel's material point at its contact
    # point moved by finite differences of its own closure, the front-view lines normal to those
    # velocities met by hand, the height measured from the ground plane of the state
    problem, result = car
    graph = graph_for(problem)
    hp = flat_m(problem.hardpoints_mm)
    curve = graph.solve(hp, result.curve["ay_mps2"].to_numpy(), grip=False, performance=False)
    z = curve.states[index]
    heave, roll, pitch, s = z[0], z[1], z[2], z[3]
    # the design ground's pitch and G depend on the front corner's design contact point (hp)
    design = m.Function("design", [graph.hp], [ground_normal(roll, graph.design_pitch + pitch), graph.cog])
    n, cog = (m.to_numpy(v).ravel() for v in design(hp))
    lines = {}
    for i, w in enumerate(WHEELS):
        y = z[len(BODY) + STATE_SIZE * i : len(BODY) + STATE_SIZE * (i + 1)]
        axle = graph.axles["front" if w[0] == "f" else "rear"]
        right = w[1] == "r"
        rack = ((-s if right else s) if axle.rack else 0.0)
        flip = np.array([1.0, -1.0, 1.0]) if right else np.ones(3)
        xs = m.sym("x", POSE_SIZE)
        at = m.Function("contact", [xs, graph.hp], [axle.corner.contact_point(xs, m.DM(n * flip))])
        contact = m.to_numpy(at(y[:POSE_SIZE], hp)).ravel()
        v = _material_point_velocity(axle.corner, graph.hp, hp, y[:POSE_SIZE], y[POSE_SIZE], rack, contact)
        lines[w] = (contact * flip, v * flip)
    for name, (a, b) in (("front", ("fl", "fr")), ("rear", ("rl", "rr"))):
        (c1, v1), (c2, v2) = lines[a], lines[b]
        # points p of the front view with (p - c) . (v_y, v_z) = 0, for both wheels
        yz = np.linalg.solve(np.array([v1[1:], v2[1:]]), [v1[1:] @ c1[1:], v2[1:] @ c2[1:]])
        point = np.array([(c1[0] + c2[0]) / 2, *yz])
        height = n @ (point - cog) + graph.design_height + heave
        got = curve.columns[f"{name}_roll_centre_height_mm"][index]
        assert got == pytest.approx(1e3 * height, abs=1e-4), name
