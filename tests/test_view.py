"""suspopt view: the poses it draws (suspopt.model.poses) and the files it writes.

The poses are checked against what a mechanism must do, not against their own numbers: every rigid
link keeps its length in every pose, the design pose is the problem's hardpoints (the right corner
their mirror image), the rack moves both inner track-rod joints by its travel, a bump pose lifts
the contact points by the travel, each contact point lies the loaded radius below its wheel
centre, the steering axis' ground point lies on the ground and on the axis, and in roll both
contact points lie on one tilted ground.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from suspopt.cli import main
from suspopt.cli import view as cli_view
from suspopt.io.problem import load_problem
from suspopt.model.poses import compute_poses

ROOT = Path(__file__).resolve().parents[1]
VEHICLE = ROOT / "problems" / "thesis_vehicle.toml"
SLIDING = {"strut", "damper"}  # the links whose length is the suspension's travel


@pytest.fixture(scope="module")
def thesis():
    problem = load_problem()
    return problem, compute_poses(problem, bump_mm=[-40.0, 0.0, 40.0], rack_mm=[-30.0, 0.0, 30.0],
                                  roll_deg=[-2.0, 0.0, 2.0])  # fmt: skip


@pytest.fixture(scope="module")
def car():
    problem = load_problem(VEHICLE)
    return problem, compute_poses(problem, bump_mm=[0.0, 50.0], rack_mm=[0.0, 20.0], roll_deg=[0.0, 2.5])


def xyz(poses, frame, corner, point):
    p = poses.points
    row = p[(p["frame"] == frame) & (p["corner"] == corner) & (p["point"] == point)]
    assert len(row) == 1
    return row[["x_mm", "y_mm", "z_mm"]].to_numpy()[0]


def frame_of(poses, label):
    return int(poses.frames.loc[poses.frames["label"] == label, "frame"].iloc[0])


def wheel(poses, frame, corner):
    w = poses.wheels
    return w[(w["frame"] == frame) & (w["corner"] == corner)].iloc[0]


@pytest.mark.parametrize("which", ["thesis", "car"])
def test_rigid_links_keep_their_length_in_every_pose(which, request):
    _, poses = request.getfixturevalue(which)
    assert poses.failed == []
    design = frame_of(poses, "bump 0 mm")
    for corner, links in poses.links.items():
        for name, chain in links:
            if name in SLIDING:
                continue
            for a, b in zip(chain[:-1], chain[1:], strict=True):
                length = np.linalg.norm(xyz(poses, design, corner, a) - xyz(poses, design, corner, b))
                for frame in poses.frames["frame"]:
                    got = np.linalg.norm(xyz(poses, frame, corner, a) - xyz(poses, frame, corner, b))
                    assert got == pytest.approx(length, abs=1e-6), (corner, a, b, frame)


def test_the_design_pose_is_the_problem_and_its_mirror(thesis):
    problem, poses = thesis
    design = frame_of(poses, "bump 0 mm")
    for h, p in problem.hardpoints_mm.items():
        assert xyz(poses, design, "front left", h) == pytest.approx(p, abs=1e-9)
        assert xyz(poses, design, "front right", h) == pytest.approx((p[0], -p[1], p[2]), abs=1e-9)


def test_the_rack_moves_both_inner_joints_by_its_travel(thesis):
    problem, poses = thesis
    h7 = np.array(problem.hardpoints_mm["h7"])
    frame = frame_of(poses, "rack 30 mm")
    for corner, sign in (("front left", 1.0), ("front right", -1.0)):
        got = xyz(poses, frame, corner, "h7")
        assert got == pytest.approx((h7[0], sign * h7[1] + 30.0, h7[2]), abs=1e-9)
        contact = wheel(poses, frame, corner)
        # at their static height: the design wheel centre's 259.1 mm less the loaded radius
        assert contact["contact_z_mm"] == pytest.approx(259.1 - 289.0, abs=1e-6)


def test_bump_lifts_the_contact_points_and_the_wheel_stays_round(thesis):
    _, poses = thesis
    for label, lift in (("bump 40 mm", 40.0), ("bump -40 mm", -40.0)):
        frame = frame_of(poses, label)
        for corner in ("front left", "front right"):
            w = wheel(poses, frame, corner)
            assert w["contact_z_mm"] == pytest.approx(259.1 - 289.0 + lift, abs=1e-6)
            centre = np.array([w["centre_x_mm"], w["centre_y_mm"], w["centre_z_mm"]])
            contact = np.array([w["contact_x_mm"], w["contact_y_mm"], w["contact_z_mm"]])
            assert np.linalg.norm(centre - contact) == pytest.approx(289.0, abs=1e-6)
            # the steering axis' ground point: on the ground (the contact point's height, flat
            # ground) and on the line of the ball joint h3 and the strut top h4
            ground = np.array([w["ground_x_mm"], w["ground_y_mm"], w["ground_z_mm"]])
            assert ground[2] == pytest.approx(contact[2], abs=1e-6)
            h3, h4 = xyz(poses, frame, corner, "h3"), xyz(poses, frame, corner, "h4")
            assert np.linalg.norm(np.cross(ground - h3, h4 - h3)) / np.linalg.norm(h4 - h3) < 1e-6
            # the axis drawn to the ground starts at its upper end, the strut top h4
            top = np.array([w["axis_top_x_mm"], w["axis_top_y_mm"], w["axis_top_z_mm"]])
            assert top == pytest.approx(h4, abs=1e-6)


def test_in_roll_both_contact_points_lie_on_one_tilted_ground(thesis):
    _, poses = thesis
    frame = frame_of(poses, "roll 2 deg")
    row = poses.frames[poses.frames["frame"] == frame].iloc[0]
    # positive roll raises the body's right side: the ground, seen from the body, tilts by 2 deg
    assert math.degrees(math.atan2(row["normal_y"], row["normal_z"])) == pytest.approx(2.0, abs=1e-12)
    left, right = (wheel(poses, frame, c) for c in ("front left", "front right"))
    d = np.array([0.0, right["contact_y_mm"] - left["contact_y_mm"],
                  right["contact_z_mm"] - left["contact_z_mm"]])  # fmt: skip
    assert d @ np.array([0.0, row["normal_y"], row["normal_z"]]) == pytest.approx(0.0, abs=1e-6)
    # the body's right side rises: seen from the body, the ground falls away on the right
    assert right["contact_z_mm"] < left["contact_z_mm"]


def test_a_whole_car_has_four_corners_and_its_rear_is_not_steered(car):
    problem, poses = car
    assert sorted(poses.links) == ["front left", "front right", "rear left", "rear right"]
    rear = dict(problem.load_case.rear.points_mm)
    design, rack = frame_of(poses, "bump 0 mm"), frame_of(poses, "rack 20 mm")
    for h, p in rear.items():
        assert xyz(poses, rack, "rear left", h) == pytest.approx(p, abs=1e-9)
        assert xyz(poses, design, "rear right", h) == pytest.approx((p[0], -p[1], p[2]), abs=1e-9)
    bump = frame_of(poses, "bump 50 mm")
    assert wheel(poses, bump, "rear left")["contact_z_mm"] == pytest.approx(259.1 - 289.0 + 50.0, abs=1e-6)
    # the double wishbone's steering axis runs up to its upper ball joint
    w = wheel(poses, bump, "rear right")
    top = (w["axis_top_x_mm"], w["axis_top_y_mm"], w["axis_top_z_mm"])
    assert top == pytest.approx(xyz(poses, bump, "rear right", "upper_ball_joint"), abs=1e-6)


@pytest.mark.slow
def test_the_command_writes_a_small_offline_html_and_a_png(tmp_path, capsys):
    out = tmp_path / "v"
    assert main(["view", "--offset", "h3_dz_mm=10", "--compare", str(ROOT / "suspopt" / "data" /
                 "thesis_mcpherson.toml"), "--out", str(out)]) == 0  # fmt: skip
    html = (out / "view.html").read_text()
    assert (out / "view.html").stat().st_size < 5_000_000
    tags = re.findall(r"<script\b[^>]*>", html)
    assert tags and not any("src=" in tag for tag in tags)  # plotly's JavaScript is in the file
    # the compared design (the base) moved h3 by -10 mm in z against the offset problem
    assert "h3 (+0.0, +0.0, -10.0) mm" in html
    assert (out / "view.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "MB, 25 poses" in capsys.readouterr().out


def test_without_plotly_the_command_says_how_to_install_it(monkeypatch, tmp_path, capsys):
    monkeypatch.setattr(cli_view, "plotly_missing", lambda: True)
    assert main(["view", "--out", str(tmp_path)]) == 2
    assert "pip install 'suspopt[view]'" in capsys.readouterr().err


def test_bad_options_are_messages(tmp_path, capsys):
    assert main(["view", "--bump", "-5", "--out", str(tmp_path)]) == 2
    assert "--bump" in capsys.readouterr().err
    assert main(["view", "--roll=-1", "--out", str(tmp_path)]) == 2
    assert "--roll: must be a number of degrees above 0" in capsys.readouterr().err
    assert main(["view", "--compare", str(tmp_path / "missing.toml"), "--out", str(tmp_path)]) == 2
    assert "missing.toml: no such file" in capsys.readouterr().err


def test_inverse_and_pareto_write_their_design_over_the_base(monkeypatch, tmp_path, capsys):
    problem = load_problem()
    cli_view.view_of_result(problem, {"h4_dy_mm": 4.0}, tmp_path, "the inverse design")
    html = (tmp_path / "view.html").read_text()
    assert "h4 (+0.0, +4.0, +0.0) mm" in html and "the inverse design (dotted)" in html
    monkeypatch.setattr(cli_view, "plotly_missing", lambda: True)
    cli_view.view_of_result(problem, {"h4_dy_mm": 4.0}, tmp_path / "none", "the inverse design")
    assert "note: no view.html (plotly is not installed" in capsys.readouterr().out
    assert not (tmp_path / "none").exists()


@pytest.mark.slow  # over 3 s: the fast subset keeps to its 2 minutes
def test_the_analysis_report_links_a_view_beside_it(tmp_path):
    from analysis_tables import synthetic_table

    from suspopt.report.analysis import write_report
    from suspopt.statistics.analysis import analyze

    a = analyze(synthetic_table(), degree=2)
    write_report(a, tmp_path / "without", source="synthetic")
    assert "view.html" not in (tmp_path / "without" / "report.md").read_text()
    (tmp_path / "with").mkdir()
    (tmp_path / "with" / "view.html").write_text("<html></html>")
    write_report(a, tmp_path / "with", source="synthetic")
    assert "[view.html](view.html)" in (tmp_path / "with" / "report.md").read_text()
    assert 'href="view.html"' in (tmp_path / "with" / "report.html").read_text()


def test_a_view_too_large_keeps_every_other_pose_with_design_and_ends():
    import pandas as pd

    rows = [("bump", v) for v in (-80, -60, -40, -20, 0, 20, 40, 60, 80)]
    rows += [("roll", v) for v in (-3, -2, -1, 0, 1, 2, 3)]
    kept = cli_view.thin(pd.DataFrame(rows, columns=["sweep", "value"]))
    assert kept.groupby("sweep")["value"].apply(list).to_dict() == {
        "bump": [-80, -40, 0, 40, 80], "roll": [-3, -1, 0, 1, 3],
    }  # fmt: skip
