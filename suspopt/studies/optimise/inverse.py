"""Inverse design: IPOPT moves hardpoints inside a design space until the steering hits targets.

Formulation (one NLP per start, on the same CasADi graph as the forward model):

- variables: the design-space offsets, each scaled by its bound (so they lie in [-1, 1] for a
  symmetric range), and, when the maximum rack force or its location is asked for, the scaled
  lateral acceleration of the maximum a* = ay* / ay_max;
- the maximum is a stationarity condition dF/day(offsets, ay*) = 0 (AD through the rootfinders),
  which is smooth in the offsets, unlike a maximum over grid points; F(ay*) is then the maximum,
  alpha(ay*) the slip at the maximum. When the curve still rises at ay_max (the forward model's
  maximum is the end of the grid) the same NLP is solved with ay* = ay_max and dF/day >= 0;
- value targets: weighted least squares of relative errors, sum w ((q - t) / |t|)^2;
- range targets and constraints: NLP constraints, scaled the same way (a range takes no weight);
- exact first derivatives (CasADi AD through every rootfinder); the Hessian is IPOPT's
  limited-memory approximation, since exact second derivatives of the stationarity condition
  would need third derivatives of the kinematics;
- robust goals (``sigmas = k`` on a range, ``sigma_max``; they need hardpoint tolerances): the
  first-order standard deviation sigma² = sum_k (dq/dp_k)² sigma_k² over every hardpoint
  coordinate p_k is a smooth expression of the variables (see
  :func:`~suspopt.studies.optimise.robust.variance_function`), and
  q - k sigma >= min, q + k sigma <= max and sigma² / sigma_max² <= 1 are NLP constraints. Their
  NLP gradients are second derivatives of the chain (third for the maximum's ay and slip).

A stationary point need not be the maximum (a minimum, a lower peak, a point of a curve whose
maximum is at ay_max), so every solution is checked against the forward model: the optimiser's
ay* and F(ay*) must be the forward model's maximum and every quantity its forward value, to
AGREE_REL_TOL; a solution that is not is rejected, with the reason kept. The candidates are the
accepted solutions and the starting designs themselves (a seeded Latin hypercube over the design
space, the first start the base design when it lies inside), all scored by the forward model:
the best is the feasible one of lowest objective, the smallest change of the hardpoints breaking
ties, else the least violation; so the result is never worse than the best start. When the
targets are met, a second NLP minimises the squared offsets with the ranges and constraints kept
and each value target's error held at its achieved size: many designs meet the targets, and the
smallest change is the one returned. A base design that meets ranges-only targets is returned
unchanged without running IPOPT.

With robust goals the forward check also scores every design's sigmas by the tolerance analysis
(:func:`suspopt.studies.tolerance.linearise`, which differentiates the nested rootfinder of the maximum,
not the NLP's formulas), and an optimiser's sigma must agree with it. With tolerances, the
result reports the sigma of every target and constraint at the design, first order and from a
Monte Carlo check of normal samples through the sweep engine.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from suspopt.corners.hardpoints import parse_rate_name
from suspopt.errors import ProblemError, check_int
from suspopt.model.evaluate import dense_curve, evaluate, finite_or_none
from suspopt.studies.optimise.nlp import (
    AGREE_REL_TOL,
    TargetNlp,
    best_candidate,
    candidate,
    feasible,
    start_designs,
    tie_limit,
)
from suspopt.studies.optimise.robust import needs_tolerances, scatter_report
from suspopt.studies.optimise.targets import FEAS_TOL, Targets, for_suspension

MET_REL_TOL = 1e-3  # a value target is met within 0.1 % of its value
HOLD_REL_TOL = 1e-9  # scaled: the smallest-change phase may let a value target's error grow this much
ACTIVE_TOL = 1e-6  # scaled: a bound or limit this close to the design holds it (it is active)
DEFAULT_MONTE_CARLO = 200  # samples of the Monte Carlo check at the solution


@dataclass
class InverseResult:
    """Outcome of an inverse design (see :func:`inverse`).

    ``chosen`` says where the design comes from: an IPOPT solution, the smallest-change solution
    that follows it, or a starting design itself (then ``optimiser`` is empty and ``agree`` is
    None: there are no optimiser values to compare).
    """

    status: str  # "solved", "unreachable" or "failed"
    message: str
    offsets_mm: dict
    hardpoints_mm: dict
    achieved: dict
    optimiser: dict
    targets: list
    active: list
    starts: list
    iterations: int
    wall_time_s: float
    agree: bool | None
    chosen: str = ""
    smallest_change: list = field(default_factory=list)
    problem: object = field(repr=False, default=None)
    scatter: dict = field(default_factory=dict)  # with tolerances: see robust.scatter_report
    # the bushing rates of the design space: {name: {"change_pct": ..., "N_per_mm": ...}}
    rates: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {
            "status": self.status,
            "message": self.message,
            "chosen": self.chosen,
            "offsets_mm": self.offsets_mm,
            **({"bushing_rates": self.rates} if self.rates else {}),
            "hardpoints_mm": {h: list(p) for h, p in self.hardpoints_mm.items()},
            "achieved": self.achieved,
            "optimiser": self.optimiser,
            "targets": self.targets,
            "active": self.active,
            "agree_with_forward_model": self.agree,
            "iterations": self.iterations,
            "wall_time_s": self.wall_time_s,
            "starts": self.starts,
            "smallest_change": self.smallest_change,
        } | ({"scatter": _json_clean(self.scatter)} if self.scatter else {})


def _json_clean(doc):
    """NaN and infinities as None, recursively (inverse.json is strict JSON)."""
    if isinstance(doc, dict):
        return {k: _json_clean(v) for k, v in doc.items()}
    if isinstance(doc, list | tuple):
        return [_json_clean(v) for v in doc]
    if isinstance(doc, float) and not math.isfinite(doc):
        return None
    return doc


class _Attempts:
    """The IPOPT runs of one inverse design, each checked against the forward model."""

    def __init__(self, nlp: TargetNlp):
        self.nlp = nlp
        self.iterations = 0

    def run(self, x0, at_end: bool, bands=None) -> dict:
        """One IPOPT run from x0 with its forward check (``reason`` empty when it is accepted)."""
        nlp = self.nlp
        r = nlp.solve(x0, at_end, bands)
        self.iterations += r["iterations"]
        fwd = nlp.forward(r["x"])[0]
        sigmas = nlp.optimiser_sigmas(r["x"], at_end)  # the sigma Function holds second derivatives
        reason, opt = nlp.check(r["x"], fwd, at_end, sigmas)
        r.update(forward=fwd, reason=reason, opt=opt, at_end=at_end, opt_sigma=sigmas)
        return r

    def entry(self, r: dict) -> dict:
        """A run as the result's ``starts`` and ``smallest_change`` list it."""
        return {"ipopt_status": r["ipopt_status"], "iterations": r["iterations"],
             "ipopt_objective": r["ipopt_objective"],
             "maximum": "at ay_max" if r["at_end"] else "interior", "time_s": r["time_s"],
             "objective": finite_or_none(r["forward"]["objective"]),
             "violation": finite_or_none(r["forward"]["violation"]),
             "accepted": not r["reason"], "reason": r["reason"] or None,
             "offsets_mm": {k: finite_or_none(v) for k, v in self.nlp.offsets(r["x"]).items()}}  # fmt: skip

    def candidate(self, source: str, r: dict) -> dict:
        """The design of run ``r`` as a candidate from ``source``."""
        return candidate(self.nlp, source, r["x"], r["forward"], r["x"], r["opt"], r["opt_sigma"])


def _start_pool(nlp: TargetNlp, n: int, seed: int):
    """The starting designs, their forward checks, whether the first is the base design, and the
    pool of candidates they begin."""
    z0 = start_designs(nlp, n, seed)
    fwd0 = nlp.forward(z0)
    base_inside = bool(np.all(z0[0] == 0.0))
    pool = [
        candidate(nlp, "the base design" if i == 0 and base_inside else f"start {i}", z, f)
        for i, (z, f) in enumerate(zip(z0, fwd0, strict=True))
    ]
    return z0, fwd0, base_inside, pool


def _run_starts(attempts: _Attempts, z0, fwd0, pool: list, base_done: bool) -> list:
    """IPOPT from every start; accepted solutions join ``pool``. Returns the records of the runs."""
    nlp, records = attempts.nlp, []
    for i, (z, f) in enumerate(zip(z0, fwd0, strict=True)):
        head = {"start": i, "start_offsets_mm": nlp.offsets(z),
                "start_objective": finite_or_none(f["objective"]),
                "start_violation": finite_or_none(f["violation"])}  # fmt: skip
        if base_done:
            # only ranges and constraints, and the base meets them: no change is smaller
            records.append({**head, "ipopt_status": "not run", "iterations": 0, "accepted": False,
                            "reason": "the base design already meets every target"})  # fmt: skip
            continue
        ay = f["values"]["ay_at_max_mps2"]
        at_end = nlp.uses_max and nlp.at_end(ay)
        r = attempts.run(nlp.start_vector(z, ay, at_end), at_end)
        tries = [r]
        ay_r = r["forward"]["values"]["ay_at_max_mps2"] if r["forward"]["converged"] else None
        if r["reason"] and nlp.uses_max and ay_r is not None and nlp.at_end(ay_r) != at_end:
            # the solution's maximum is of the other form: go on from there in that form
            tries.append(
                attempts.run(nlp.start_vector(r["x"][: len(nlp.names)], ay_r, not at_end), not at_end)
            )
        for r in tries:
            records.append({**head, **attempts.entry(r)})
            if not r["reason"]:
                pool.append(attempts.candidate(f"IPOPT from start {i}", r))
    return records


def _smallest_change(attempts: _Attempts, best: dict, pool: list, fwd0, base_inside: bool) -> list:
    """Many designs meet the targets: look for the smallest change of the hardpoints that meets
    them as well as ``best``, each value target's error held at most at its achieved size.
    Accepted solutions join ``pool``; returns the records of the runs."""
    nlp, smallest = attempts.nlp, []
    bands = np.abs(nlp.value_errors(best["forward"]["values"])) + HOLD_REL_TOL
    ay = best["forward"]["values"]["ay_at_max_mps2"]
    at_end = nlp.uses_max and nlp.at_end(ay)
    froms = [(best["source"], best["z"])]
    if base_inside and best is not pool[0]:
        froms.append(("the base design", np.zeros(len(nlp.names))))
    low = best["objective"]
    for source, z in froms:
        ay_from = ay if z is best["z"] else fwd0[0]["values"]["ay_at_max_mps2"]
        r = attempts.run(nlp.start_vector(z, ay_from, at_end), at_end, bands)
        cand = attempts.candidate(f"smallest change, from {source}", r)
        if not r["reason"]:
            if not feasible(cand) or cand["objective"] > tie_limit(low):
                r["reason"] = "meets the targets less well than the design it started from"
            elif cand["norm_mm"] >= best["norm_mm"]:
                r["reason"] = "no smaller change than the best design"
        smallest.append({"from": source, **attempts.entry(r), "norm_mm": cand["norm_mm"]})
        if not r["reason"]:
            pool.append(cand)
    return smallest


def _target_report(targets: Targets, achieved: dict) -> tuple[list, bool]:
    """Every target and constraint at the design: achieved, error, met; and whether all are."""
    report, all_met = [], True
    for kind, group in (("target", targets.targets), ("constraint", targets.constraints)):
        for t in group:
            got = achieved[t.name]
            entry = {"name": t.name, "kind": kind, "achieved": got}
            if t.is_value:
                entry.update(target=t.value, weight=t.weight)
                err = None if got is None else got - t.value
                entry.update(error=err, error_rel=None if err is None else err / t.scale)
                met = err is not None and abs(err) <= MET_REL_TOL * t.scale
            else:
                entry.update(min=t.low, max=t.high)
                err = None
                if got is not None:
                    below = (t.low - got) if t.low is not None else 0.0
                    above = (got - t.high) if t.high is not None else 0.0
                    err = max(0.0, below, above)
                entry.update(error=err)
                met = err is not None and err <= FEAS_TOL * t.scale
            entry["met"] = bool(met)
            all_met &= met
            report.append(entry)
    return report, all_met


def _agrees(best: dict, forward, achieved: dict):
    """Whether the optimiser's values are the forward model's (None for a starting design)."""
    if best["opt"] is None:
        return None
    return forward.converged and all(
        achieved[k] is not None and abs(v - achieved[k]) <= AGREE_REL_TOL * max(abs(achieved[k]), 1.0)
        for k, v in best["opt"].items()
    )


def _near(value: float, limit: float, scale: float) -> bool:
    return abs(value - limit) / scale <= ACTIVE_TOL * max(1.0, abs(limit) / scale)


def _active_set(nlp: TargetNlp, targets: Targets, z, achieved: dict, report: list) -> list:
    """The design-space bounds, ranges and scatter requirements that hold the design."""
    active = []
    for j, name in enumerate(nlp.names):
        lo, hi = targets.design_space[name]
        if nlp.lbz[j] == nlp.ubz[j]:
            continue  # a fixed offset holds nothing
        unit = "value_pct" if parse_rate_name(name) is not None else "value_mm"
        if abs(z[j] - nlp.lbz[j]) <= ACTIVE_TOL:
            active.append({"bound": name, "at": "min", unit: lo})
        elif abs(z[j] - nlp.ubz[j]) <= ACTIVE_TOL:
            active.append({"bound": name, "at": "max", unit: hi})
    for t in nlp.range_goals:
        got = achieved[t.name]
        for side, b in (("min", t.low), ("max", t.high)):
            if got is not None and b is not None and _near(got, b, t.scale):
                active.append({"constraint": t.name, "at": side})
    for t, e in zip(targets.targets + targets.constraints, report, strict=True):
        # a scatter requirement that holds the design: the band's end at its limit, sigma at its cap
        if "band" in e and e["band"] is not None:
            for side, b, end in (("min", t.low, e["band"][0]), ("max", t.high, e["band"][1])):
                if b is not None and _near(end, b, t.scale):
                    active.append({"constraint": t.name, "at": f"{side} (its band of {t.sigmas:g} sigma)"})
        if t.sigma_max is not None and e.get("sigma") is not None:
            if abs(e["sigma"] - t.sigma_max) <= ACTIVE_TOL * t.sigma_max:
                active.append({"constraint": t.name, "at": "sigma_max"})
    return active


def _status(forward, all_met: bool, best: dict, report: list, active: list, agree,
            rates: bool = False) -> tuple[str, str]:  # fmt: skip
    """The result's status and the message that explains it."""
    from_start = best["opt"] is None
    if not forward.converged:
        status, msg = "failed", f"the best design does not evaluate: {forward.error}"
    elif all_met:
        status, msg = "solved", "every target and constraint is met"
        if from_start and best["norm_mm"] == 0:
            msg += " by the base design, which is returned unchanged"
        elif from_start:
            msg += f" by the design of {best['source']} itself (no IPOPT solution did better)"
        elif best["source"].startswith("smallest change"):
            what = "hardpoints and bushing rates" if rates else "hardpoints"
            unit = ": mm and % of the rates together" if rates else " mm"
            msg += f", with the smallest change of the {what} found ({best['norm_mm']:.4g}{unit})"
    else:
        missed = [e["name"] for e in report if not e["met"]]
        status = "unreachable"
        msg = f"not reachable inside the design space: {', '.join(missed)} missed; "
        if from_start:
            msg += (
                f"no IPOPT solution improved on the starting designs: {best['source']} is returned "
                f"as the closest design found"
            )
        else:
            msg += (
                f"the closest design found (least squares) is returned, held by {len(active)} active "
                f"bounds or constraints"
            )
    if forward.converged and agree is False:
        msg += "; WARNING: the optimiser's values differ from the forward model's"
    return status, msg


def inverse(problem, targets: Targets, *, starts: int = 8, seed: int = 0, convention: str = "iso",
            max_iter: int = 200, tolerances=None, monte_carlo: int = DEFAULT_MONTE_CARLO,
            monte_carlo_seed: int | None = None) -> InverseResult:  # fmt: skip
    """Find hardpoint offsets inside the design space that meet the targets.

    Every IPOPT solution is checked against the forward model: its ay* must be the ay of the
    forward model's maximum and every value the forward model's (to ``AGREE_REL_TOL``); a
    solution that is not is rejected (its reason kept in ``starts``). The starting designs
    compete too, so the result is never worse than the best of them. When the targets are met,
    a second phase looks for the smallest change of the hardpoints that meets them as well.

    Robust design: with ``tolerances`` (a number of mm, a dict in the form of a tolerances
    file's table or :func:`suspopt.studies.tolerance.load_tolerances`) a target or constraint may carry
    a scatter requirement, ``sigmas = k`` (q +- k sigma inside its range) or ``sigma_max``, on
    the first-order sigma, which the NLP carries as a smooth function of the hardpoints. The
    result then reports every target's sigma at the design, first order and from a Monte Carlo
    check of ``monte_carlo`` normal samples (0: none) seeded by ``monte_carlo_seed`` (default
    ``seed``).

    Returns an :class:`InverseResult` whose ``status`` is ``"solved"`` (every target within
    0.1 % or inside its range, every constraint and first-order scatter requirement met),
    ``"unreachable"`` (the closest design found, with the bounds and constraints that hold it)
    or ``"failed"`` (no start produced a design the forward model can evaluate).
    """
    targets = for_suspension(targets, problem.suspension)
    t0 = time.perf_counter()
    from suspopt.studies.tolerance import as_tolerances, check_monte_carlo

    check_int("starts", starts, 1)
    check_int("seed", seed, 0)
    if targets.robust and tolerances is None:
        raise ProblemError(needs_tolerances(targets))
    check_monte_carlo("monte_carlo", monte_carlo)
    tol = None
    if tolerances is not None:
        tol = as_tolerances(tolerances, problem)
    nlp = TargetNlp(problem, targets, convention, max_iter, tolerances=tol)
    z0, fwd0, base_inside, pool = _start_pool(nlp, starts, seed)
    attempts = _Attempts(nlp)
    base_done = base_inside and not nlp.value_goals and feasible(pool[0])
    records = _run_starts(attempts, z0, fwd0, pool, base_done)
    best = best_candidate(pool)
    smallest = []
    errors = None if best is None else nlp.value_errors(best["forward"]["values"])
    goals_met = best is not None and feasible(best) and bool(np.all(np.abs(errors) <= MET_REL_TOL))
    if goals_met and best["norm_mm"] > 0:
        smallest = _smallest_change(attempts, best, pool, fwd0, base_inside)
        best = best_candidate(pool)
    if best is None:
        return InverseResult(
            status="failed", message="no start gave a design the model can evaluate", offsets_mm={},
            hardpoints_mm={}, achieved={}, optimiser={}, targets=[], active=[], starts=records,
            iterations=attempts.iterations, wall_time_s=round(time.perf_counter() - t0, 3), agree=False,
            smallest_change=smallest, problem=problem,
        )  # fmt: skip
    return _result(problem, targets, nlp, best, tol, convention, monte_carlo,
                   seed if monte_carlo_seed is None else monte_carlo_seed,
                   starts=records, iterations=attempts.iterations, smallest=smallest, t0=t0)  # fmt: skip


def _result(problem, targets: Targets, nlp: TargetNlp, best: dict, tol, convention: str, monte_carlo: int,
            mc_seed: int, *, starts: list, iterations: int, smallest: list, t0: float):  # fmt: skip
    """The :class:`InverseResult` of the chosen design, checked by the forward model (and the
    tolerance analysis). A design that changes bushing rates is checked on a problem of its own,
    its bushings scaled (:meth:`~suspopt.io.problem.Problem.with_offsets`), not on the graph's
    rate inputs."""
    offsets = nlp.offsets(best["z"])
    moves, changes = problem.split_offsets(offsets)
    config = problem.with_offsets(offsets)
    if changes:
        forward = evaluate(config, convention=convention)
    else:
        forward = evaluate(problem, offsets, convention=convention)
    achieved = {**forward.design_factors, **forward.performance}
    agree = _agrees(best, forward, achieved)
    report, all_met = _target_report(targets, achieved)
    all_met &= forward.converged
    scatter = {}
    if tol is not None and forward.converged:
        goals = list(targets.targets + targets.constraints)
        scatter, sigma = scatter_report(
            problem, offsets, tol, convention, monte_carlo, mc_seed, report, goals
        )
        all_met &= all(e["met"] for e in report)
        opt_sigma = best.get("opt_sigma") or {}
        for e in report:
            if e["name"] in opt_sigma:
                e["sigma_optimiser"] = opt_sigma[e["name"]]
        if agree is not None and opt_sigma:
            agree = agree and all(nlp.sigma_agrees(k, v, sigma[k], achieved[k]) for k, v in opt_sigma.items())
    active = _active_set(nlp, targets, best["z"], achieved, report)
    rates = any(parse_rate_name(k) is not None for k in nlp.names)
    status, message = _status(forward, all_met, best, report, active, agree, rates)
    return InverseResult(
        status=status, message=message, offsets_mm=moves, hardpoints_mm=dict(config.hardpoints_mm),
        achieved=achieved, optimiser={} if best["opt"] is None else dict(best["opt"]), targets=report,
        active=active, starts=starts, iterations=iterations, wall_time_s=round(time.perf_counter() - t0, 3),
        agree=None if agree is None else bool(agree), chosen=best["source"], smallest_change=smallest,
        problem=config, scatter=scatter, rates=_rates(config, changes),
    )  # fmt: skip


def _rates(config, changes: dict) -> dict:
    """Each changed bushing rate: its change [%] and the rate it gives [N/mm] (of ``config``, the
    problem with its bushings scaled)."""
    by_joint = {b.joint: b for b in config.bushings}
    out = {}
    for name, change in changes.items():
        joint, rate = parse_rate_name(name)
        out[name] = {"change_pct": change, "N_per_mm": getattr(by_joint[joint], f"{rate}_N_per_mm")}
    return out


def write_outputs(result: InverseResult, base_problem, out_dir) -> list:
    """inverse.json, the optimised problem.toml and the before/after rack-force plot."""
    from suspopt.figures.curves import rack_force_curves
    from suspopt.io.files import write_text_atomic
    from suspopt.io.problem import problem_to_toml

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(json.dumps(result.to_dict(), indent=2, allow_nan=False), out / "inverse.json")
    paths = [out / "inverse.json"]
    if result.problem is not None and (result.offsets_mm or result.rates):
        note = f"Optimised by suspopt inverse from {base_problem.source}\nstatus: {result.status}"
        write_text_atomic(problem_to_toml(result.problem, note), out / "problem.toml")
        paths.append(out / "problem.toml")
        before, after = dense_curve(base_problem), dense_curve(result.problem)
        paths += rack_force_curves(
            [before, after], out, labels=["before", f"after ({result.status})"],
            title="Inverse design: rack force before and after", prefix="inverse",
        )  # fmt: skip
    return paths
