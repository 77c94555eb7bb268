"""Issue 18, classes 7 and 2 (model side): results that mislead and absurd numbers as results.

- a double wishbone's wheel-centre offset carries its spindle: static camber and toe are held
  everywhere an offset is applied (problem, sweep rows, inverse variables, tolerance Jacobian);
- a design whose rack force is negative at every ay fails as not centring; a ``centring`` column;
- plausibility bounds in the mechanism checks (KPI, castor, static camber and toe, damper travel).
"""

import math
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest

from suspopt import load_problem
from suspopt.corners.hardpoints import apply_offsets, flat_m
from suspopt.corners.mechanism import mechanism_faults
from suspopt.errors import ProblemError
from suspopt.model.engine import engine_for
from suspopt.model.evaluate import evaluate
from suspopt.model.performance import NOT_CENTRING, PERFORMANCE
from suspopt.studies.sweep.chunks import centring_counts, hardpoint_rows
from suspopt.studies.tolerance import evaluate_offsets, linearise

DW = "problems/lotus_dw_thesis_vehicle.toml"
THESIS = "problems/thesis_mcpherson.toml"


@pytest.fixture(scope="module")
def dw():
    return load_problem(DW)


@pytest.fixture(scope="module")
def thesis():
    return load_problem(THESIS)


# -- the spindle follows the wheel centre ---------------------------------------------------------


def test_wheel_centre_offset_keeps_static_camber_and_toe(dw):
    base = evaluate(dw).design_factors
    offsets = pd.DataFrame(
        {"wheel_centre_dx_mm": [10.0, -10.0, 0.0, 7.0], "wheel_centre_dy_mm": [0.0, 10.0, -10.0, -7.0],
         "wheel_centre_dz_mm": [0.0, 0.0, 5.0, -5.0]}
    )  # fmt: skip
    rows = evaluate_offsets(dw, offsets)
    assert rows["converged"].all()
    # the spin axis is the same vector: camber and toe as at the base (0 in this problem)
    for k in ("camber_deg", "toe_deg"):
        assert np.allclose(rows[k].to_numpy(float), base[k], atol=1e-9), k
    # the sweep's rows and the problem's offsets move the same points
    for i in range(len(offsets)):
        moved = apply_offsets(dw.hardpoints_mm, offsets.iloc[i].to_dict())
        assert np.allclose(hardpoint_rows(dw, offsets.iloc[[i]])[0], flat_m(moved), atol=1e-15)
        d = np.subtract(moved["spindle"], dw.hardpoints_mm["spindle"])
        assert np.allclose(d, offsets.iloc[i].to_numpy(), atol=1e-12)


def test_a_spindle_offset_turns_the_wheel_by_hand(dw):
    # the spindle lies 60 mm inboard of the wheel centre: 6 mm rearward toes the wheel in by
    # atan(6 / 60) = 5.711 deg (the spin axis a = (-6, -60, 0))
    f = evaluate(dw, {"spindle_dx_mm": 6.0}).design_factors
    assert f["toe_deg"] == pytest.approx(math.degrees(math.atan(6.0 / 60.0)), abs=1e-9)


def test_tolerance_and_inverse_columns_carry_the_spindle(dw):
    lin = linearise(dw)
    jac = lin.jacobian_per_mm
    for c in "xyz":  # held angles: no first-order change of camber or toe by a wheel-centre offset
        for k in ("camber_deg", "toe_deg"):
            assert abs(jac.loc[k, f"wheel_centre_d{c}_mm"]) < 1e-12, (k, c)
    # against a central difference of the forward model (a second method)
    h = 0.01
    up = evaluate(dw, {"wheel_centre_dx_mm": h}).design_factors["castor_trail_mm"]
    down = evaluate(dw, {"wheel_centre_dx_mm": -h}).design_factors["castor_trail_mm"]
    assert jac.loc["castor_trail_mm", "wheel_centre_dx_mm"] == pytest.approx((up - down) / (2 * h), abs=1e-6)
    from suspopt.studies.optimise.nlp import TargetNlp
    from suspopt.studies.optimise.targets import targets_from_dict

    doc = {"targets": {"kpi_deg": 12.0}, "design_space": {"wheel_centre_dx_mm": [-5, 5]}}
    targets = targets_from_dict(doc)
    nlp = TargetNlp(dw, targets, "iso", 10)
    j = nlp.names.index("wheel_centre_dx_mm")
    moved = flat_m(apply_offsets(dw.hardpoints_mm, {"wheel_centre_dx_mm": nlp.scale[j]}))
    assert np.allclose(nlp.hp0 + nlp.select[:, j], moved, atol=1e-15)


# -- centring --------------------------------------------------------------------------------------


def test_a_design_not_centring_at_any_ay_fails(thesis):
    # the ball joint 40 mm rearward and the strut top 40 mm forward: castor and trail negative, the
    # aligning moments push the wheels into the turn at every ay
    offsets = {"h3_dx_mm": 40.0, "h4_dx_mm": -40.0}
    r = evaluate(thesis, offsets)
    assert r.design_factors["castor_trail_mm"] < 0
    assert not r.converged and r.error == NOT_CENTRING and r.centring is False
    assert all(v is None for v in r.performance.values())
    assert r.status == f"FAILED: {NOT_CENTRING}"
    # the curve itself, straight from the engine (a second path): no positive force above ay 0
    engine = engine_for(thesis)
    ay = thesis.ay_grid_mps2[1:]
    hp = flat_m(thesis.with_offsets(offsets).hardpoints_mm)
    batch = engine.points(np.repeat(hp[None, :], len(ay), axis=0), ay)
    assert batch.ok.all() and (batch.column("rack_force_N") <= 0).all()
    base = evaluate(thesis)
    assert base.converged and base.centring is True and base.status == "converged"
    assert base.to_dict()["centring"] is True


def test_centring_column_and_counts(thesis):
    offsets = pd.DataFrame({"h3_dx_mm": [0.0, 40.0], "h4_dx_mm": [0.0, -40.0]})
    rows = evaluate_offsets(thesis, offsets)
    assert rows["centring"].tolist() == [True, False]
    assert rows["converged"].tolist() == [True, False]
    assert rows.loc[1, list(PERFORMANCE)].isna().all()
    assert centring_counts(rows) == {"not_centring": 1, "converged_not_centring_at_every_ay": 0}


def test_centring_false_where_the_force_turns_negative_at_high_ay(thesis):
    # a converged design whose curve goes below 0 before ay_max: still a maximum, flagged
    rng = np.random.default_rng(0)
    from suspopt.corners.hardpoints import THESIS_FACTORS

    offsets = pd.DataFrame(rng.uniform(-20, 20, (40, 8)), columns=THESIS_FACTORS)
    rows = evaluate_offsets(thesis, offsets)
    partly = rows[rows["converged"] & rows["centring"].eq(False)]
    assert len(partly)
    r = evaluate(thesis, partly.iloc[0][list(THESIS_FACTORS)].to_dict())
    assert r.converged and r.centring is False and r.status.startswith("converged; not centring")
    assert (r.curve["rack_force_N"].iloc[1:] <= 0).any() and r.performance["max_rack_force_N"] > 0


# -- plausibility bounds ---------------------------------------------------------------------------


def _faults(problem, **points):
    hp = dict(problem.hardpoints_mm)
    hp.update(points)
    return mechanism_faults(flat_m(hp), problem.suspension)[0]


def test_a_ball_joint_on_a_body_pivot_is_implausible(dw):
    hp = dw.hardpoints_mm
    fault = _faults(dw, lower_ball_joint=hp["upper_front_pivot"])
    assert fault.startswith("implausible:") and "(|KPI|)" in fault
    with pytest.raises(ProblemError, match="implausible: .*KPI"):
        replace(dw, hardpoints_mm={**hp, "lower_ball_joint": hp["upper_front_pivot"]})
    # in a sweep: a flagged row, NaN, never a number
    lbj, ufp = np.array(hp["lower_ball_joint"]), np.array(hp["upper_front_pivot"])
    d = {f"lower_ball_joint_d{c}_mm": v for c, v in zip("xyz", ufp - lbj, strict=True)}
    rows = evaluate_offsets(dw, pd.DataFrame([d]))
    assert not rows.loc[0, "converged"] and "implausible" in rows.loc[0, "error"]
    assert rows.loc[0, list(PERFORMANCE)].isna().all()


def test_a_spindle_that_turns_the_wheel_78_deg_is_implausible(dw):
    wc = np.array(dw.hardpoints_mm["wheel_centre"])
    # a = wc - spindle = (-60, -5, 25): camber atan(25 / 5) = 78.7 deg, toe atan(60 / 5) = 85 deg
    fault = _faults(dw, spindle=tuple(wc + (60.0, 5.0, -25.0)))
    assert "static camber beyond ±30°" in fault and "static toe beyond ±30°" in fault
    # 29 deg of camber is allowed: tan(29 deg) 60 mm = 33.3 mm
    assert _faults(dw, spindle=tuple(wc + (0.0, 60.0, 60.0 * math.tan(math.radians(29.0))))) == ""


def test_a_damper_that_does_not_move_is_implausible(dw):
    hp = dw.hardpoints_mm
    front, rear = np.array(hp["lower_front_pivot"]), np.array(hp["lower_rear_pivot"])
    axis = (rear - front) / np.linalg.norm(rear - front)
    # along the wishbone's pivot axis: its lower end moves across it, its length does not change
    upper = tuple(np.array(hp["damper_lower"]) + 200.0 * axis)
    assert "barely changes length" in _faults(dw, damper_upper=upper)
    assert _faults(dw) == ""


def test_tolerance_says_why_camber_and_toe_scatter(thesis, dw):
    from suspopt.studies.tolerance import tolerance

    mc = tolerance(thesis, 0.5)
    assert mc.first_order["camber_deg"]["sigma"] == 0.0
    assert "0 by construction" in mc.table() and "0 by construction" in mc.to_dict()["notes"][0]
    w = tolerance(dw, 0.5)
    assert w.first_order["toe_deg"]["sigma"] > 0
    # only the spindle's own scatter turns the wheel: the wheel centre carries it
    shares = w.first_order["toe_deg"]["contributions"]
    assert sum(v for k, v in shares.items() if k.startswith("spindle_")) == pytest.approx(1.0, abs=1e-12)
    assert "come from its points" in w.to_dict()["notes"][0]


def test_a_mcpherson_axis_leaning_over_is_implausible(thesis):
    h3 = np.array(thesis.hardpoints_mm["h3"])
    h4 = np.array(thesis.hardpoints_mm["h4"])
    dz = h4[2] - h3[2]
    # the strut top moved forward until the side-view lean is 50 deg
    moved = (h3[0] - dz * math.tan(math.radians(50.0)), h4[1], h4[2])
    assert "(|castor|)" in _faults(thesis, h4=moved)


# -- the grid and windows relative to the grip limit -------------------------------------------------


def _heavy(tmp_path, grip: bool):
    text = open(THESIS).read().replace("front_axle_mass_kg = 945.0", "front_axle_mass_kg = 1200.0")
    assert "front_axle_mass_kg = 1200.0" in text
    if grip:
        text = text.replace("ay_max_mps2 = 8.5638", 'ay_max_mps2 = "grip"')
        text = text.replace("on_centre_window_mps2 = [0.0, 0.395]", "on_centre_window_of_grip = [0.0, 0.05]")
        text = text.replace("drop_window_mps2 = [8.17, 8.56]", "drop_window_of_grip = [0.95, 0.999]")
    path = tmp_path / f"heavy_{grip}.toml"
    path.write_text(text)
    return path


def test_a_heavier_car_fails_at_a_fixed_ay_max_and_runs_at_grip(tmp_path):
    from suspopt.io.problem import problem_to_toml
    from suspopt.loadcases.steady_turn import grip_limit_mps2

    fixed = load_problem(_heavy(tmp_path, False))
    assert "beyond the axle's grip limit" in evaluate(fixed).error
    p = load_problem(_heavy(tmp_path, True))
    limit = grip_limit_mps2(p.vehicle, p.tyre)  # computed here a second time
    assert limit < 8.5638
    assert p.load_case.ay_max_mps2 == pytest.approx(limit, rel=2e-5) and p.load_case.ay_max_mps2 < limit
    assert p.performance.on_centre_window_mps2 == pytest.approx((0.0, 0.05 * limit), rel=1e-12)
    assert p.performance.drop_window_mps2 == pytest.approx((0.95 * limit, 0.999 * limit), rel=1e-12)
    r = evaluate(p)
    assert r.converged and all(v is not None for v in r.performance.values())
    # the file written back says "grip" and the fractions, and reads back to the same problem
    text = problem_to_toml(p)
    assert 'ay_max_mps2 = "grip"' in text and "drop_window_of_grip" in text
    again = tmp_path / "again.toml"
    again.write_text(text)
    q = load_problem(again)
    assert q.load_case == p.load_case and q.performance == p.performance


def test_grip_on_the_thesis_car_is_its_own_ay_max(tmp_path):
    # the thesis' 8.5638 m/s² lies 1.4e-5 below its car's grip limit: "grip" lands within 1e-5
    path = tmp_path / "g.toml"
    path.write_text(open(THESIS).read().replace("ay_max_mps2 = 8.5638", 'ay_max_mps2 = "grip"'))
    p = load_problem(path)
    assert p.load_case.ay_max_mps2 == pytest.approx(8.5638, rel=1e-5)


@pytest.mark.parametrize(
    "old,new,message",
    [
        ("ay_max_mps2 = 8.5638", 'ay_max_mps2 = "max"',
         'load_case.ay_max_mps2: expected a number of m/s² or "grip"'),
        ("drop_window_mps2 = [8.17, 8.56]",
         "drop_window_mps2 = [8.17, 8.56]\ndrop_window_of_grip = [0.9, 1.0]",
         "performance.drop_window_mps2: give it or performance.drop_window_of_grip, not both"),
        ("drop_window_mps2 = [8.17, 8.56]", "drop_window_of_grip = [0.9, 1.5]",
         "performance.drop_window_of_grip: expected fractions 0 <= low < high <= 1"),
        ("drop_window_mps2 = [8.17, 8.56]", "", "performance.drop_window_mps2: missing"),
    ],
)  # fmt: skip
def test_grip_keys_are_checked(tmp_path, old, new, message):
    path = tmp_path / "bad.toml"
    text = open(THESIS).read()
    assert old in text
    path.write_text(text.replace(old, new))
    with pytest.raises(ProblemError, match=message.replace("(", r"\(").replace(")", r"\)")) as exc:
        load_problem(path)
    assert str(path) in str(exc.value)
