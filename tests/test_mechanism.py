"""A corner that is no mechanism is refused before anything is solved, naming its points."""

import numpy as np
import pytest

from suspopt import ProblemError, evaluate
from suspopt.cli import main
from suspopt.corners.hardpoints import flat_m
from suspopt.corners.mechanism import mechanism_faults
from suspopt.model.performance import evaluate_batch


def _move_to(problem, point, target):
    """Offsets that put ``point`` exactly on ``target`` (mm)."""
    here = problem.hardpoints_mm[point]
    return {f"{point}_d{c}_mm": t - h for c, h, t in zip("xyz", here, target, strict=True)}


def test_the_thesis_corner_is_a_mechanism(problem):
    assert mechanism_faults(flat_m(problem.hardpoints_mm)) == [""]


@pytest.mark.parametrize(
    "make,fault",
    [
        (lambda p: _move_to(p, "h4", p.hardpoints_mm["h3"]), "the steering axis h3-h4 has zero length"),
        (lambda p: {"h4_dz_mm": -p.hardpoints_mm["h4"][2]}, "the strut top h4 is not above the ball joint"),
        (lambda p: _move_to(p, "h7", p.hardpoints_mm["h6"]), "the track rod h6-h7 has zero length"),
        (lambda p: _move_to(p, "h2", p.hardpoints_mm["h1"]), "the lower wishbone pivots h1 and h2 coincide"),
        (lambda p: _move_to(p, "h5", p.hardpoints_mm["h4"]), "the strut points h4 and h5 coincide"),
        (lambda p: {"h8_dy_mm": 400.0}, "the wheel centre h8 is inboard of the steering axis"),
        (lambda p: {"h2_dx_mm": p.hardpoints_mm["h1"][0] - p.hardpoints_mm["h2"][0]}, "runs across the car"),
    ],
)
def test_each_fault_is_named(problem, make, fault):
    with pytest.raises(ProblemError, match=fault):
        evaluate(problem, make(problem))


def test_a_point_on_the_steering_axis_has_no_steering_arm(problem):
    h3, h4 = (np.array(problem.hardpoints_mm[h]) for h in ("h3", "h4"))
    on_axis = tuple(h3 + 0.3 * (h4 - h3))
    with pytest.raises(ProblemError, match="h6 lies on the steering axis"):
        evaluate(problem, _move_to(problem, "h6", on_axis))


def test_upside_down_strut_is_exit_2(capsys):
    # the case: strut top at z = 0 "converged" with castor 165°
    assert main(["evaluate", "--offset", "h4_dz_mm=-798.379"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: hardpoints: not a mechanism: ") and "h4" in err and "h3" in err


def test_in_a_batch_a_bad_row_is_flagged_and_the_others_are_untouched(engine, hp, problem):
    bad = hp.copy()
    bad[3 * 3 + 2] = 0.0  # h4 z = 0
    batch = evaluate_batch(engine, np.vstack([hp, bad]))
    alone = evaluate_batch(engine, hp[None, :])
    assert list(batch.converged) == [True, False]
    assert batch.errors[1].startswith("not a mechanism: the strut top h4 is not above the ball joint h3")
    assert np.isnan(batch.performance[1]).all() and np.isnan(batch.curves[1, :, 1:]).all()
    np.testing.assert_array_equal(batch.performance[0], alone.performance[0])


DW_FAULTS = [
    (
        {"lower_rear_pivot_dx_mm": -200.0, "lower_rear_pivot_dz_mm": -9.0},
        "lower wishbone pivots lower_front_pivot and lower_rear_pivot coincide",
    ),
    ({"upper_ball_joint_dz_mm": -300.0}, "the upper_ball_joint is not above the lower_ball_joint"),
    (
        {"inner_track_rod_dx_mm": -110.0, "inner_track_rod_dy_mm": -472.0, "inner_track_rod_dz_mm": 71.0},
        "the track rod outer_track_rod-inner_track_rod has zero length",
    ),
    (
        {"damper_upper_dy_mm": -180.0, "damper_upper_dz_mm": -241.0},
        "the damper damper_lower-damper_upper has zero length",
    ),
    ({"spindle_dy_mm": -60.0}, "the spindle point is not inboard of the wheel_centre"),
    (
        {"wheel_centre_dy_mm": 200.0, "spindle_dy_mm": 200.0},
        "the wheel_centre is inboard of the steering axis",
    ),
]


@pytest.mark.parametrize("offsets,fault", DW_FAULTS)
def test_each_double_wishbone_fault_is_named(offsets, fault):
    from pathlib import Path

    from suspopt import load_problem

    dw = load_problem(Path(__file__).resolve().parents[1] / "problems" / "lotus_double_wishbone.toml")
    with pytest.raises(ProblemError, match=fault):
        evaluate(dw, offsets)


def test_the_mcpherson_strut_must_point_up(problem):
    # h5 above h4 (the strut upside down) is its own fault, not only a zero-length strut
    with pytest.raises(ProblemError, match="the strut top h4 is not above the slider point h5"):
        evaluate(problem, {"h5_dz_mm": 500.0})


def test_a_ball_joint_on_the_pivot_axis_has_no_arm(problem):
    h1, h2 = (np.array(problem.hardpoints_mm[h]) for h in ("h1", "h2"))
    on_axis = tuple(h1 + 0.2 * (h2 - h1))
    with pytest.raises(ProblemError, match="the ball joint h3 lies on the wishbone pivot axis"):
        evaluate(problem, _move_to(problem, "h3", on_axis))
