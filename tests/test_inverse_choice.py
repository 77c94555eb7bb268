"""Inverse design: which design is returned (issue 8, item 6).

The optimiser's stationary point must be the forward model's maximum, the result is never worse
than the best starting design, and when many designs meet the targets the smallest change of
the hardpoints is returned. The smallest change is checked by its optimality condition: a
nearest point d to the set {q(d) = t} (or {q(d) >= t}, active) is parallel to the gradient of q
there, which finite differences of the forward model give independently of the NLP.
"""

import numpy as np
import pytest

from suspopt import evaluate
from suspopt.errors import ProblemError
from suspopt.model.evaluate import dense_curve
from suspopt.studies.optimise.inverse import inverse
from suspopt.studies.optimise.targets import targets_from_dict

FACTORS = ("h3_dx_mm", "h3_dy_mm", "h3_dz_mm", "h4_dx_mm", "h4_dy_mm", "h4_dz_mm", "h8_dx_mm", "h8_dy_mm")
WIDE = [f"{h}_d{c}_mm" for h in ("h3", "h4", "h8") for c in "xyz"] + ["h6_dx_mm", "h6_dy_mm", "h7_dy_mm"]
FD_STEP_MM = 0.01  # central differences: O(h²) error far below the 1e-3 the tests allow


def _norm(offsets: dict) -> float:
    return float(np.linalg.norm([v for v in offsets.values()]))


def _gradient(problem, offsets: dict, quantity: str) -> np.ndarray:
    """d quantity / d offset [per mm] at ``offsets`` by central differences of the forward model."""
    grad = []
    for name in FACTORS:
        values = []
        for sign in (1, -1):
            moved = dict(offsets, **{name: offsets[name] + sign * FD_STEP_MM})
            r = evaluate(problem, moved)
            values.append({**r.design_factors, **r.performance}[quantity])
        grad.append((values[0] - values[1]) / (2 * FD_STEP_MM))
    return np.array(grad)


def _cosine(a, b) -> float:
    return float(np.dot(a, b) / (np.linalg.norm(a) * np.linalg.norm(b)))


def test_issue_case_is_never_worse_than_the_base(problem):
    # issue 8, item 6: far more force than any design gives, +-50 mm on twelve offsets. From these
    # two starts IPOPT stops at stationary points that are not the maximum (one of them an 11 N
    # curve, which the earlier code returned although the base gives 1843 N)
    doc = {"targets": {"max_rack_force_N": 100000}, "design_space": {k: [-50, 50] for k in WIDE}}
    result = inverse(problem, targets_from_dict(doc), starts=2, seed=4)
    base = evaluate(problem).performance["max_rack_force_N"]
    got = result.achieved["max_rack_force_N"]
    assert result.status == "unreachable"
    assert got >= base
    # never worse than the best start, by the same objective on the forward model's values
    objective = ((got - 100000) / 100000) ** 2
    # (a start whose own design fails has no objective: since model version 4 start 1's design,
    # whose rack force is negative at every ay, fails as not centring instead of scoring -0.0 N)
    scored = [s["start_objective"] for s in result.starts if s["start_objective"] is not None]
    assert scored and objective <= min(scored) * (1 + 1e-12)
    for s in result.starts:
        assert s["accepted"] or "is not the maximum of the curve" in s["reason"] or "fails" in s["reason"]
    assert any(not s["accepted"] for s in result.starts)
    # the value returned is the curve's maximum: a fine grid of the forward model never exceeds it
    curve = dense_curve(problem, result.offsets_mm)
    assert got >= curve["rack_force_N"].max() * (1 - 1e-9)


def test_no_accepted_solution_returns_the_best_start(problem):
    # two IPOPT iterations leave every run short of stationarity: all are rejected, and the best
    # starting design itself comes back, said to be one
    result = inverse(problem, targets_from_dict({"targets": {"max_rack_force_N": 1900}}), starts=3,
                     seed=1, max_iter=2)  # fmt: skip
    assert not any(s["accepted"] for s in result.starts)
    best = min(result.starts, key=lambda s: s["start_objective"])
    assert result.chosen in (f"start {best['start']}", "the base design")
    assert result.offsets_mm == best["start_offsets_mm"]
    assert result.optimiser == {} and result.agree is None
    assert "no IPOPT solution improved on the starting designs" in result.message
    got = result.achieved["max_rack_force_N"]
    assert ((got - 1900) / 1900) ** 2 == pytest.approx(best["start_objective"], rel=1e-9)


def test_a_range_the_base_meets_leaves_the_base_unchanged(problem):
    kpi = evaluate(problem).design_factors["kpi_deg"]
    # off-centre on purpose: an interior-point method left alone drifts towards a range's middle
    doc = {"targets": {"kpi_deg": {"min": kpi - 0.4, "max": kpi + 2}}}
    result = inverse(problem, targets_from_dict(doc), starts=3, seed=1)
    assert result.status == "solved"
    assert all(abs(v) < 1e-6 for v in result.offsets_mm.values())
    assert result.achieved["kpi_deg"] == kpi
    assert "returned unchanged" in result.message


def test_a_range_the_base_misses_gives_the_nearest_design(problem):
    kpi = evaluate(problem).design_factors["kpi_deg"]
    low = kpi + 0.25
    result = inverse(problem, targets_from_dict({"targets": {"kpi_deg": {"min": low}}}), starts=3, seed=1)
    assert result.status == "solved"
    assert result.achieved["kpi_deg"] == pytest.approx(low, abs=1e-6)  # active: no more than needed
    d = np.array([result.offsets_mm[k] for k in FACTORS])
    assert _cosine(d, _gradient(problem, result.offsets_mm, "kpi_deg")) > 1 - 1e-6


@pytest.fixture(scope="module")
def met_value(problem):
    doc = {
        "targets": {"max_rack_force_N": 1900, "on_centre_rate_N_per_deg": {"min": 700}},
        "constraints": {"kpi_deg": {"min": 12.5, "max": 13.5}},
    }
    return inverse(problem, targets_from_dict(doc), starts=4, seed=3)


def test_a_met_value_target_gives_the_smallest_change(met_value, problem):
    result = met_value
    assert result.status == "solved"
    # the value is held where phase one put it, not anywhere inside the 0.1 % that counts as met
    assert result.achieved["max_rack_force_N"] == pytest.approx(1900, abs=5e-5)
    others = [s for s in result.starts if s["accepted"] and s["objective"] <= 1e-12]
    assert len(others) >= 2
    assert all(_norm(result.offsets_mm) < _norm(s["offsets_mm"]) - 1e-6 for s in others)


def test_the_smallest_change_is_parallel_to_the_force_gradient(met_value, problem):
    # on-centre rate and KPI are inside their ranges there, so only F = 1900 binds
    result = met_value
    assert result.achieved["on_centre_rate_N_per_deg"] > 700 and 12.5 < result.achieved["kpi_deg"] < 13.5
    assert not result.active
    d = np.array([result.offsets_mm[k] for k in FACTORS])
    assert _cosine(d, _gradient(problem, result.offsets_mm, "max_rack_force_N")) > 1 - 1e-6


def test_starts_must_be_positive(problem):
    with pytest.raises(ProblemError, match=r"^starts: must be an integer >= 1, got 0$"):
        inverse(problem, targets_from_dict({"targets": {"kpi_deg": 13}}), starts=0)
