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
  coordinate p_k is a smooth expression of the variables (see :func:`_variance_function`), and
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
(:func:`suspopt.tolerance.linearise`, which differentiates the nested rootfinder of the maximum,
not the NLP's formulas), and an optimiser's sigma must agree with it. With tolerances, the
result reports the sigma of every target and constraint at the design, first order and from a
Monte Carlo check of normal samples through the sweep engine.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from suspopt.core import maths as m
from suspopt.core.geometry import DESIGN_FACTORS
from suspopt.corners.hardpoints import flat_m, offset_index
from suspopt.errors import ProblemError, check_int
from suspopt.model.engine import engine_for
from suspopt.model.evaluate import dense_curve, evaluate, finite_or_none
from suspopt.model.performance import PERFORMANCE, forward_values, max_condition_values, rate_expressions
from suspopt.studies.optimise.targets import (  # noqa: F401  (load_targets, targets_from_dict: also read from here)
    DEFAULT_RANGE_MM,
    QUANTITIES,
    Target,
    Targets,
    for_suspension,
    load_targets,
    targets_from_dict,
)

MAX_QUANTITIES = ("max_rack_force_N", "slip_at_max_deg", "ay_at_max_mps2")
MET_REL_TOL = 1e-3  # a value target is met within 0.1 % of its value
AGREE_REL_TOL = 1e-6  # optimiser and forward model must agree this well
FEAS_TOL = 1e-6  # scaled constraint violation accepted as feasible
RANGE_MARGIN = 1e-8  # scaled: ranges are imposed this much inside the user's limits
TIE_ABS = 1e-15  # objectives (sums of squared relative errors) closer than this are equal
HOLD_REL_TOL = 1e-9  # scaled: the smallest-change phase may let a value target's error grow this much
# a robust goal's sigma in the NLP is sqrt(variance + (SIGMA_FLOOR_REL scale)²): smooth where the
# variance vanishes, and 1e-10 of the quantity's size is far below any tolerance that matters
SIGMA_FLOOR_REL = 1e-10
SIGMA_NIL_REL = 1e-9  # sigmas this small a part of the quantity (or its scale) count as equal
DEFAULT_MONTE_CARLO = 200  # samples of the Monte Carlo check at the solution


# ----------------------------------------------------------------------------------------------
# the NLP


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
    scatter: dict = field(default_factory=dict)  # with tolerances: see _scatter_report

    def to_dict(self) -> dict:
        return {
            "status": self.status,
            "message": self.message,
            "chosen": self.chosen,
            "offsets_mm": self.offsets_mm,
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


class _Nlp:
    """The NLP of one problem and targets, solved from many starts, and its forward check.

    Two forms of the maximum share one solver through their bounds: an interior maximum
    (dF/day = 0 at ay*, ay* free) and a maximum at the end of the grid (ay* = ay_max, dF/day >= 0
    there), the forward model's maximum when the curve still rises at ay_max.
    """

    def __init__(self, problem, targets: Targets, convention: str, max_iter: int, extra=(), tolerances=None):
        # extra: quantities the graph must hold though no target names them (a Pareto front's
        # objectives); tolerances: the hardpoint scatter of the goals with a scatter requirement
        targets = for_suspension(targets, problem.suspension)
        self.problem = problem
        self.engine = engine = engine_for(problem)
        self.convention = convention
        self.names = list(targets.design_space)
        lo = np.array([targets.design_space[k][0] for k in self.names])
        hi = np.array([targets.design_space[k][1] for k in self.names])
        self.scale = np.maximum(np.maximum(np.abs(lo), np.abs(hi)), 1.0)
        self.lbz, self.ubz = lo / self.scale, hi / self.scale
        select = np.zeros((engine.graph.n_hp, len(self.names)))
        for j, name in enumerate(self.names):
            select[offset_index(name), j] = self.scale[j] * 1e-3
        self.hp0 = flat_m(problem.hardpoints_mm)
        self.select = select  # scaled offsets -> hardpoint coordinates [m]
        all_goals = targets.targets + targets.constraints
        self.value_goals = [t for t in all_goals if t.is_value]
        self.range_goals = [t for t in all_goals if not t.is_value]
        self.robust = [t for t in all_goals if t.is_robust]
        if self.robust and tolerances is None:
            raise ProblemError(_needs_tolerances(targets))
        self.tol = None
        if self.robust:
            from suspopt.studies.tolerance import as_tolerances

            self.tol = as_tolerances(tolerances, problem.suspension)
        asked = {t.name for t in all_goals} | set(extra)
        self.uses_max = bool(asked & set(MAX_QUANTITIES))
        self.ay_max = ay_max = problem.load_case.ay_max_mps2
        grid = problem.ay_grid_mps2

        z = m.msym("z", len(self.names))
        hp = self.hp0 + m.DM(select) @ z
        q = {}
        factors = engine.factor_functions[convention](hp)
        for i, name in enumerate(DESIGN_FACTORS):
            q[name] = factors[i]
        variables, lbx, ubx = [z], list(self.lbz), list(self.ubz)
        g, lbg, ubg = [], [], []
        if self.uses_max:
            a = m.msym("a")
            self.a_bounds = (grid[1] / ay_max, 1.0)
            out = max_condition_values(engine, hp, a * ay_max)
            q["max_rack_force_N"], q["slip_at_max_deg"] = out["rack_force_N"], out["slip_deg"]
            q["ay_at_max_mps2"] = a * ay_max
            # stationarity dF/da = ay_max dF/day, scaled to kN per unit of a; always g[0]
            g.append(out["slope_N_per_mps2"] * ay_max / 1e3)
            lbg.append(0.0), ubg.append(0.0)
            variables.append(a)
            lbx.append(self.a_bounds[0]), ubx.append(self.a_bounds[1])
        if asked & {p for p in PERFORMANCE if "rate" in p}:
            q.update(rate_expressions(engine, hp))
        residuals = [(q[t.name] - t.value) / t.scale for t in self.value_goals]
        objective = sum((t.weight * r**2 for t, r in zip(self.value_goals, residuals, strict=True)), 0)
        for t in self.range_goals:
            if t.sigmas is not None or not t.has_range:
                continue  # a band of sigmas replaces its range (below)
            # ranges pulled in by a margin above IPOPT's tolerance, so the user's own limits
            # are never crossed by the tolerance
            g.append(q[t.name] / t.scale)
            lbg.append(-np.inf if t.low is None else t.low / t.scale + RANGE_MARGIN)
            ubg.append(np.inf if t.high is None else t.high / t.scale - RANGE_MARGIN)
        x = m.vertcat(*variables)
        self.gate = None
        if self.robust:
            # first-order sigma of every robust goal as a function of (z, a); the parameter
            # `interior` is 1 in the interior form of the maximum and 0 at ay_max
            self.gate = m.msym("interior")
            names = list(dict.fromkeys(t.name for t in self.robust))
            variance = _variance_function(engine, convention, names, self.tol.vector_m(), ay_max)
            var = variance(hp, variables[1] if self.uses_max else 0.0, self.gate)
            sigma = {
                k: m.sqrt(var[i] + (SIGMA_FLOOR_REL * self._scale_of(k)) ** 2) for i, k in enumerate(names)
            }
            for t in self.robust:
                if t.sigmas is not None:
                    # q - k sigma >= low and q + k sigma <= high, scaled as the range
                    lo, hi = q[t.name] - t.sigmas * sigma[t.name], q[t.name] + t.sigmas * sigma[t.name]
                    if t.low is not None:
                        g.append(lo / t.scale)
                        lbg.append(t.low / t.scale + RANGE_MARGIN), ubg.append(np.inf)
                    if t.high is not None:
                        g.append(hi / t.scale)
                        lbg.append(-np.inf), ubg.append(t.high / t.scale - RANGE_MARGIN)
                if t.sigma_max is not None:
                    g.append(var[names.index(t.name)] / t.sigma_max**2)
                    lbg.append(-np.inf), ubg.append(1.0 - RANGE_MARGIN)
            self.sigma_names = names
            self.sigma_fn = m.Function("sigmas", [x, self.gate], [m.vertcat(*[sigma[k] for k in names])])
        self.x, self.q, self.g = x, q, g  # symbols, for NLPs built on the same graph
        self.quantity_fn = m.Function("quantities", [x], [m.vertcat(*[q[k] for k in q])])
        self.quantity_names = list(q)
        self.lbx, self.ubx = np.array(lbx), np.array(ubx)
        self.lbg, self.ubg = np.array(lbg), np.array(ubg)
        self.opts = {
            "ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False,
            "ipopt.hessian_approximation": "limited-memory", "ipopt.max_iter": max_iter,
            "ipopt.tol": 1e-10, "ipopt.constr_viol_tol": 1e-10, "error_on_fail": False,
            "ipopt.bound_relax_factor": 0.0,  # the design space is a hard limit
        }  # fmt: skip
        nlp = {"x": x, "f": objective}
        if g:
            nlp["g"] = m.vertcat(*g)
        if self.gate is not None:
            nlp["p"] = self.gate
        self._nlp = nlp
        # the smallest-change phase: squared offsets [per (10 mm)²], with the ranges as above and
        # every value target's scaled error held inside a band (built when first needed)
        size = m.DM(self.scale / DEFAULT_RANGE_MM)
        self._smallest_nlp = {"x": x, "f": m.dot(size * z, size * z), "g": m.vertcat(*g, *residuals)}
        if self.gate is not None:
            self._smallest_nlp["p"] = self.gate
        self._smallest = None

    def _scale_of(self, name: str) -> float:
        """The relative scale of a quantity: that of its first goal."""
        return next(t.scale for t in self.robust if t.name == name)

    def optimiser_sigmas(self, x, at_end: bool) -> dict:
        """The NLP's first-order sigma of every robust goal at x (empty without robust goals)."""
        if self.gate is None:
            return {}
        values = m.to_numpy(self.sigma_fn(x, 0.0 if at_end else 1.0)).ravel()
        return {k: float(v) for k, v in zip(self.sigma_names, values, strict=True)}

    def bounds(self, at_end: bool):
        """Variable and constraint bounds of the interior or the end-of-grid form of the maximum."""
        lbx, ubx, lbg, ubg = self.lbx.copy(), self.ubx.copy(), self.lbg.copy(), self.ubg.copy()
        if self.uses_max and at_end:
            lbx[-1] = ubx[-1] = 1.0
            ubg[0] = np.inf
        return lbx, ubx, lbg, ubg

    def start_vector(self, z, ay, at_end: bool) -> np.ndarray:
        if not self.uses_max:
            return np.asarray(z, dtype=float)
        a = 1.0 if at_end else (0.8 if ay is None else float(np.clip(ay / self.ay_max, *self.a_bounds)))
        return np.append(z, a)

    def at_end(self, ay) -> bool:
        """Whether a forward maximum at ``ay`` is the end of the grid (the curve rises to ay_max)."""
        return ay is not None and abs(ay - self.ay_max) <= 1e-12 * self.ay_max

    def offsets(self, z) -> dict:
        return {k: float(v) for k, v in zip(self.names, z[: len(self.names)] * self.scale, strict=True)}

    @cached_property
    def solver(self):
        """IPOPT on the NLP, built when first asked for (a Pareto front builds its own)."""
        return m.nlpsol("inverse", self._nlp, self.opts)

    def norm_mm(self, z) -> float:
        return float(np.linalg.norm(np.asarray(z)[: len(self.names)] * self.scale))

    def solve(self, x0, at_end: bool = False, bands=None) -> dict:
        """One IPOPT run; with ``bands`` the smallest-change phase (|value-target error| <= band)."""
        t = time.perf_counter()
        lbx, ubx, lbg, ubg = self.bounds(at_end)
        solver = self.solver
        if bands is not None:
            if self._smallest is None:
                self._smallest = m.nlpsol("inverse_smallest", self._smallest_nlp, self.opts)
            solver = self._smallest
            lbg, ubg = np.concatenate([lbg, -bands]), np.concatenate([ubg, bands])
        args = {"x0": x0, "lbx": lbx, "ubx": ubx, "lbg": lbg, "ubg": ubg}
        if self.gate is not None:
            args["p"] = 0.0 if at_end else 1.0
        sol = solver(**args)
        stats = solver.stats()
        x = m.to_numpy(sol["x"]).ravel()
        f = m.to_float(sol["f"])
        return {
            "x": x,
            "ipopt_objective": f if math.isfinite(f) else None,
            "ipopt_status": stats.get("return_status", "unknown"),
            "iterations": int(stats.get("iter_count", 0)),
            "time_s": round(time.perf_counter() - t, 3),
        }

    def score(self, values: dict, sigma: dict | None = None) -> tuple[float, float]:
        """Objective and largest scaled violation of the ranges and constraints, from values.

        ``sigma``: the first-order sigma of the robust goals (the forward check's); a band of
        sigmas violates as its range does, a sigma cap by sigma² / sigma_max² - 1.
        """
        objective, violation = 0.0, 0.0
        for t in self.value_goals:
            v = values[t.name]
            if v is None:
                return math.inf, math.inf
            objective += t.weight * ((v - t.value) / t.scale) ** 2
        for t in self.range_goals:
            v = values[t.name]
            if v is None:
                return math.inf, math.inf
            below = 0.0 if t.low is None else (t.low - v) / t.scale
            above = 0.0 if t.high is None else (v - t.high) / t.scale
            violation = max(violation, below, above)
        for t in self.robust:
            v, s = values[t.name], (sigma or {}).get(t.name)
            if v is None or s is None or not math.isfinite(s):
                return math.inf, math.inf
            if t.sigmas is not None:
                below = 0.0 if t.low is None else (t.low - (v - t.sigmas * s)) / t.scale
                above = 0.0 if t.high is None else (v + t.sigmas * s - t.high) / t.scale
                violation = max(violation, below, above)
            if t.sigma_max is not None:
                violation = max(violation, s**2 / t.sigma_max**2 - 1.0)
        return objective, violation

    def value_errors(self, values: dict) -> np.ndarray:
        """Scaled errors (q - target) / scale of the value targets (the forward model's values)."""
        return np.array([(values[t.name] - t.value) / t.scale for t in self.value_goals])

    def forward(self, zs) -> list:
        """The forward model's values, objective and violation at the designs in the rows of zs."""
        zs = np.atleast_2d(np.asarray(zs, dtype=float)[..., : len(self.names)])
        hp = self.hp0[None, :] + zs @ self.select.T
        rows, batch = forward_values(self.engine, hp, self.convention)
        out = []
        for i in range(len(zs)):
            values = {k: finite_or_none(v) for k, v in zip(QUANTITIES, rows[i], strict=True)}
            ok = bool(batch.converged[i])
            sigma = self.forward_sigmas(hp[i], rows[i]) if ok and self.robust else None
            objective, violation = self.score(values, sigma) if ok else (math.inf, math.inf)
            out.append({"values": values, "converged": ok, "error": batch.errors[i],
                        "objective": objective, "violation": violation, "sigma": sigma})  # fmt: skip
        return out

    def forward_sigmas(self, hp, values) -> dict:
        """First-order sigma of the robust goals at the design hp [m] by the tolerance analysis.

        :func:`suspopt.tolerance.linearise_at` differentiates the forward chain (the nested
        rootfinder of the maximum) rather than the NLP's formulas, so it is also the check of
        the optimiser's sigma; ``values`` is the design's forward row, already computed. None
        where the linearised chain does not reproduce the forward model.
        """
        from suspopt.studies.tolerance import first_order, linearise_at

        lin = linearise_at(self.engine, hp, values, self.convention)
        fo = first_order(lin, self.tol)
        return {t.name: (fo[t.name]["sigma"] if lin.agree else None) for t in self.robust}

    def check(self, x, fwd: dict, at_end: bool = False, sigmas: dict | None = None) -> tuple[str, dict]:
        """Why the optimiser's values at x are not the forward model's (empty when they agree).

        With robust goals the optimiser's first-order sigmas (``sigmas``, if the caller has them
        already: :meth:`optimiser_sigmas` at x) must be the tolerance analysis' too.
        """
        opt = dict(zip(self.quantity_names, m.to_numpy(self.quantity_fn(x)).ravel(), strict=True))
        opt = {k: float(v) for k, v in opt.items()}
        if not np.all(np.isfinite(x)):
            return "IPOPT returned a non-finite point", opt
        if not fwd["converged"]:
            return f"the forward model fails at this design: {fwd['error']}", opt
        f = fwd["values"]
        bad = [
            k for k, v in opt.items()
            if f[k] is None or not math.isfinite(v) or abs(v - f[k]) > AGREE_REL_TOL * max(abs(f[k]), 1.0)
        ]  # fmt: skip
        if not bad:
            return self._check_sigmas(x, fwd, at_end, sigmas), opt
        if set(bad) & set(MAX_QUANTITIES):
            return (
                f"the optimiser's stationary point ({opt['max_rack_force_N']:.6g} N at ay = "
                f"{opt['ay_at_max_mps2']:.6g} m/s²) is not the maximum of the curve: the forward "
                f"model's maximum is {f['max_rack_force_N']:.6g} N at "
                f"{f['ay_at_max_mps2']:.6g} m/s²"
            ), opt
        k = bad[0]
        return f"the optimiser's {k} = {opt[k]:.6g} differs from the forward model's {f[k]:.6g}", opt

    def sigma_agrees(self, name: str, sigma_opt: float, sigma_ref: float, value) -> bool:
        """The optimiser's sigma is the tolerance analysis' to AGREE_REL_TOL, or both are nil.

        Nil: the NLP's floor (SIGMA_FLOOR_REL of the scale) and the round-off the tolerance
        analysis sets to 0 (a 1e-10 part of the value) are below SIGMA_NIL_REL of either.
        """
        nil = SIGMA_NIL_REL * max(self._scale_of(name), abs(value) if value is not None else 0.0, 1.0)
        return math.isfinite(sigma_opt) and abs(sigma_opt - sigma_ref) <= AGREE_REL_TOL * sigma_ref + nil

    def _check_sigmas(self, x, fwd: dict, at_end: bool, opt: dict | None) -> str:
        if not self.robust:
            return ""
        opt = self.optimiser_sigmas(x, at_end) if opt is None else opt
        ref = fwd.get("sigma")
        if ref is None or any(ref.get(k) is None for k in opt):
            return "the tolerance analysis fails at this design"
        for k, v in opt.items():
            if not self.sigma_agrees(k, v, ref[k], fwd["values"][k]):
                return (
                    f"the optimiser's first-order sigma of {k} = {v:.6g} differs from the tolerance "
                    f"analysis' {ref[k]:.6g}"
                )
        return ""


def _needs_tolerances(targets: Targets) -> str:
    for kind, group in (("targets", targets.targets), ("constraints", targets.constraints)):
        for t in group:
            if t.is_robust:
                key = "sigmas" if t.sigmas is not None else "sigma_max"
                return (
                    f"{targets.source}: {kind}.{t.name}.{key} is a scatter requirement, which needs "
                    f"hardpoint tolerances: give --tolerances T.toml (the format of "
                    f"problems/tolerances_example.toml)"
                )
    return ""


def _variance_function(engine, convention: str, names: list, sigma_m: np.ndarray, ay_max: float):
    """(hp [m], a = ay / ay_max, interior) -> first-order variance of each named quantity.

    variance = sum_k (dq/dp_k sigma_k)², the gradient taken at the NLP's point (hp, a):

    - the maximum rack force F* = F(p, ay*): dF*/dp = dF/dp, by the envelope theorem in the
      interior form (dF/day = 0 there) and because ay* = ay_max is fixed at the end of the grid;
    - its ay: day*/dp = -g_p / g_ay with g = dF/day (the implicit function theorem on g = 0),
      0 at the end of the grid (``interior`` = 0);
    - the slip at the maximum: alpha_p + alpha_ay day*/dp;
    - design factors and rates: their plain gradients.

    The gradients go through every rootfinder by AD; the NLP's own derivatives of these are
    second (third for ay* and the slip) derivatives of the chain, which CasADi's AD gives.
    """
    n = engine.graph.n_hp
    hp, a, interior = m.msym("hp", n), m.msym("a"), m.msym("interior")
    grads = {}
    if set(names) & set(DESIGN_FACTORS):
        factors = engine.factor_functions[convention](hp)
        grads.update({k: m.jacobian(factors[i], hp) for i, k in enumerate(DESIGN_FACTORS) if k in names})
    if set(names) & set(MAX_QUANTITIES):
        out = max_condition_values(engine, hp, a * ay_max)
        grads["max_rack_force_N"] = m.jacobian(out["rack_force_N"], hp)
        if set(names) & {"ay_at_max_mps2", "slip_at_max_deg"}:
            slope = out["slope_N_per_mps2"]
            g_ay = m.jacobian(slope, a) / ay_max
            ay_p = m.if_else(interior, -m.jacobian(slope, hp) / g_ay, m.DM.zeros(1, n))
            grads["ay_at_max_mps2"] = ay_p
            alpha = out["slip_deg"]
            grads["slip_at_max_deg"] = m.jacobian(alpha, hp) + m.jacobian(alpha, a) / ay_max * ay_p
    if set(names) & {p for p in PERFORMANCE if "rate" in p}:
        rates = rate_expressions(engine, hp)
        grads.update({k: m.jacobian(v, hp) for k, v in rates.items() if k in names})
    s = m.DM(np.asarray(sigma_m, dtype=float))
    terms = [grads[k].T * s for k in names]
    return m.Function("variances", [hp, a, interior], [m.vertcat(*[m.dot(t, t) for t in terms])])


def _starts(nlp: _Nlp, n: int, seed: int) -> np.ndarray:
    from scipy.stats import qmc

    k = len(nlp.names)
    unit = qmc.LatinHypercube(d=k, seed=np.random.default_rng(seed)).random(max(n, 1))
    z = nlp.lbz + unit * (nlp.ubz - nlp.lbz)
    if np.all(nlp.lbz <= 0) and np.all(nlp.ubz >= 0):
        z[0] = 0.0  # the base design, when it is inside the design space
    return z[:n]


def _feasible(c) -> bool:
    return c["violation"] <= FEAS_TOL and math.isfinite(c["objective"])


def _tie(low: float) -> float:
    """Objectives this close to the lowest count as equal (targets met equally well).

    The absolute part is a relative error of about 3e-8 in a target: a tie never trades the
    fourth decimal of a 1900 N target for a smaller change.
    """
    return low + TIE_ABS + 1e-10 * low


def _best(candidates: list):
    """The feasible candidate of lowest objective, the smallest change among ties; else the least
    violation; None when nothing evaluates."""
    feasible = [c for c in candidates if _feasible(c)]
    if feasible:
        low = min(c["objective"] for c in feasible)
        return min((c for c in feasible if c["objective"] <= _tie(low)), key=lambda c: c["norm_mm"])
    finite = [c for c in candidates if math.isfinite(c["violation"])]
    return min(finite, key=lambda c: (c["violation"], c["objective"])) if finite else None


def _candidate(nlp: _Nlp, source: str, z, fwd: dict, x=None, opt=None, opt_sigma=None) -> dict:
    return {"source": source, "z": np.asarray(z, dtype=float)[: len(nlp.names)], "x": x, "opt": opt,
            "forward": fwd, "objective": fwd["objective"], "violation": fwd["violation"],
            "norm_mm": nlp.norm_mm(z), "opt_sigma": opt_sigma or {}}  # fmt: skip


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
    file's table or :func:`suspopt.tolerance.load_tolerances`) a target or constraint may carry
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
        raise ProblemError(_needs_tolerances(targets))
    check_monte_carlo("monte_carlo", monte_carlo)
    tol = None
    if tolerances is not None:
        tol = as_tolerances(tolerances, problem.suspension)
    nlp = _Nlp(problem, targets, convention, max_iter, tolerances=tol)
    z0 = _starts(nlp, starts, seed)
    fwd0 = nlp.forward(z0)
    base_inside = bool(np.all(z0[0] == 0.0))
    pool = [
        _candidate(nlp, "the base design" if i == 0 and base_inside else f"start {i}", z, f)
        for i, (z, f) in enumerate(zip(z0, fwd0, strict=True))
    ]
    records, iterations = [], 0

    def run(x0, at_end, bands=None):
        nonlocal iterations
        r = nlp.solve(x0, at_end, bands)
        iterations += r["iterations"]
        fwd = nlp.forward(r["x"])[0]
        sigmas = nlp.optimiser_sigmas(r["x"], at_end)  # the sigma Function holds second derivatives
        reason, opt = nlp.check(r["x"], fwd, at_end, sigmas)
        r.update(forward=fwd, reason=reason, opt=opt, at_end=at_end, opt_sigma=sigmas)
        return r

    def entry(r):
        return {"ipopt_status": r["ipopt_status"], "iterations": r["iterations"],
             "ipopt_objective": r["ipopt_objective"],
             "maximum": "at ay_max" if r["at_end"] else "interior", "time_s": r["time_s"],
             "objective": finite_or_none(r["forward"]["objective"]),
             "violation": finite_or_none(r["forward"]["violation"]),
             "accepted": not r["reason"], "reason": r["reason"] or None,
             "offsets_mm": {k: finite_or_none(v) for k, v in nlp.offsets(r["x"]).items()}}  # fmt: skip

    base_done = base_inside and not nlp.value_goals and _feasible(pool[0])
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
        r = run(nlp.start_vector(z, ay, at_end), at_end)
        tries = [r]
        ay_r = r["forward"]["values"]["ay_at_max_mps2"] if r["forward"]["converged"] else None
        if r["reason"] and nlp.uses_max and ay_r is not None and nlp.at_end(ay_r) != at_end:
            # the solution's maximum is of the other form: go on from there in that form
            tries.append(run(nlp.start_vector(r["x"][: len(nlp.names)], ay_r, not at_end), not at_end))
        for r in tries:
            records.append({**head, **entry(r)})
            if not r["reason"]:
                pool.append(
                    _candidate(
                        nlp, f"IPOPT from start {i}", r["x"], r["forward"], r["x"], r["opt"], r["opt_sigma"]
                    )
                )
    best = _best(pool)
    smallest = []
    errors = None if best is None else nlp.value_errors(best["forward"]["values"])
    goals_met = best is not None and _feasible(best) and bool(np.all(np.abs(errors) <= MET_REL_TOL))
    if goals_met and best["norm_mm"] > 0:
        # many designs meet the targets: the smallest change of the hardpoints that meets them
        # as well as the best, each value target's error held at most at its achieved size
        bands = np.abs(errors) + HOLD_REL_TOL
        ay = best["forward"]["values"]["ay_at_max_mps2"]
        at_end = nlp.uses_max and nlp.at_end(ay)
        froms = [(best["source"], best["z"])]
        if base_inside and best is not pool[0]:
            froms.append(("the base design", np.zeros(len(nlp.names))))
        low = best["objective"]
        for source, z in froms:
            ay_from = ay if z is best["z"] else fwd0[0]["values"]["ay_at_max_mps2"]
            r = run(nlp.start_vector(z, ay_from, at_end), at_end, bands)
            cand = _candidate(
                nlp, f"smallest change, from {source}", r["x"], r["forward"], r["x"], r["opt"], r["opt_sigma"]
            )
            if not r["reason"]:
                if not _feasible(cand) or cand["objective"] > _tie(low):
                    r["reason"] = "meets the targets less well than the design it started from"
                elif cand["norm_mm"] >= best["norm_mm"]:
                    r["reason"] = "no smaller change than the best design"
            smallest.append({"from": source, **entry(r), "norm_mm": cand["norm_mm"]})
            if not r["reason"]:
                pool.append(cand)
        best = _best(pool)
    if best is None:
        return InverseResult(
            "failed", "no start gave a design the model can evaluate", {}, {}, {}, {}, [], [],
            records, iterations, round(time.perf_counter() - t0, 3), False,
            smallest_change=smallest, problem=problem,
        )  # fmt: skip
    z = best["z"]
    offsets = nlp.offsets(z)
    forward = evaluate(problem, offsets, convention=convention)
    achieved = {**forward.design_factors, **forward.performance}
    agree = None
    if best["opt"] is not None:
        agree = forward.converged and all(
            achieved[k] is not None and abs(v - achieved[k]) <= AGREE_REL_TOL * max(abs(achieved[k]), 1.0)
            for k, v in best["opt"].items()
        )
    report, all_met = [], forward.converged
    for kind, group in (("target", targets.targets), ("constraint", targets.constraints)):
        for t in group:
            got = achieved[t.name]
            entry_ = {"name": t.name, "kind": kind, "achieved": got}
            if t.is_value:
                entry_.update(target=t.value, weight=t.weight)
                err = None if got is None else got - t.value
                entry_.update(error=err, error_rel=None if err is None else err / t.scale)
                met = err is not None and abs(err) <= MET_REL_TOL * t.scale
            else:
                entry_.update(min=t.low, max=t.high)
                err = None
                if got is not None:
                    below = (t.low - got) if t.low is not None else 0.0
                    above = (got - t.high) if t.high is not None else 0.0
                    err = max(0.0, below, above)
                entry_.update(error=err)
                met = err is not None and err <= FEAS_TOL * t.scale
            entry_["met"] = bool(met)
            all_met &= met
            report.append(entry_)
    scatter, goals = {}, list(targets.targets + targets.constraints)
    mc_seed = seed if monte_carlo_seed is None else monte_carlo_seed
    if tol is not None and forward.converged:
        scatter, sigma = _scatter_report(
            problem, offsets, tol, convention, monte_carlo, mc_seed, report, goals
        )
        all_met &= all(e["met"] for e in report)
        opt_sigma = best.get("opt_sigma") or {}
        for e in report:
            if e["name"] in opt_sigma:
                e["sigma_optimiser"] = opt_sigma[e["name"]]
        if agree is not None and opt_sigma:
            agree = agree and all(nlp.sigma_agrees(k, v, sigma[k], achieved[k]) for k, v in opt_sigma.items())
    active = []
    for j, name in enumerate(nlp.names):
        lo, hi = targets.design_space[name]
        if nlp.lbz[j] == nlp.ubz[j]:
            continue  # a fixed offset holds nothing
        if abs(z[j] - nlp.lbz[j]) <= 1e-6:
            active.append({"bound": name, "at": "min", "value_mm": lo})
        elif abs(z[j] - nlp.ubz[j]) <= 1e-6:
            active.append({"bound": name, "at": "max", "value_mm": hi})
    for t in nlp.range_goals:
        got = achieved[t.name]
        for side, b in (("min", t.low), ("max", t.high)):
            near = got is not None and b is not None
            if near and abs(got - b) / t.scale <= 1e-6 * max(1.0, abs(b) / t.scale):
                active.append({"constraint": t.name, "at": side})
    for t, e in zip(goals, report, strict=True):
        # a scatter requirement that holds the design: the band's end at its limit, sigma at its cap
        if "band" in e and e["band"] is not None:
            for side, b, end in (("min", t.low, e["band"][0]), ("max", t.high, e["band"][1])):
                if b is not None and abs(end - b) / t.scale <= 1e-6 * max(1.0, abs(b) / t.scale):
                    active.append({"constraint": t.name, "at": f"{side} (its band of {t.sigmas:g} sigma)"})
        if t.sigma_max is not None and e.get("sigma") is not None:
            if abs(e["sigma"] - t.sigma_max) <= 1e-6 * t.sigma_max:
                active.append({"constraint": t.name, "at": "sigma_max"})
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
            msg += f", with the smallest change of the hardpoints found ({best['norm_mm']:.4g} mm)"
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
    config = problem.with_offsets(offsets)
    return InverseResult(
        status, msg, offsets, dict(config.hardpoints_mm), achieved,
        {} if from_start else dict(best["opt"]), report, active, records, iterations,
        round(time.perf_counter() - t0, 3), None if agree is None else bool(agree),
        chosen=best["source"], smallest_change=smallest, problem=config, scatter=scatter,
    )  # fmt: skip


def _scatter_report(problem, offsets, tol, convention, n, seed, report, goals) -> tuple[dict, dict]:
    """Add every goal's sigma at the design (first order and Monte Carlo) to its report entry.

    A band of ``sigmas`` is inside its range (to FEAS_TOL scaled) when q +- k sigma_1st is; a
    sigma cap holds when sigma_1st² <= sigma_max² (1 + FEAS_TOL). Both decide ``met`` with the
    range; the Monte Carlo columns (mean +- k sigma of ``n`` normal samples, and for every range
    the share of the samples inside it, a failed sample outside) are the check and decide
    nothing. Returns the summary and the
    first-order sigma of every quantity.
    """
    from suspopt.studies.tolerance import (
        evaluate_offsets,
        first_order,
        linearise,
        monte_carlo_stats,
        normal_samples,
    )

    lin = linearise(problem, offsets, convention)
    fo = first_order(lin, tol)
    rows, stats = None, {}
    if n:
        rows = evaluate_offsets(problem.with_offsets(offsets), normal_samples(tol, n, seed), convention)
        stats = monte_carlo_stats(rows)
        good = rows[rows["converged"].to_numpy(bool)]
    for t, e in zip(goals, report, strict=True):
        sigma = fo[t.name]["sigma"]
        mc = stats.get(t.name, {})
        mean, s_mc = mc.get("mean"), mc.get("sigma")
        e.update(sigma=sigma, mean_monte_carlo=mean, sigma_monte_carlo=s_mc)
        got = e["achieved"]
        if t.sigma_max is not None:
            ok = sigma**2 <= t.sigma_max**2 * (1 + FEAS_TOL)
            e.update(sigma_max=t.sigma_max, sigma_met=bool(ok),
                     sigma_met_monte_carlo=None if s_mc is None else bool(s_mc <= t.sigma_max))  # fmt: skip
            e["met"] = bool(e["met"] and ok)
        if t.sigmas is not None:
            band = None if got is None else [got - t.sigmas * sigma, got + t.sigmas * sigma]
            band_mc = None if s_mc is None else [mean - t.sigmas * s_mc, mean + t.sigmas * s_mc]
            e.update(sigmas=t.sigmas, band=band, band_inside=_inside(t, band, FEAS_TOL),
                     band_monte_carlo=band_mc, band_inside_monte_carlo=_inside(t, band_mc, 0.0))  # fmt: skip
            e["met"] = bool(e["met"] and e["band_inside"])
        if t.has_range and rows is not None and len(good):
            # the share of the samples inside the range (a failed sample is outside)
            v = good[t.name].to_numpy(dtype=float, na_value=np.nan)
            inside = np.isfinite(v)
            if t.low is not None:
                inside &= v >= t.low
            if t.high is not None:
                inside &= v <= t.high
            e["inside_share_monte_carlo"] = float(inside.sum() / len(rows))
    summary = {
        "tolerances": tol.source,
        "sigmas_mm": dict(tol.sigmas_mm),
        "maximum_at_ay_max": lin.at_end,
        "linearisation_agrees_with_forward_model": lin.agree,
        "first_order": {k: v["sigma"] for k, v in fo.items()},
    }
    if rows is not None:
        failed = int((~rows["converged"].to_numpy(bool)).sum())
        summary["monte_carlo"] = {
            "samples": n, "seed": seed, "failed": failed,
            # the relative standard error of a sample sigma of normal data, 1 / sqrt(2 (n - 1))
            "sigma_relative_standard_error": 1.0 / math.sqrt(2 * (n - 1)),
            "mean": {k: v["mean"] for k, v in stats.items()},
            "sigma": {k: v["sigma"] for k, v in stats.items()},
        }  # fmt: skip
    return summary, {k: v["sigma"] for k, v in fo.items()}


def _inside(t: Target, band, tol_scaled: float):
    if band is None:
        return None
    below = 0.0 if t.low is None else (t.low - band[0]) / t.scale
    above = 0.0 if t.high is None else (band[1] - t.high) / t.scale
    return bool(max(below, above) <= tol_scaled)


def write_outputs(result: InverseResult, base_problem, out_dir) -> list:
    """inverse.json, the optimised problem.toml and the before/after rack-force plot."""
    from suspopt.figures.curves import rack_force_curves
    from suspopt.io.problem import problem_to_toml

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "inverse.json").write_text(json.dumps(result.to_dict(), indent=2, allow_nan=False))
    paths = [out / "inverse.json"]
    if result.problem is not None and result.offsets_mm:
        note = f"Optimised by suspopt inverse from {base_problem.source}\nstatus: {result.status}"
        (out / "problem.toml").write_text(problem_to_toml(result.problem, note))
        paths.append(out / "problem.toml")
        before, after = dense_curve(base_problem), dense_curve(result.problem)
        paths += rack_force_curves(
            [before, after], out, labels=["before", f"after ({result.status})"],
            title="Inverse design: rack force before and after", prefix="inverse",
        )  # fmt: skip
    return paths
