"""Failures are messages, not numbers; the CLI's output, files and exit codes."""

import json
from dataclasses import replace
from pathlib import Path

import pandas as pd
import pytest

from suspopt import ProblemError, evaluate
from suspopt.cli import main

ROOT = Path(__file__).resolve().parents[1]
TEXT = (ROOT / "problems" / "thesis_mcpherson.toml").read_text()


def _no_nan(d):
    for section in ("design_factors", "performance"):
        for v in d[section].values():
            assert v is None or v == v


def test_beyond_grip_limit_is_reported(problem):
    p = replace(problem, load_case=replace(problem.load_case, ay_max_mps2=9.0))
    r = evaluate(p)
    assert not r.converged
    assert r.error == (
        "load_case.ay_max_mps2 = 9 m/s² is beyond the axle's grip limit of 8.56392 m/s²; "
        "no slip angle gives m·ay there"
    )
    assert all(v is None for v in r.performance.values())


def test_beyond_grip_limit_cli_exit_1(tmp_path, capsys):
    path = tmp_path / "grip.toml"
    path.write_text(TEXT.replace("ay_max_mps2 = 8.5638", "ay_max_mps2 = 9.0"))
    assert main(["evaluate", str(path), "--json"]) == 1
    out = json.loads(capsys.readouterr().out)
    assert out["converged"] is False and "grip limit" in out["error"]
    _no_nan(out)


def test_track_rod_that_cannot_follow_the_roll(problem):
    # the inner track-rod joint moved 330 mm outboard: the rod is too short to reach the
    # knuckle once the body rolls a few degrees
    r = evaluate(problem, {"h7_dy_mm": -330})
    assert not r.converged
    assert r.error.startswith("the corner kinematics did not close at ay = 5.566 m/s² (residual ")
    assert all(v is None for v in r.performance.values())
    assert r.design_factors["castor_deg"] == pytest.approx(3.2545, abs=1e-4)  # geometry is fine


def test_degenerate_strut(problem):
    # strut slider point raised to the top mount's height: the strut axis lies flat, which is
    # caught before anything is solved
    with pytest.raises(ProblemError, match="the strut top h4 is not above the slider point h5"):
        evaluate(problem, {"h5_dx_mm": 23.75, "h5_dy_mm": -28.173, "h5_dz_mm": 420.849})


def test_unreachable_wheel_travel_exit_1(tmp_path, capsys):
    # bump travel is the contact point's (Lotus' definition); the strut's reach in it is
    # -320 .. 340 mm (the wheel centre's was -330 .. 310 mm)
    assert main(["kinematics", "--travel", "500", "--step", "10", "--out", str(tmp_path)]) == 1
    out = capsys.readouterr().out
    assert "FAILED at 34 of 101 positions: no closed geometry beyond bump travel -320 .. 340 mm" in out
    df = pd.read_csv(tmp_path / "kinematics.csv")
    assert df["converged"].sum() == 67
    assert df.loc[~df["converged"], "camber_deg"].isna().all()


def test_evaluate_json_exact_keys(capsys):
    assert main(["evaluate", "--json", "--offset", "h3_dz_mm=10"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert list(out) == ["design_factors", "performance", "converged", "error", "centring", "notes"]
    assert out["converged"] is True and out["error"] == ""
    assert out["design_factors"]["castor_deg"] > 3.2545  # h3 up 10 mm: axis steeper rearward


def test_evaluate_table_and_plots(tmp_path, capsys):
    assert main(["evaluate", "--convention", "thesis", "--plot", str(tmp_path)]) == 0
    text = capsys.readouterr().out
    assert "castor_trail_mm                  16.5086 mm" in text
    assert "max_rack_force_N" in text and text.rstrip().endswith("converged")
    for name in ("rack_force_vs_ay.png", "rack_force_vs_slip.png"):
        assert (tmp_path / name).read_bytes()[:4] == b"\x89PNG"


def test_kinematics_command_writes_csv_and_png(tmp_path):
    assert main(["kinematics", "--out", str(tmp_path)]) == 0
    df = pd.read_csv(tmp_path / "kinematics.csv")
    assert len(df) == 101 and df["converged"].all()
    zero = df[df["wheel_travel_mm"] == 0].iloc[0]
    assert zero["castor_deg"] == pytest.approx(3.254468, abs=1e-6)
    assert zero["track_change_mm"] == 0.0
    assert (tmp_path / "kinematics.png").stat().st_size > 10_000


@pytest.mark.parametrize(
    "argv,message",
    [
        (
            ["evaluate", "--offset", "h3_dz_mm"],
            "error: --offset 'h3_dz_mm': expected NAME=VALUE, e.g. h3_dz_mm=10",
        ),
        (
            ["evaluate", "--offset", "h3dz=1"],
            "error: --offset h3dz: not an offset name (expected POINT_dx_mm, POINT_dy_mm or POINT_dz_mm, "
            "POINT a hardpoint: h1, h2, h3, ... of a McPherson; lower_front_pivot, lower_rear_pivot, "
            "upper_front_pivot, ... of a double wishbone)",
        ),
        (
            ["evaluate", "--offset", "h3_dz_mm=ten"],
            "error: --offset h3_dz_mm: 'ten' is not a number of millimetres",
        ),
        (["evaluate", "missing.toml"], "error: missing.toml: no such file"),
    ],
)
def test_cli_input_errors_exit_2(capsys, argv, message):
    assert main(argv) == 2
    assert capsys.readouterr().err.strip() == message


@pytest.mark.slow
def test_console_script_and_cli_py_agree():
    import subprocess
    import sys

    a = subprocess.run(
        [sys.executable, str(ROOT / "cli.py"), "evaluate", "--json"], capture_output=True, text=True
    )
    assert a.returncode == 0
    b = subprocess.run(
        [sys.executable, "-m", "suspopt", "evaluate", "--json"], capture_output=True, text=True
    )
    assert b.returncode == 0 and a.stdout == b.stdout


def test_plot_of_a_failing_geometry_leaves_failed_points_out_and_says_so(problem):
    from suspopt.model.evaluate import dense_curve

    curve = dense_curve(problem, {"h7_dy_mm": -330})
    assert curve.attrs["failed_points"] > 0
    assert curve["rack_force_N"].notna().all() and curve["ay_mps2"].max() < 5.6  # fails from 5.566 on
    assert dense_curve(problem).attrs["failed_points"] == 0


def test_inverse_refuses_to_overwrite_its_own_problem_file(tmp_path, capsys):
    path = tmp_path / "problem.toml"
    path.write_text(TEXT)
    code = main(["inverse", str(path), "--targets", str(ROOT / "problems" / "targets_example.toml"),
                 "--out", str(tmp_path)])  # fmt: skip
    assert code == 2 and "which is the problem file given" in capsys.readouterr().err
    assert path.read_text() == TEXT


def test_a_sweep_in_which_every_configuration_fails_is_exit_1(tmp_path, capsys):
    path = tmp_path / "grip.toml"
    path.write_text(TEXT.replace("ay_max_mps2 = 8.5638", "ay_max_mps2 = 9.0"))
    code = main(
        ["sweep", str(path), "--design", "lhs", "--samples", "4", "--out", str(tmp_path / "s"), "--quiet"]
    )
    assert code == 1
    assert (
        "FAILED: every configuration failed; the first: load_case.ay_max_mps2 = 9" in capsys.readouterr().err
    )


def test_a_named_thesis_offset_is_refused_on_a_double_wishbone(tmp_path, capsys):
    # even at the default bounds: the file names it, so it is not a default to give way
    targets = tmp_path / "t.toml"
    targets.write_text("[targets]\nmax_rack_force_N = 1300\n[design_space]\nh3_dz_mm = [-10, 10]\n")
    code = main(["inverse", str(ROOT / "problems" / "lotus_double_wishbone.toml"), "--targets", str(targets),
                 "--out", str(tmp_path / "inv")])  # fmt: skip
    assert code == 2 and "h3_dz_mm moves h3, a point of a McPherson corner" in capsys.readouterr().err
