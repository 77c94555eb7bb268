"""The rack force in closed form, for a steering axis that is vertical and passes through the contact
point (docs/model.md §5.4).

With no roll, zero camber and toe, the contact point P on the steering axis h3-h4 and that axis
along z, the lateral and vertical tyre forces have no moment about the axis, and the aligning
moments alone act on the rack, over the steer rate of the track-rod linkage:

    F = -|psi_s| (Mz_in + Mz_out),   psi_s = r_y / (a_x r_y - a_y r_x)   [rad per m of rack travel]

with a = h6 - (foot of h6 on the axis) the steering arm and r = h6 - h7 the track rod. Everything
on the right is computed here from the hardpoints and the published tyre equations with plain
math and scipy's brentq, none of it by suspopt; the left is the virtual-work rack force of
``suspopt.evaluate``. They agree to 1e-9 relative at every ay of the load case.
"""

import math
from dataclasses import replace

import numpy as np
import pytest
from pacejka87_reference import magic_formula
from scipy.optimize import brentq

import suspopt

G = 9.81
REL_TOL = 1e-9


def tyre(fz_kn, alpha_deg, mf, lateral: bool):
    return magic_formula(lateral, fz_kn, alpha_deg, mf.shape_factor, mf.coefficients)


def aligning_moments_by_hand(problem, ay):
    """(Mz_in, Mz_out) [N·m] of the steady left turn at ay, from the vehicle data alone."""
    v = problem.vehicle
    transfer = v.front_axle_mass_kg * ay * v.cog_height_m / v.track_width_m
    fz_in = (v.front_axle_mass_kg * G / 2 - transfer) / 1e3  # thesis eq. 4.6, 4.7 [kN]
    fz_out = (v.front_axle_mass_kg * G / 2 + transfer) / 1e3

    def balance(alpha):
        fy = tyre(fz_in, alpha, problem.lateral, True)
        return fy + tyre(fz_out, alpha, problem.lateral, True) - v.front_axle_mass_kg * ay

    # the smallest root: the first sign change on a fine grid brackets it
    grid = np.linspace(0.0, 20.0, 2001)
    k = next(i for i, a in enumerate(grid) if balance(a) > 0)
    alpha = brentq(balance, grid[k - 1], grid[k], xtol=1e-15, rtol=4 * np.finfo(float).eps)
    mz = [tyre(fz, alpha, problem.aligning, False) for fz in (fz_in, fz_out)]
    return alpha, mz[0], mz[1]


def steer_rate_by_hand(hp_mm):
    """psi_s [rad/m] of a vertical steering axis: yaw of the knuckle per unit rack travel."""
    h6, h7, axis = (np.array(hp_mm[h]) * 1e-3 for h in ("h6", "h7", "h3"))
    a = h6 - axis  # only the horizontal components enter
    r = h6 - h7
    return r[1] / (a[0] * r[1] - a[1] * r[0])


def special_case(problem, h5, h6=None, h7=None):
    """The thesis problem with the steering axis put vertically through the contact point."""
    hp = dict(problem.hardpoints_mm)
    x8, y8, _ = hp["h8"]
    hp.update(h3=(x8, y8, hp["h3"][2]), h4=(x8, y8, hp["h4"][2]), h5=h5)
    if h6 is not None:
        hp.update(h6=h6, h7=h7)
    return replace(problem, hardpoints_mm=hp, vehicle=replace(problem.vehicle, roll_gradient_deg_per_g=0.0))


GEOMETRIES = {
    # the thesis' track rod and arm: in plan view the arm points 25.1° inboard of rearward and the
    # rod 5.4° rearward of inboard, 30.5° off the arm's normal;
    # the strut axis h5-h4 leans away from the steering axis, so a model rotating the knuckle about
    # the strut instead of h3-h4 would be caught
    "skewed_rod": dict(h5=(1735.09, -740.0, 377.53)),
    # steering arm straight rearward, rod along y (rising 30 mm inboard): psi_s = 1 / arm; the strut
    # on the steering axis itself
    "square_rod": dict(h5=None, h6=(1858.1, -756.71, 239.33), h7=(1858.1, -356.71, 269.33)),
}


@pytest.fixture(scope="module", params=list(GEOMETRIES))
def case(request, problem):
    spec = dict(GEOMETRIES[request.param])
    if spec["h5"] is None:  # on the vertical line through the wheel centre
        x8, y8, _ = problem.hardpoints_mm["h8"]
        spec["h5"] = (x8, y8, problem.hardpoints_mm["h5"][2])
    special = special_case(problem, **spec)
    return request.param, special, suspopt.evaluate(special)


def test_the_geometry_is_the_special_case(case):
    _, special, result = case
    f = result.design_factors
    for name in ("castor_deg", "kpi_deg", "castor_trail_mm", "scrub_radius_mm", "camber_deg", "toe_deg"):
        assert f[name] == pytest.approx(0.0, abs=1e-9), name
    assert result.converged, result.error
    assert (result.curve["travel_inner_mm"] == 0).all()  # no roll: the wheels stay at design


def test_steer_rate_in_plan_view_angles(case):
    """psi_s d = cos(gamma) / cos(beta + gamma): beta the arm's angle from x, gamma the rod's from y
    (both in plan view), so the square rod (beta = gamma = 0) gives 1 / d."""
    name, special, result = case
    hp = special.hardpoints_mm
    d = result.design_factors["steering_arm_mm"] * 1e-3
    beta = math.atan2(hp["h6"][1] - hp["h3"][1], hp["h6"][0] - hp["h3"][0])
    gamma = math.atan2(hp["h7"][0] - hp["h6"][0], hp["h7"][1] - hp["h6"][1])
    psi_s = steer_rate_by_hand(hp)
    assert psi_s * d == pytest.approx(math.cos(gamma) / math.cos(beta + gamma), rel=1e-12)
    if name == "square_rod":
        assert d == pytest.approx(0.130, rel=1e-12) and psi_s * d == pytest.approx(1.0, rel=1e-12)
    else:
        assert psi_s * d == pytest.approx(1.155, abs=1e-3)  # skewed: 15.5 % more steer than 1 / d


def test_rack_force_is_the_aligning_moments_over_the_steer_rate(case):
    _, special, result = case
    curve = result.curve
    psi_s = steer_rate_by_hand(special.hardpoints_mm)
    assert curve["rack_force_N"][0] == 0.0
    rows = curve.iloc[1:]
    for ay, force, slip in zip(rows["ay_mps2"], rows["rack_force_N"], rows["slip_deg"], strict=True):
        alpha, mz_in, mz_out = aligning_moments_by_hand(special, ay)
        assert slip == pytest.approx(alpha, rel=1e-11)
        expected = -abs(psi_s) * (mz_in + mz_out)
        assert force == pytest.approx(expected, rel=REL_TOL), ay
    assert len(rows) == 20 and rows["rack_force_N"].min() > 25  # not a check on zeros


def test_the_check_catches_a_halved_aligning_moment(problem, monkeypatch):
    """A model whose aligning moment is half (issue 9: every older rack-force test passed) misses
    the closed form by half: the mutation is made in suspopt's graph, rebuilt for it."""
    import sys

    import suspopt.tyres.pacejka87 as pacejka87

    original = pacejka87.aligning_moment
    monkeypatch.setattr(pacejka87, "aligning_moment", lambda *args: 0.5 * original(*args))
    # an empty engine cache for this test, so the graph is built again, with the mutation
    monkeypatch.setattr(sys.modules["suspopt.model.engine"], "_ENGINES", {})
    special = special_case(problem, **GEOMETRIES["skewed_rod"])
    curve = suspopt.evaluate(special).curve
    psi_s = steer_rate_by_hand(special.hardpoints_mm)
    for ay, force in zip(curve["ay_mps2"][1:], curve["rack_force_N"][1:], strict=True):
        _, mz_in, mz_out = aligning_moments_by_hand(special, ay)
        assert force / (-abs(psi_s) * (mz_in + mz_out)) == pytest.approx(0.5, rel=1e-9)
