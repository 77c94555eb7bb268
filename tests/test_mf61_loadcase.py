"""The MF 6.1 tyre in the load case: conventions of docs/model.md §4.2 checked one by one.

The reference values come from ``tests/mf61_reference.py`` (a second MF 6.1 implementation, not
the package's) with the ISO-W conventions applied here by hand: ISO slip angle = -slip, each
wheel's Fy along its own y_W (to the wheel's left, toward the centre of a left turn), the file's
tyre on its TYRESIDE and the mirror image on the other side.
"""

import math
from dataclasses import replace
from pathlib import Path

import mf61_reference as ref
import numpy as np
import pytest

import suspopt
from suspopt.corners.hardpoints import flat_m
from suspopt.model.engine import engine_for

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def mf_problem():
    return suspopt.load_problem(ROOT / "problems" / "thesis_mcpherson_mf61.toml")


def _points(problem, ay):
    engine = engine_for(problem)
    hp = np.repeat(flat_m(problem.hardpoints_mm)[None, :], len(ay), axis=0)
    return engine.points(hp, np.asarray(ay, dtype=float))


def _by_hand(problem, fz, slip_deg, gamma_deg, wheel):
    """(Fy toward the turn centre, Mz up) of one wheel from the reference implementation."""
    coefficients = problem.tyre_file.coefficients
    alpha, gamma = -math.radians(slip_deg), math.radians(gamma_deg)
    file_side = "inner" if problem.tyre_file.tyreside == "LEFT" else "outer"
    if wheel == file_side:
        out = ref.evaluate(coefficients, fz, alpha, gamma)
        return out["Fy"], out["Mz"]
    out = ref.evaluate(coefficients, fz, -alpha, -gamma)
    return -out["Fy"], -out["Mz"]


def test_the_example_file_is_fitted_on_the_right(mf_problem):
    # so the left (inner) wheel of the thesis car runs the mirror image: both paths are used
    assert mf_problem.tyre_file.tyreside == "RIGHT"


def test_rack_force_is_exactly_zero_straight_ahead(mf_problem):
    out = _points(mf_problem, [0.0])
    assert out.ok[0]
    assert out.column("rack_force_N")[0] == 0.0 and out.column("slip_deg")[0] == 0.0
    # the file has ply-steer and conicity shifts: each wheel pushes, the pair cancels exactly
    assert abs(out.column("fy_inner_N")[0]) > 50
    assert out.column("fy_inner_N")[0] + out.column("fy_outer_N")[0] == 0.0


def test_forces_are_the_reference_tyre_at_the_wheels_own_inclination(mf_problem):
    ay = np.array([1.0, 4.0, 7.0, 9.5])
    out = _points(mf_problem, ay)
    assert out.ok.all()
    mass = mf_problem.vehicle.front_axle_mass_kg
    fy_sum = out.column("fy_inner_N") + out.column("fy_outer_N")
    np.testing.assert_allclose(fy_sum, mass * ay, rtol=1e-12)
    for i in range(len(ay)):
        for wheel in ("inner", "outer"):
            fy, mz = _by_hand(
                mf_problem, out.column(f"fz_{wheel}_N")[i], out.column("slip_deg")[i],
                out.column(f"inclination_{wheel}_deg")[i], wheel,
            )  # fmt: skip
            assert out.column(f"fy_{wheel}_N")[i] == pytest.approx(fy, rel=1e-9)
            assert out.column(f"mz_{wheel}_Nm")[i] == pytest.approx(mz, rel=1e-9)
    # the slip angle is positive in the left turn, as with the thesis' tyre
    assert (out.column("slip_deg") > 0).all()


def test_static_camber_enters_as_the_iso_inclination(mf_problem):
    # camber -1 deg: both wheel tops lean inboard. ISO-W: gamma > 0 when the top leans to the
    # wheel's right, which is inboard on the left wheel and outboard on the right one
    cambered = replace(mf_problem, static_camber_deg=-1.0)
    out = _points(cambered, [0.0])
    assert out.column("inclination_inner_deg")[0] == pytest.approx(1.0, abs=1e-12)
    assert out.column("inclination_outer_deg")[0] == pytest.approx(-1.0, abs=1e-12)
    assert out.column("rack_force_N")[0] == 0.0  # still a symmetric car


def test_roll_leans_both_wheels_toward_the_outside(mf_problem):
    # the body rolls toward the outside (the right) of a left turn and both wheels lean with it:
    # each wheel's top goes to the car's right, which is the wheel's own right on both sides, so
    # both ISO inclinations are positive (this strut's camber gain recovers only part of the roll)
    out = _points(mf_problem, [6.0])
    assert out.column("inclination_inner_deg")[0] > 0 and out.column("inclination_outer_deg")[0] > 0


def test_virtual_work_equals_the_moment_method_on_the_mf_tyre(mf_problem):
    out = _points(mf_problem, mf_problem.ay_grid_mps2)
    assert out.ok.all()
    np.testing.assert_allclose(
        out.column("rack_force_N"), out.column("rack_force_moment_N"), rtol=1e-6, atol=1e-9
    )
    assert out.column("rack_force_N").max() > 1000


def test_grip_with_camber_in_the_loop_is_near_the_issue_value(mf_problem):
    # issue 11: the grip limit of the thesis car on this file is near 9.93 m/s² with the camber
    # in the loop; the slip equation has a root just below it and none just above
    out = _points(mf_problem, [9.92, 9.96])
    assert list(out.ok) == [True, False]
    assert out.column("slip_residual")[1] > 1e-6


def test_inclination_forced_to_zero(mf_problem):
    zero = replace(mf_problem, tyre=replace(mf_problem.tyre, inclination="zero"))
    out = _points(zero, [6.0])
    fy, _ = _by_hand(zero, out.column("fz_inner_N")[0], out.column("slip_deg")[0], 0.0, "inner")
    assert out.column("fy_inner_N")[0] == pytest.approx(fy, rel=1e-9)
    assert suspopt.evaluate(zero).converged


def test_a_pacejka_problem_refuses_mf_keys(tmp_path):
    text = (ROOT / "problems" / "thesis_mcpherson.toml").read_text()
    path = tmp_path / "p.toml"
    path.write_text(text.replace("[tyre.lateral]", "[tyre]\ninflation_pressure_pa = 2e5\n\n[tyre.lateral]"))
    with pytest.raises(suspopt.ProblemError, match="only an MF 6.1 tyre"):
        suspopt.load_problem(path)


def test_a_missing_tyre_file_is_named(tmp_path):
    text = (ROOT / "problems" / "thesis_mcpherson_mf61.toml").read_text()
    path = tmp_path / "p.toml"
    path.write_text(text.replace("MagicFormula61_Paramerters.tir", "nope.tir"))
    with pytest.raises(suspopt.ProblemError, match=r"tyre.file: tyres/nope.tir: no such file"):
        suspopt.load_problem(path)


def test_mass_balance_uses_g(mf_problem):
    out = _points(mf_problem, [3.0])
    assert out.column("fz_inner_N")[0] + out.column("fz_outer_N")[0] == pytest.approx(
        mf_problem.vehicle.front_axle_mass_kg * 9.81,
        rel=1e-14,  # the thesis' g [m/s²]
    )


# A regression pin, not a validation (the validation is the reference-tyre test above): the base
# design's SPPs on the MF 6.1 file, camber in the loop and forced to zero, as the closing note of
# issue 11 and the README publish them, so that a change of the tyre path shows here.
PUBLISHED = {
    "kinematics": {
        "max_rack_force_N": 1961.80,
        "on_centre_rate_N_per_deg": 1210.17,
        "drop_rate_N_per_deg": -168.52,
    },
    "zero": {"max_rack_force_N": 1957.93, "on_centre_rate_N_per_deg": 950.45, "drop_rate_N_per_deg": -197.53},
}


@pytest.mark.parametrize("inclination", ["kinematics", "zero"])
def test_published_spps_on_the_mf_tyre_are_pinned(mf_problem, inclination):
    problem = replace(mf_problem, tyre=replace(mf_problem.tyre, inclination=inclination))
    got = suspopt.evaluate(problem).performance
    for name, value in PUBLISHED[inclination].items():
        assert got[name] == pytest.approx(value, abs=0.006), name
