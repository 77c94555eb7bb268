"""Pareto fronts: no point dominated by random designs of the same space, the front monotone."""

import numpy as np
import pandas as pd
import pytest

from suspopt import ProblemError, evaluate
from suspopt.cli import main
from suspopt.studies.optimise.pareto import pareto, parse_objectives
from suspopt.studies.optimise.targets import targets_from_dict

pytestmark = pytest.mark.slow  # a Pareto front of IPOPT solves

OBJECTIVES = "max_rack_force_N:min,on_centre_rate_N_per_deg:max"
# three free offsets, the other five held: a random cloud of 1500 designs covers a 3-D space well
SPACE = {"h3_dx_mm": [-10, 10], "h4_dx_mm": [-10, 10], "h8_dx_mm": [-10, 10]}
SPACE.update({k: [0, 0] for k in ("h3_dy_mm", "h3_dz_mm", "h4_dy_mm", "h4_dz_mm", "h8_dy_mm")})
CLOUD = 1500
# a front point is an IPOPT optimum to a relative 1e-8 of the objective; a random design counts
# as dominating only if it is better by more than this in both objectives
DOMINANCE_REL = 1e-6


@pytest.fixture(scope="module")
def result(problem):
    targets = targets_from_dict(
        {"constraints": {"kpi_deg": {"max": 13.3}}, "design_space": SPACE}, require_targets=False
    )
    return pareto(problem, OBJECTIVES, targets, points=6, starts=2, seed=3, cloud=CLOUD)


def test_every_point_is_on_the_front(result):
    assert len(result.points) == 6
    assert result.points["on_front"].all(), result.points["reason"].tolist()
    assert (result.points["kpi_deg"] <= 13.3 + 1e-9).all()


def test_front_is_monotone(result):
    f = result.front()
    force, rate = f["max_rack_force_N"].to_numpy(), f["on_centre_rate_N_per_deg"].to_numpy()
    # walking from the best force to the best rate: the force only rises, the rate only rises
    assert np.all(np.diff(force) > 0) and np.all(np.diff(rate) > 0)


def test_no_random_design_dominates_a_front_point(result):
    c = result.cloud
    assert len(c) == CLOUD
    c = c[c["feasible"]]
    assert len(c) > CLOUD // 3  # the constraint must leave a real cloud to compare with
    cf, cr = c["max_rack_force_N"].to_numpy(), c["on_centre_rate_N_per_deg"].to_numpy()
    for _, p in result.front().iterrows():
        f, r = p["max_rack_force_N"], p["on_centre_rate_N_per_deg"]
        better = (cf < f * (1 - DOMINANCE_REL)) & (cr > r * (1 + DOMINANCE_REL))
        assert not better.any(), (f, r, cf[better][:3], cr[better][:3])


def test_front_lies_on_the_edge_of_the_cloud(result):
    """The cloud must come close to the front (else the dominance check proves nothing): the best
    random rate at a force no larger than a front point's is within 3 % of the front's rate."""
    c = result.cloud[result.cloud["feasible"]]
    close = 0
    for _, p in result.front().iterrows():
        below = c[c["max_rack_force_N"] <= p["max_rack_force_N"]]
        if len(below) and below["on_centre_rate_N_per_deg"].max() >= 0.97 * p["on_centre_rate_N_per_deg"]:
            close += 1
    assert close >= len(result.front()) - 2


def test_points_are_the_forward_model(result, problem):
    p = result.points.iloc[3]
    offsets = {k: float(p[k]) for k in SPACE}
    fwd = evaluate(problem, offsets)
    for k, v in {**fwd.design_factors, **fwd.performance}.items():
        assert p[k] == pytest.approx(v, rel=1e-12, abs=1e-12), k


def test_a_failed_point_is_flagged_never_a_number(problem):
    """A point whose design the forward model cannot evaluate: flagged, its quantities NaN."""
    from suspopt.model.performance import QUANTITIES
    from suspopt.studies.optimise.pareto import _Front, _row, front_targets

    front = _Front(problem, parse_objectives(OBJECTIVES), front_targets(problem, None), "iso", 50)
    n = len(front.nlp.names)
    failed = {"converged": False, "values": dict.fromkeys(QUANTITIES), "error": "diverged"}
    r = {"x": np.zeros(n + 1), "forward": failed, "reason": "the forward model fails here: diverged",
         "ipopt_status": "Solve_Succeeded", "iterations": 3}  # fmt: skip
    row = _row(front, 4, r, 0.5, "")
    assert not row["on_front"] and not row["forward_converged"]
    assert all(np.isnan(row[k]) for k in QUANTITIES)
    assert row["reason"].startswith("the forward model fails")


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("max_rack_force_N:min", "--objectives: give two objectives NAME:min or NAME:max"),
        (
            "max_rack_force:min,kpi_deg:max",
            "--objectives: 'max_rack_force' is no design factor or performance",
        ),
        (
            "max_rack_force_N:low,kpi_deg:max",
            "--objectives: 'max_rack_force_N:low': say NAME:min or NAME:max",
        ),
        ("kpi_deg:min,kpi_deg:max", "--objectives: the two objectives are the same quantity, kpi_deg"),
    ],
)
def test_bad_objectives(text, message):
    with pytest.raises(ProblemError) as err:
        parse_objectives(text)
    assert str(err.value).startswith(message)


def test_value_targets_refused(problem):
    t = targets_from_dict({"targets": {"max_rack_force_N": 1900}}, "t.toml")
    with pytest.raises(ProblemError, match="t.toml: targets.max_rack_force_N: a value target has no place"):
        pareto(problem, OBJECTIVES, t)


def test_cli(tmp_path, capsys):
    t = tmp_path / "t.toml"
    held = ("h3_dy_mm", "h3_dz_mm", "h4_dx_mm", "h4_dy_mm", "h4_dz_mm", "h8_dy_mm")
    t.write_text(
        "[design_space]\nh3_dx_mm = [-5, 5]\nh8_dx_mm = [-5, 5]\n" + "".join(f"{k} = [0, 0]\n" for k in held)
    )
    out = tmp_path / "par"
    code = main(["pareto", "--objectives", OBJECTIVES, "--targets", str(t), "--points", "3", "--starts", "1",
                 "--cloud", "20", "--out", str(out)])  # fmt: skip
    assert code == 0, capsys.readouterr()
    df = pd.read_csv(out / "pareto.csv")
    assert len(df) == 3 and {"h3_dx_mm", "castor_deg", "max_rack_force_N", "ipopt_status"} <= set(df.columns)
    assert (out / "pareto.png").read_bytes()[:4] == b"\x89PNG"
    assert "3 of 3 points on the front" in capsys.readouterr().out
    assert main(["pareto", "--objectives", "kpi_deg:min", "--out", str(out)]) == 2
    assert main(["pareto", "--objectives", OBJECTIVES, "--points", "1", "--out", str(out)]) == 2


def test_a_scatter_requirement_is_refused_by_name(capsys):
    from suspopt.cli import main

    argv = ["pareto", "--objectives", "max_rack_force_N:min,on_centre_rate_N_per_deg:max",
            "--targets", "problems/targets_robust.toml", "--out", "/tmp/suspopt-pareto-robust"]  # fmt: skip
    assert main(argv) == 2
    assert (
        "a scatter requirement (sigmas, sigma_max) has no place on a Pareto front" in capsys.readouterr().err
    )


def test_a_targets_file_on_a_double_wishbone_takes_its_design_space():
    from suspopt import load_problem
    from suspopt.corners.hardpoints import default_factors
    from suspopt.studies.optimise.pareto import front_targets

    dw = load_problem("problems/lotus_double_wishbone.toml")
    t = targets_from_dict({"constraints": {"kpi_deg": {"min": 5.0}}}, require_targets=False)  # no space
    front = front_targets(dw, t)
    assert sorted(front.design_space) == sorted(default_factors("double_wishbone"))
    assert [c.name for c in front.constraints] == ["kpi_deg"]
    named = targets_from_dict({"targets": {"kpi_deg": {"min": 5.0}}, "design_space": {"h3_dx_mm": [-5, 5]}})
    with pytest.raises(ProblemError, match="h3"):  # a McPherson point named on purpose is refused
        front_targets(dw, named)


def test_a_dominated_point_is_not_on_the_front():
    """Issue 18: an epsilon-constraint solve stuck at a local optimum was flagged as on the front
    although another point beat it in both objectives. Three points by hand: (min f, max g)."""
    from types import SimpleNamespace

    from suspopt.studies.optimise.pareto import Objective, flag_dominated

    front = SimpleNamespace(objectives=(Objective("f", "min"), Objective("g", "max")), scales=(10.0, 2.0))
    rows = [
        {"point": 0, "f": 1.0, "g": 1.0, "on_front": True, "reason": ""},
        {"point": 1, "f": 2.0, "g": 3.0, "on_front": True, "reason": ""},
        {"point": 2, "f": 2.5, "g": 2.0, "on_front": True, "reason": ""},  # worse than 1 in both
        {"point": 3, "f": 2.0, "g": 3.0 - 1e-12, "on_front": True, "reason": ""},  # a tie with 1
        {"point": 4, "f": 0.5, "g": 9.0, "on_front": False, "reason": "IPOPT failed"},  # not counted
    ]
    flag_dominated(front, rows)
    assert [r["on_front"] for r in rows] == [True, True, False, True, False]
    assert rows[2]["reason"].startswith("dominated by point 1")
    assert rows[4]["reason"] == "IPOPT failed"
