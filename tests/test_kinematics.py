"""The corner kinematics against invariants: design pose, rigid knuckle, closed links."""

import itertools

import numpy as np
import pytest

from suspopt.corners.hardpoints import HARDPOINTS
from suspopt.model.axle import AxleGraph

KNUCKLE = ("h3", "h5", "h6", "h8")


def _points(problem):
    return {h: np.array(problem.hardpoints_mm[h]) for h in HARDPOINTS}


def test_design_strut_length_reproduces_every_hardpoint(graph, hp, problem, col):
    y0 = col(graph.design_guess(hp))
    # start away from the design pose, so the solver has to find it
    guess = y0[:7] + np.array([4e-3, -3e-3, 5e-3, 0.0, 0.02, -0.015, 0.01])
    x = col(graph.kinematics(hp, y0[7], 0.0, guess))
    pts = [col(p) * 1e3 for p in graph.pose_points(hp, x)[:4]]
    design = _points(problem)
    for h, p in zip(KNUCKLE, pts, strict=True):
        np.testing.assert_allclose(p, design[h], rtol=0, atol=1e-9)
    # the design strut length is |h4 - Om0|, Om0 the foot of h6 on the strut axis h5-h4
    h4, h5, h6 = design["h4"], design["h5"], design["h6"]
    u = (h4 - h5) / np.linalg.norm(h4 - h5)
    om0 = h5 + np.dot(h6 - h5, u) * u
    assert y0[7] * 1e3 == pytest.approx(np.linalg.norm(h4 - om0), abs=1e-9)


def _foot(p, a, b):
    u = (b - a) / np.linalg.norm(b - a)
    return a + np.dot(p - a, u) * u


@pytest.fixture(scope="module")
def sweep(graph, hp, col):
    """Poses over +-100 mm wheel travel x +-30 mm rack travel, by continuation."""
    out = []
    for rack in (-30.0, 0.0, 30.0):
        y = col(graph.design_guess(hp))
        for travel in (0, 20, 40, 60, 80, 100):
            y = col(graph.travel_solver(hp, travel * 1e-3, rack * 1e-3, y))
            out.append((travel, rack, y))
        y = col(graph.design_guess(hp))
        for travel in (-20, -40, -60, -80, -100):
            y = col(graph.travel_solver(hp, travel * 1e-3, rack * 1e-3, y))
            out.append((travel, rack, y))
    return out


def test_closure_residuals_small(sweep, graph, hp, col):
    for travel, rack, y in sweep:
        res = col(graph.closure_residual(hp, y[:7], y[7], rack * 1e-3))
        assert np.max(np.abs(res)) * 1e3 <= 1e-9, (travel, rack)  # mm
        h8 = col(graph.pose_points(hp, y[:7])[3]) * 1e3
        assert h8[2] - hp[23] * 1e3 == pytest.approx(travel, abs=1e-9)


def test_rigid_knuckle_and_links(sweep, graph, hp, problem, col):
    d = _points(problem)
    o = _foot(d["h3"], d["h1"], d["h2"])
    arm, rod = np.linalg.norm(d["h3"] - o), np.linalg.norm(d["h6"] - d["h7"])
    rigid = {(a, b): np.linalg.norm(d[a] - d[b]) for a, b in itertools.combinations(KNUCKLE, 2)}
    for travel, rack, y in sweep:
        p = dict(zip(KNUCKLE, (col(v) * 1e3 for v in graph.pose_points(hp, y[:7])[:4]), strict=True))
        for (a, b), length in rigid.items():
            assert np.linalg.norm(p[a] - p[b]) == pytest.approx(length, abs=1e-8), (
                travel,
                rack,
                a,
                b,
            )
        h7 = d["h7"] + np.array([0.0, rack, 0.0])
        assert np.linalg.norm(p["h6"] - h7) == pytest.approx(rod, abs=1e-8)
        assert np.linalg.norm(p["h3"] - o) == pytest.approx(arm, abs=1e-8)
        assert np.dot(p["h3"] - o, d["h1"] - d["h2"]) == pytest.approx(0.0, abs=1e-6)
        # the strut top h4 stays on the strut axis (through h5 and Om), at the strut length
        om = y[:3] * 1e3
        axis = (p["h5"] - om) / np.linalg.norm(p["h5"] - om)
        off_axis = (d["h4"] - om) - np.dot(d["h4"] - om, axis) * axis
        assert np.linalg.norm(off_axis) <= 1e-8
        assert np.linalg.norm(d["h4"] - om) == pytest.approx(y[7] * 1e3, abs=1e-8)


def test_travel_moves_wheel_and_strut_consistently(sweep):
    # bump shortens the strut: strut length falls monotonically with wheel travel
    by_rack = {}
    for travel, rack, y in sweep:
        by_rack.setdefault(rack, []).append((travel, y[7]))
    for pairs in by_rack.values():
        pairs.sort()
        lengths = [L for _, L in pairs]
        assert all(np.diff(lengths) < 0)


def test_right_corner_is_the_mirror_of_the_left(problem, graph, hp, col):
    """A right corner built from mirrored hardpoints equals the mirrored left corner.

    The axle evaluates its right wheel as the left corner rolled by -phi with rack travel -s
    and mirrored loads; here the right corner is solved in its own frame and compared.
    """
    right = AxleGraph(problem, side="right")
    roll = np.radians(2.5)
    y_left = col(graph.roll_solver(col(graph.design_guess(hp)), -roll, hp))
    y_right = col(right.roll_solver(col(right.design_guess(hp)), roll, hp))
    pl = [col(v) for v in graph.pose_points(hp, y_left[:7])[:4]]
    pr = [col(v) for v in right.pose_points(hp, y_right[:7])[:4]]
    for a, b in zip(pl, pr, strict=True):
        np.testing.assert_allclose(b, a * np.array([1, -1, 1]), atol=1e-12)
    assert y_right[7] == pytest.approx(y_left[7], abs=1e-12)
    # generalised force on the rack: the right wheel's own Q is minus the mirrored one
    fy, fz, mz = 2500.0, 6000.0, -60.0
    q_right = col(right.corner_loads(hp, y_right, roll, [fy, fz, mz]))[0]
    q_mirror = col(graph.corner_loads(hp, y_left, -roll, [fy, fz, -mz]))[0]
    assert q_right == pytest.approx(-q_mirror, rel=1e-9)
