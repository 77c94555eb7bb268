"""The double-wishbone corner on the same graph: invariants, the rack force, and the whole chain.

The Lotus static values and bump rows are in ``test_lotus.py``, the closure over travel and rack
in ``test_kinematic_sweeps.py``; here the rack force and the studies.
"""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import suspopt
from suspopt import ProblemError
from suspopt.core.maths import to_numpy
from suspopt.corners.base import state_pose, state_strut_length
from suspopt.corners.double_wishbone import POINTS as DOUBLE_WISHBONE_POINTS
from suspopt.corners.hardpoints import flat_m
from suspopt.io.problem import load_problem, problem_to_toml
from suspopt.model.axle import AxleGraph
from suspopt.model.engine import engine_for

ROOT = Path(__file__).resolve().parents[1]
UPRIGHT = ("lower_ball_joint", "upper_ball_joint", "outer_track_rod", "wheel_centre", "spindle")


def col(x):
    return to_numpy(x).ravel()


@pytest.fixture(scope="module")
def dw():
    return load_problem(ROOT / "problems" / "lotus_double_wishbone.toml")


@pytest.fixture(scope="module")
def graph(dw):
    return engine_for(dw).graph


@pytest.fixture(scope="module")
def hp(dw):
    return flat_m(dw.hardpoints_mm)


def test_the_design_pose_reproduces_every_upright_point(graph, hp, dw):
    y0 = col(graph.design_guess(hp))
    start = state_pose(y0) + np.array([3e-3, -2e-3, 4e-3, 0.0, 0.015, -0.01, 0.02])  # away from design
    x = col(graph.kinematics(hp, state_strut_length(y0), 0.0, start))
    moved = graph.pose_point_values(hp, x)
    for h in UPRIGHT[:4]:
        np.testing.assert_allclose(moved[h] * 1e3, dw.hardpoints_mm[h], rtol=0, atol=1e-9)
    # the damper length held is the design one, |damper_lower - damper_upper|
    d = np.subtract(dw.hardpoints_mm["damper_lower"], dw.hardpoints_mm["damper_upper"])
    assert state_strut_length(y0) * 1e3 == pytest.approx(np.linalg.norm(d), abs=1e-12)


def test_arm_lengths_and_the_rigid_upright_hold_under_roll(graph, hp, dw):
    y = col(graph.roll_solver(col(graph.design_guess(hp)), np.radians(3.0), hp))
    p = {k: v * 1e3 for k, v in graph.pose_point_values(hp, state_pose(y)).items()}
    h = {k: np.array(v) for k, v in dw.hardpoints_mm.items()}
    for joint, pivots in (("lower_ball_joint", ("lower_front_pivot", "lower_rear_pivot")),
                          ("upper_ball_joint", ("upper_front_pivot", "upper_rear_pivot"))):  # fmt: skip
        for pivot in pivots:
            assert np.linalg.norm(p[joint] - h[pivot]) == pytest.approx(
                np.linalg.norm(h[joint] - h[pivot]), abs=1e-8
            )
    for a, b in (("lower_ball_joint", "upper_ball_joint"), ("wheel_centre", "outer_track_rod")):
        assert np.linalg.norm(p[a] - p[b]) == pytest.approx(np.linalg.norm(h[a] - h[b]), abs=1e-8)
    rod = np.linalg.norm(p["outer_track_rod"] - h["inner_track_rod"])
    assert rod == pytest.approx(np.linalg.norm(h["outer_track_rod"] - h["inner_track_rod"]), abs=1e-8)
    assert abs(p["wheel_centre"][2] - h["wheel_centre"][2]) > 5  # it did move


def test_rack_velocity_by_ift_matches_re_solving(graph, hp):
    from suspopt.core import maths as m

    y0 = col(graph.design_guess(hp))
    step = 1e-6
    xp = col(graph.kinematics(hp, state_strut_length(y0), step, state_pose(y0)))
    xm = col(graph.kinematics(hp, state_strut_length(y0), -step, state_pose(y0)))
    x, s = m.msym("x", 7), m.msym("s")
    rate = m.Function("r", [x, s], [m.jacobian(graph.kinematics(hp, state_strut_length(y0), s, x), s)])
    np.testing.assert_allclose(col(rate(state_pose(y0), 0.0)), (xp - xm) / (2 * step), rtol=1e-6, atol=1e-9)


def test_rack_force_exactly_zero_straight_ahead_and_two_methods_agree(dw):
    engine = engine_for(dw)
    ay = dw.ay_grid_mps2
    out = engine.points(np.repeat(flat_m(dw.hardpoints_mm)[None, :], len(ay), 0), ay)
    assert out.ok.all()
    assert out.column("rack_force_N")[0] == 0.0
    f_work, f_moment = out.column("rack_force_N"), out.column("rack_force_moment_N")
    np.testing.assert_allclose(
        f_work, f_moment, rtol=1e-6, atol=1e-9
    )  # virtual work = ball-joint axis moment
    assert (f_work[1:] > 0).all() and f_work.max() > 1000  # centring, and not a check on zeros


def test_the_right_corner_is_the_mirror_of_the_left(dw, graph, hp):
    right = AxleGraph(dw, side="right")
    roll = np.radians(2.0)
    y_left = col(graph.roll_solver(col(graph.design_guess(hp)), -roll, hp))
    y_right = col(right.roll_solver(col(right.design_guess(hp)), roll, hp))
    left_pts = graph.pose_point_values(hp, state_pose(y_left))
    right_pts = right.pose_point_values(hp, state_pose(y_right))
    for h in UPRIGHT:
        np.testing.assert_allclose(right_pts[h], left_pts[h] * np.array([1, -1, 1]), atol=1e-12)
    q_right = col(right.corner_loads(hp, y_right, roll, [2000.0, 3000.0, -40.0])[0])[0]
    q_mirror = col(graph.corner_loads(hp, y_left, -roll, [2000.0, 3000.0, 40.0])[0])[0]
    assert q_right == pytest.approx(-q_mirror, rel=1e-9)


def test_kinematic_roll_centre_by_the_definition(graph, hp, dw):
    # re-derive it from two re-solves: contact-point velocity in bump by a central difference of
    # the wheel-centre travel solver, then the perpendicular through the contact point at y = 0
    step = 1e-6
    y0 = col(graph.design_guess(hp))
    contacts = [graph.pose_point_values(hp, state_pose(col(graph.travel_solver(hp, z, 0.0, y0))))["contact"]
                for z in (-step, step)]  # fmt: skip
    v = (contacts[1] - contacts[0]) / (2 * step)
    c = graph.pose_point_values(hp, state_pose(y0))["contact"]
    z_rc = c[2] + c[1] * v[1] / v[2]
    assert (z_rc - c[2]) * 1e3 == pytest.approx(
        suspopt.evaluate(dw).design_factors["roll_centre_height_mm"], abs=1e-5
    )


def test_offsets_of_the_other_type_are_refused(dw):
    with pytest.raises(ProblemError, match="h3_dz_mm moves h3, a point of a McPherson corner"):
        suspopt.evaluate(dw, {"h3_dz_mm": 1.0})
    with pytest.raises(ProblemError, match="factors: h3_dx_mm moves h3"):
        suspopt.sweep(dw, "lhs", factors=["h3_dx_mm"], samples=4)


def test_static_camber_keys_are_refused_for_a_double_wishbone(dw):
    with pytest.raises(ProblemError, match="come from its hardpoints"):
        replace(dw, static_camber_deg=-1.0)


def test_a_double_wishbone_that_is_no_mechanism_is_named(dw):
    with pytest.raises(ProblemError, match="the upper_ball_joint is not above the lower_ball_joint"):
        suspopt.evaluate(dw, {"upper_ball_joint_dz_mm": -300.0})


def test_problem_file_round_trip(dw, tmp_path):
    path = tmp_path / "dw.toml"
    path.write_text(problem_to_toml(dw, "round trip"))
    again = load_problem(path)
    assert again.suspension == "double_wishbone"
    assert again.hardpoints_mm == dw.hardpoints_mm and again.vehicle == dw.vehicle
    assert list(again.hardpoints_mm) == list(DOUBLE_WISHBONE_POINTS)


def test_sweep_inverse_and_analysis_end_to_end(dw, tmp_path):
    table = suspopt.sweep(dw, "lhs", samples=24, range_mm=5.0, seed=3, out=tmp_path / "sweep")
    assert table["converged"].all() and "lower_ball_joint_dx_mm" in table.columns
    one = suspopt.evaluate(
        dw, {k: table.iloc[5][k] for k in table.columns if k.endswith("_mm") and "_d" in k[-6:]}
    )
    assert one.performance["max_rack_force_N"] == pytest.approx(table.iloc[5]["max_rack_force_N"], rel=1e-9)
    study = suspopt.analyze(table, responses=["max_rack_force_N"], degree=1)
    assert study.models.loc["max_rack_force_N", "r2"] > 0.5
    from suspopt.studies.optimise.targets import targets_from_dict

    base = suspopt.evaluate(dw).performance["max_rack_force_N"]
    targets = targets_from_dict({"targets": {"max_rack_force_N": round(base + 40.0, 1)}})
    result = suspopt.inverse(dw, targets, starts=2, seed=0)
    assert result.status == "solved"
    assert set(result.offsets_mm) <= {f"{p}_d{c}_mm" for p in DOUBLE_WISHBONE_POINTS for c in "xyz"}
    assert result.achieved["max_rack_force_N"] == pytest.approx(base + 40.0, rel=1e-3)


def test_a_track_rod_too_short_for_the_roll_is_a_flagged_point(dw):
    # a 10 mm track rod (inner joint just inboard of the outer one): the rod cannot follow the
    # wheel's travel once the body rolls, so points of the curve fail and the configuration is
    # flagged with the cause, never shown as a number
    rod = {"inner_track_rod_dx_mm": -110.0, "inner_track_rod_dy_mm": -462.0, "inner_track_rod_dz_mm": 71.0}
    r = suspopt.evaluate(dw, rod)
    assert not r.converged
    assert r.error.startswith("the corner kinematics did not close at ay = ")
    assert all(v is None for v in r.performance.values())
    failed = ~r.curve["converged"]
    assert failed.any() and r.curve.loc[failed, "rack_force_N"].isna().all()
    assert r.curve.loc[0, "converged"]  # straight ahead it still closes


def test_the_damper_turns_with_the_lower_wishbone(graph, hp, dw):
    # the damper's lower end rides on the lower wishbone: its distances to the wishbone's two
    # pivots and to the lower ball joint stay those of the design when the body rolls, and the
    # damper shortens in bump (a damper turned the wrong way would lengthen)
    from suspopt.core import maths as m

    x = m.sym("x", 7)
    damper = m.Function("damper_lower", [graph.hp, x], [graph.corner.damper_lower(x)])
    h = {k: np.array(v) for k, v in dw.hardpoints_mm.items()}
    for roll_deg in (-3.0, 3.0):
        y = col(graph.roll_solver(col(graph.design_guess(hp)), np.radians(roll_deg), hp))
        d = col(damper(hp, state_pose(y))) * 1e3
        joint = graph.pose_point_values(hp, state_pose(y))["lower_ball_joint"] * 1e3
        for fixed, other in (
            ("lower_front_pivot", h["lower_front_pivot"]),
            ("lower_rear_pivot", h["lower_rear_pivot"]),
        ):
            assert np.linalg.norm(d - other) == pytest.approx(
                np.linalg.norm(h["damper_lower"] - h[fixed]), abs=1e-8
            )
        assert np.linalg.norm(d - joint) == pytest.approx(
            np.linalg.norm(h["damper_lower"] - h["lower_ball_joint"]), abs=1e-8
        )
    bump = suspopt.travel_curves(dw, travel_mm=[-37.5, 0.0, 37.5]).set_index("bump_travel_mm")[
        "damper_length_mm"
    ]
    assert bump[37.5] < bump[0.0] < bump[-37.5]


@pytest.mark.parametrize("factors", [None, "", " , ", ()])
def test_no_factors_named_means_the_types_own_defaults(dw, factors):
    from suspopt.corners.hardpoints import default_factors
    from suspopt.studies.sweep.run import sweep

    table = sweep(dw, "lhs", factors=factors, samples=4, seed=1)
    assert [c for c in table.columns if c.endswith("_mm")][:8] == list(default_factors("double_wishbone"))
