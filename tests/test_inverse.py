"""Inverse design: round trip, bounds and constraints, unreachable targets, the stationarity max."""

import json
from pathlib import Path

import numpy as np
import pytest

from suspopt import evaluate, load_problem
from suspopt.cli import main
from suspopt.errors import ProblemError
from suspopt.studies.optimise.inverse import inverse
from suspopt.studies.optimise.targets import load_targets, targets_from_dict
from suspopt.studies.sweep.run import sweep

pytestmark = pytest.mark.slow  # multi-start IPOPT solves

ROOT = Path(__file__).resolve().parents[1]
CHOSEN = {"h3_dx_mm": 3.0, "h3_dy_mm": -4.0, "h3_dz_mm": 6.0, "h4_dx_mm": -5.0, "h4_dy_mm": 2.0,
          "h4_dz_mm": -3.0, "h8_dx_mm": 4.0, "h8_dy_mm": -2.0}  # fmt: skip


@pytest.fixture(scope="module")
def round_trip(problem):
    perf = evaluate(problem, CHOSEN).performance
    names = ("max_rack_force_N", "on_centre_rate_N_per_deg", "drop_rate_N_per_deg", "ay_at_max_mps2")
    doc = {"targets": {k: perf[k] for k in names}}
    # starts from a Latin hypercube that does not contain the chosen configuration
    return perf, inverse(problem, targets_from_dict(doc), starts=4, seed=11)


def test_round_trip_hits_the_targets(round_trip):
    perf, result = round_trip
    assert result.status == "solved"
    for e in result.targets:
        assert e["achieved"] == pytest.approx(perf[e["name"]], rel=1e-3), e["name"]
    assert all(s["start_offsets_mm"] != CHOSEN for s in result.starts)


def test_stationarity_maximum_equals_the_forward_maximum(round_trip, problem):
    _, result = round_trip
    forward = evaluate(problem, result.offsets_mm)
    for k in ("max_rack_force_N", "slip_at_max_deg", "ay_at_max_mps2"):
        assert result.optimiser[k] == pytest.approx(forward.performance[k], rel=1e-6), k
    assert result.agree


def test_bounds_and_constraints_hold(problem, tmp_path):
    targets = load_targets(ROOT / "problems" / "targets_example.toml")
    result = inverse(problem, targets, starts=6, seed=2)
    assert result.status == "solved"
    for s in result.starts:
        for name, v in s["offsets_mm"].items():
            lo, hi = targets.design_space[name]
            assert lo <= v <= hi, (s["start"], name, v)
    assert 12.5 <= result.achieved["kpi_deg"] <= 13.5
    assert result.achieved["on_centre_rate_N_per_deg"] >= 700 * (1 - 1e-9)
    assert result.achieved["max_rack_force_N"] == pytest.approx(1900, rel=1e-3)


def test_binding_constraint_is_never_crossed(problem):
    # more force than the design space gives, with castor capped: the cap must hold and bind
    doc = {"targets": {"max_rack_force_N": 3500}, "constraints": {"castor_deg": {"max": 3.6}}}
    result = inverse(problem, targets_from_dict(doc), starts=3, seed=5)
    assert result.status == "unreachable"
    assert result.achieved["castor_deg"] <= 3.6
    assert result.achieved["castor_deg"] == pytest.approx(3.6, abs=1e-6)
    assert {"constraint": "castor_deg", "at": "max"} in result.active


def test_unreachable_target_report(problem, tmp_path, capsys):
    out = tmp_path / "inv"
    code = main(["inverse", "--targets", str(ROOT / "problems" / "targets_unreachable.toml"),
                 "--starts", "3", "--out", str(out)])  # fmt: skip
    assert code == 3
    text = capsys.readouterr().out
    assert text.startswith("unreachable: not reachable inside the design space: max_rack_force_N missed")
    report = json.loads((out / "inverse.json").read_text())
    assert report["status"] == "unreachable" and report["active"]
    got = report["achieved"]["max_rack_force_N"]
    # the closest design: no corner of the +-10 mm cube gives more rack force (a second method)
    corners = sweep(problem, "factorial", levels=2, range_mm=10)
    assert got >= float(corners["max_rack_force_N"].max()) - 1e-6
    assert got < 4000
    assert set(report["hardpoints_mm"]) == {f"h{i}" for i in range(1, 9)}


def test_outputs_and_optimised_problem_file(problem, tmp_path):
    out = tmp_path / "inv"
    assert main(["inverse", "--targets", str(ROOT / "problems" / "targets_example.toml"),
                 "--starts", "2", "--out", str(out)]) == 0  # fmt: skip
    report = json.loads((out / "inverse.json").read_text())
    for key in ("status", "offsets_mm", "hardpoints_mm", "achieved", "targets", "iterations",
                "wall_time_s", "starts"):  # fmt: skip
        assert key in report
    optimised = load_problem(out / "problem.toml")
    again = evaluate(optimised)
    assert again.performance["max_rack_force_N"] == pytest.approx(
        report["achieved"]["max_rack_force_N"], rel=1e-9
    )
    for h, p in report["hardpoints_mm"].items():
        np.testing.assert_allclose(optimised.hardpoints_mm[h], p, atol=1e-9)
    for name in ("inverse_vs_ay.png", "inverse_vs_slip.png"):
        assert (out / name).read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize(
    "doc,message",
    [
        ({"targets": {"max_force": 1900}}, "targets.max_force: no such quantity"),
        ({"targets": {"kpi_deg": {"min": 14, "max": 12}}},
         "targets.kpi_deg: empty range, min = 14 > max = 12"),
        ({"targets": {"kpi_deg": {}}}, "targets.kpi_deg: expected a number"),
        ({"targets": {"max_rack_force_N": 1900}, "constraints": {"toe": {"max": 1}}},
         "constraints.toe: no such quantity"),
        ({"targets": {"max_rack_force_N": 1900}, "design_space": {"h3_dz_mm": [5, -5]}},
         "design_space.h3_dz_mm: empty range, low = 5 > high = -5"),
        ({"targets": {"max_rack_force_N": 1900}, "design_space": {"h9_dz_mm": [-5, 5]}},
         "design_space.h9_dz_mm: not an offset name"),
        ({"targets": {"max_rack_force_N": {"value": 1900, "weight": -1}}},
         "targets.max_rack_force_N.weight: must be > 0, got -1"),
        ({"target": {"max_rack_force_N": 1900}}, "target: unknown table"),
        ({"constraints": {"kpi_deg": {"max": 13}}}, "targets: no targets given"),
    ],
)  # fmt: skip
def test_bad_targets_name_the_key(doc, message):
    with pytest.raises(ProblemError) as err:
        targets_from_dict(doc, "t.toml")
    assert str(err.value).startswith(f"t.toml: {message}")


def test_bad_targets_file_exit_2(tmp_path, capsys):
    path = tmp_path / "t.toml"
    path.write_text("[targets]\nkpi = 13\n")
    assert main(["inverse", "--targets", str(path)]) == 2
    assert capsys.readouterr().err.startswith(f"error: {path}: targets.kpi: no such quantity")
