"""A whole-car problem through `evaluate`: the file's car, its front corner's design factors, its
curve and on-centre performance; the commands that do not take one yet say so."""

import json

import numpy as np
import pytest

import suspopt
from suspopt.cli import main
from suspopt.model.vehicle import VEHICLE_PERFORMANCE
from suspopt.model.weave import CHARACTERISTIC

G = 9.81
FILE = "problems/thesis_vehicle.toml"


@pytest.fixture(scope="module")
def car(evaluated_car):
    return evaluated_car


def test_the_thesis_car_is_evaluated(car):
    problem, result = car
    assert result.converged and result.error == ""
    assert set(result.performance) == set(VEHICLE_PERFORMANCE) | set(CHARACTERISTIC)  # its [steering]
    assert all(v is not None for v in result.performance.values())
    curve = result.curve
    assert curve["converged"].all() and len(curve) == problem.load_case.ay_points
    # "grip": the grid ends just below the grip limit found
    assert curve["ay_mps2"].iloc[-1] < result.performance["grip_limit_mps2"]
    assert curve["ay_mps2"].iloc[-1] == pytest.approx(result.performance["grip_limit_mps2"], rel=1e-4)


def test_the_front_corner_is_the_thesis_corner(car):
    # the same front corner as the thesis' axle problem: the same design factors, to the bit
    _, result = car
    axle = suspopt.evaluate(suspopt.load_problem())
    assert result.design_factors == axle.design_factors


def test_static_state_straight_ahead(car):
    problem, result = car
    first = result.curve.iloc[0]
    assert first["ay_mps2"] == 0.0
    v = problem.vehicle
    front = v.mass_kg * G * (v.wheelbase_mm - v.cog_behind_front_axle_mm) / v.wheelbase_mm
    assert first["fl_fz_N"] + first["fr_fz_N"] == pytest.approx(front, rel=1e-9)
    assert first["fl_fz_N"] == pytest.approx(first["fr_fz_N"], rel=1e-9)  # left and right alike
    for k in ("rack_force_N", "sw_angle_deg", "pinion_angle_deg", "sw_torque_Nm", "roll_deg", "heave_mm",
              "pitch_deg", "body_slip_deg"):
        assert abs(first[k]) < 1e-6, k  # the design pose is the static equilibrium ("design" preload)


def test_the_file_is_the_car_the_issue_asks_for(car):
    # roll gradient near the thesis' 4 deg/g, moderate understeer (2-4 deg/g) at 100 km/h
    problem, result = car
    assert problem.vehicle.speed_kph == 100.0
    perf = result.performance
    assert 3.5 < perf["roll_gradient_deg_per_g"] < 4.5
    assert 2.0 < perf["understeer_gradient_deg_per_g"] < 4.0
    # the graph's steering sensitivity at 0 g is the inverse of the rigid column's steering-wheel
    # angle per g: the pinion's (the driver's sw_angle_deg adds the torsion bar's twist)
    sw = result.curve["pinion_angle_deg"].to_numpy()
    ay = result.curve["ay_mps2"].to_numpy()
    slope = (sw[1] - sw[0]) / (ay[1] - ay[0]) * G  # deg per g over the first interval
    assert perf["steering_sensitivity_g_per_100deg"] == pytest.approx(100.0 / slope, rel=0.02)


def test_the_rack_force_centres_and_grows(car):
    _, result = car
    force = result.curve["rack_force_N"].to_numpy()
    assert (force[1:] > 0).all() and np.all(np.diff(force[:5]) > 0)
    assert result.centring is True


def test_evaluate_command_on_a_whole_car(capsys):
    assert main(["evaluate", FILE, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    # the car's performance and, with its steering system, the weave's characteristic values
    assert out["converged"] and set(out["performance"]) == set(VEHICLE_PERFORMANCE) | set(CHARACTERISTIC)
    assert main(["evaluate", FILE]) == 0
    text = capsys.readouterr().out
    assert "understeer_gradient_deg_per_g" in text and "deg/g" in text


def test_the_readme_numbers_of_the_thesis_car(car):
    # README "The whole car": each number to 0.6 units of its last printed digit
    _, result = car
    perf = result.performance
    for key, printed in (
        ("understeer_gradient_deg_per_g", "2.53"), ("road_wheel_understeer_gradient_deg_per_g", "2.44"),
        ("steering_sensitivity_g_per_100deg", "1.34"), ("roll_gradient_deg_per_g", "4.02"),
        ("front_roll_stiffness_share", "0.647"), ("overall_steering_ratio", "16.9"),
        ("grip_limit_mps2", "8.517"), ("max_rack_force_N", "1824.6"), ("ay_at_max_mps2", "6.812"),
        ("slip_at_max_deg", "4.657"), ("on_centre_rate_N_per_deg", "717.2"),
        # README "Steering system and weave", and the comment of the file's [steering]
        ("sw_torque_at_0g_Nm", "0.669"), ("sw_torque_gradient_at_0g_Nm_per_g", "15.0"),
        ("sw_sensitivity_at_0g_g_per_100deg", "1.217"), ("sw_stiffness_at_0g_Nm_per_deg", "0.183"),
        ("sw_torque_deadband_deg", "6.9"),
    ):  # fmt: skip
        digits = len(printed.split(".")[1])
        assert perf[key] == pytest.approx(float(printed), abs=0.6 * 10.0**-digits), key


@pytest.mark.slow
def test_kinematics_of_the_front_corner(tmp_path):
    # the whole car's front corner is the thesis' corner: the same sweeps, to the bit; with the car's
    # wheelbase the rack sweep adds the Ackermann and turning-radius columns
    import pandas as pd

    car, axle = tmp_path / "car", tmp_path / "axle"
    for problem, out in ((FILE, car), ("problems/thesis_mcpherson.toml", axle)):
        assert main(["kinematics", problem, "--out", str(out), "--steer", "10", "--roll", "2"]) == 0
    for table in ("kinematics.csv", "roll.csv"):
        assert (car / table).read_bytes() == (axle / table).read_bytes(), table
    steer_car, steer_axle = pd.read_csv(car / "steering.csv"), pd.read_csv(axle / "steering.csv")
    assert steer_car[steer_axle.columns].equals(steer_axle)
    assert {"ackermann_pct", "turning_radius_mm"} <= set(steer_car.columns)
