"""The NLP of an inverse design (:class:`TargetNlp`) and the choice among its candidates.

One NLP per problem and targets, on the forward model's CasADi graph; see
:mod:`suspopt.studies.optimise.inverse` for the formulation. Every solution is checked against
the forward model (:meth:`TargetNlp.check`), and the best of the accepted solutions and the
starting designs is chosen by :func:`best_candidate`. A Pareto front builds its own NLPs on the
same graph (:mod:`suspopt.studies.optimise.pareto`).
"""

from __future__ import annotations

import math
import time
from functools import cached_property

import numpy as np

from suspopt import corners
from suspopt.core import maths as m
from suspopt.core.geometry import DESIGN_FACTORS
from suspopt.core.interrupts import DeferredInterrupts, check_interrupt, pending_signal
from suspopt.corners.hardpoints import offset_column, parse_rate_name
from suspopt.errors import ProblemError
from suspopt.model.engine import engine_for
from suspopt.model.evaluate import finite_or_none
from suspopt.model.performance import PERFORMANCE, forward_values, max_condition_values, rate_expressions
from suspopt.model.weave import (
    AXLE_CHARACTERISTIC,
    G,
    chain_for,
    characteristic_expressions,
    characteristic_performance,
)
from suspopt.studies.optimise.robust import needs_tolerances, variance_function
from suspopt.studies.optimise.targets import (
    DEFAULT_RANGE_MM,
    FEAS_TOL,
    MAX_QUANTITIES,
    QUANTITIES,
    Targets,
    for_suspension,
)

AGREE_REL_TOL = 1e-6  # optimiser and forward model must agree this well
RANGE_MARGIN = 1e-8  # scaled: ranges are imposed this much inside the user's limits
TIE_ABS = 1e-15  # objectives (sums of squared relative errors) closer than this are equal
TIE_REL = 1e-10  # ... or closer than this part of the lowest
# a robust goal's sigma in the NLP is sqrt(variance + (SIGMA_FLOOR_REL scale)²): smooth where the
# variance vanishes, and 1e-10 of the quantity's size is far below any tolerance that matters
SIGMA_FLOOR_REL = 1e-10
SIGMA_NIL_REL = 1e-9  # sigmas this small a part of the quantity (or its scale) count as equal
IPOPT_TOL = 1e-10  # IPOPT's convergence and constraint-violation tolerances (scaled problem)
A_START_UNKNOWN = 0.8  # start of a = ay* / ay_max where the start's forward maximum is unknown
AT_END_REL = 1e-12  # a forward maximum this close to ay_max (relative) is the end of the grid


class AxleModel:
    """The front axle's quantities for the NLP: the engine's symbolic functions and its forward
    evaluation. :class:`~suspopt.model.vehicle_targets.VehicleTargetModel` is the whole car's."""

    def __init__(self, problem):
        self.engine = engine = engine_for(problem)
        self.n_hp = engine.graph.n_hp
        self.factor_functions = engine.factor_functions
        self.quantities = self.symbolic = QUANTITIES
        self.rate_names = {p for p in PERFORMANCE if "rate" in p}
        self.ay_max = problem.load_case.ay_max_mps2
        self.grid = problem.ay_grid_mps2
        self.weave_names = AXLE_CHARACTERISTIC  # the weave's values it has in closed form

    def max_condition(self, hp, ay) -> dict:
        return max_condition_values(self.engine, hp, ay)

    def characteristic_expressions(self, chain, hp, names, ay0_guess: float) -> dict:
        return characteristic_expressions(self.engine, chain, hp, names, ay0_guess)

    def rates(self, hp) -> dict:
        return rate_expressions(self.engine, hp)

    def forward(self, hp, convention: str):
        return forward_values(self.engine, hp, convention)


def model_for(problem):
    """The NLP's model of a problem: the front axle's, or the whole car's."""
    if problem.load_case.kind == "vehicle":
        from suspopt.model.vehicle_targets import target_model_for

        return target_model_for(problem)
    return AxleModel(problem)


def check_quantities(model, names, where: str, what: str = "the inverse design") -> None:
    """Every name a quantity the model has and can write as an equation, else a clear error."""
    for name in names:
        if name in model.symbolic or name in model.weave_names:
            continue  # the weave's values: TargetNlp adds them
        if name in model.quantities:
            raise ProblemError(
                f"{where}: {name}: {what} cannot take it: it is found by a search, not by an equation of the "
                "graph (whose derivatives IPOPT needs)"
            )
        kind = "the front axle's" if isinstance(model, AxleModel) else "the whole car's"
        raise ProblemError(
            f"{where}: {name}: not a quantity of this problem's load case ({kind} are "
            f"{', '.join(q for q in model.symbolic if q not in DESIGN_FACTORS)}, the design factors, "
            f"and with a steering system {', '.join(model.weave_names)})"
        )


def targets_order(model):
    """Sort key of quantity names: the model's order, names it does not have last."""
    order = {q: i for i, q in enumerate(model.quantities)}
    return lambda name: (order.get(name, len(order)), name)


def whole_car_space(targets: Targets, problem) -> Targets:
    """A whole car's design space: no offset may move the front wheel centre along x, which sets
    the wheelbase (checked against the rear axle within 1 mm); the default space drops it."""
    from dataclasses import replace

    from suspopt.corners.hardpoints import parse_offset_name, parse_rate_name

    centre = corners.get(problem.suspension).wheel_centre
    moves = [k for k in targets.design_space
             if parse_rate_name(k) is None and parse_offset_name(k) == (centre, 0)]  # fmt: skip
    for k in moves:
        lo, hi = targets.design_space[k]
        if k in targets.named_space and (lo, hi) != (0.0, 0.0):
            raise ProblemError(
                f"{targets.source}: design_space.{k}: moves the front wheel centre along x, which "
                "changes the wheelbase of this whole car; leave it out"
            )
    return replace(targets, design_space={k: v for k, v in targets.design_space.items() if k not in moves})


def interrupted() -> bool:
    """Whether a SIGINT or SIGTERM is waiting (asked by IPOPT at every iteration)."""
    return pending_signal() is not None


class TargetNlp:
    """The NLP of one problem and targets, solved from many starts, and its forward check.

    Two forms of the maximum share one solver through their bounds: an interior maximum
    (dF/day = 0 at ay*, ay* free) and a maximum at the end of the grid (ay* = ay_max, dF/day >= 0
    there), the forward model's maximum when the curve still rises at ay_max.
    """

    def __init__(self, problem, targets: Targets, convention: str, max_iter: int, extra=(), tolerances=None):
        # extra: quantities the graph must hold though no target names them (a Pareto front's
        # objectives); tolerances: the hardpoint scatter of the goals with a scatter requirement
        targets = for_suspension(targets, problem.suspension)
        for name in targets.design_space:
            if parse_rate_name(name) is not None:
                problem.check_rate_name(name, f"{targets.source}: design_space.")
        if problem.load_case.kind == "vehicle":
            targets = whole_car_space(targets, problem)
        self.problem = problem
        self.model = model = model_for(problem)
        self.convention = convention
        self.names = list(targets.design_space)
        lo = np.array([targets.design_space[k][0] for k in self.names])
        hi = np.array([targets.design_space[k][1] for k in self.names])
        self.scale = np.maximum(np.maximum(np.abs(lo), np.abs(hi)), 1.0)
        self.lbz, self.ubz = lo / self.scale, hi / self.scale
        select = np.zeros((model.n_hp, len(self.names)))
        for j, name in enumerate(self.names):
            if parse_rate_name(name) is not None:  # a bushing rate's factor, per % of the rate
                select[:, j] = problem.design_column(name) * self.scale[j]
                continue
            column = offset_column(name)
            select[: len(column), j] = column * self.scale[j] * 1e-3  # with its followers
        self.hp0 = problem.design_vector()
        self.select = select  # scaled offsets and rates -> the design vector (coordinates [m], factors)
        all_goals = targets.targets + targets.constraints
        self.value_goals = [t for t in all_goals if t.is_value]
        self.range_goals = [t for t in all_goals if not t.is_value]
        self.robust = [t for t in all_goals if t.is_robust]
        if self.robust and tolerances is None:
            raise ProblemError(needs_tolerances(targets))
        if self.robust and not isinstance(model, AxleModel):
            raise ProblemError(
                f"{targets.source}: {self.robust[0].name}: scatter requirements (sigmas, sigma_max) "
                'take the front-axle load case only so far, not [load_case] type = "vehicle"'
            )
        self.tol = None
        if self.robust:
            from suspopt.studies.tolerance import as_tolerances

            self.tol = as_tolerances(tolerances, problem)
        asked = {t.name for t in all_goals} | set(extra)
        check_quantities(model, sorted(asked, key=targets_order(model)), targets.source)
        self.uses_max = bool(asked & set(MAX_QUANTITIES))
        self.ay_max = ay_max = model.ay_max
        grid = model.grid

        z = m.msym("z", len(self.names))
        hp = self.hp0 + m.DM(select) @ z
        q = {}
        factors = model.factor_functions[convention](hp)
        for i, name in enumerate(DESIGN_FACTORS):
            q[name] = factors[i]
        variables, lbx, ubx = [z], list(self.lbz), list(self.ubz)
        g, lbg, ubg = [], [], []
        if self.uses_max:
            a = m.msym("a")
            self.a_bounds = (grid[1] / ay_max, 1.0)
            out = model.max_condition(hp, a * ay_max)
            q["max_rack_force_N"], q["slip_at_max_deg"] = out["rack_force_N"], out["slip_deg"]
            q["ay_at_max_mps2"] = a * ay_max
            # stationarity dF/da = ay_max dF/day, scaled to kN per unit of a; always g[0]
            g.append(out["slope_N_per_mps2"] * ay_max / 1e3)
            lbg.append(0.0), ubg.append(0.0)
            variables.append(a)
            lbx.append(self.a_bounds[0]), ubx.append(self.a_bounds[1])
        if asked & model.rate_names:
            q.update(model.rates(hp))
        # the weave's characteristic values (docs/model.md, "Steering system and weave")
        self.steering_names = [k for k in model.weave_names if k in asked]
        if self.steering_names:
            chain = chain_for(problem)
            if chain is None:
                raise ProblemError(
                    f"targets.{self.steering_names[0]}: a steering-wheel quantity needs the problem's "
                    f"[steering] table (c-factor, torsion bar, boost, friction); {problem.source} has none"
                )
            base, _ = characteristic_performance(problem, self.hp0)
            guess = G * (base["ay_at_0Nm_g"] or 0.0)
            q.update(model.characteristic_expressions(chain, hp, self.steering_names, guess))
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
            sigma_m = self.tol.vector_m(problem.rate_names())
            variance = variance_function(model.engine, convention, names, sigma_m, ay_max)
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
            "ipopt.tol": IPOPT_TOL, "ipopt.constr_viol_tol": IPOPT_TOL, "error_on_fail": False,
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
        if at_end:
            a = 1.0
        else:
            a = A_START_UNKNOWN if ay is None else float(np.clip(ay / self.ay_max, *self.a_bounds))
        return np.append(z, a)

    def at_end(self, ay) -> bool:
        """Whether a forward maximum at ``ay`` is the end of the grid (the curve rises to ay_max)."""
        return ay is not None and abs(ay - self.ay_max) <= AT_END_REL * self.ay_max

    def offsets(self, z) -> dict:
        return {k: float(v) for k, v in zip(self.names, z[: len(self.names)] * self.scale, strict=True)}

    @cached_property
    def solver(self):
        """IPOPT on the NLP, built when first asked for (a Pareto front builds its own)."""
        return m.nlpsol("inverse", self._nlp, self.opts, stop=interrupted)

    def norm_mm(self, z) -> float:
        return float(np.linalg.norm(np.asarray(z)[: len(self.names)] * self.scale))

    def solve(self, x0, at_end: bool = False, bands=None) -> dict:
        """One IPOPT run; with ``bands`` the smallest-change phase (|value-target error| <= band)."""
        t = time.perf_counter()
        lbx, ubx, lbg, ubg = self.bounds(at_end)
        solver = self.solver
        if bands is not None:
            if self._smallest is None:
                self._smallest = m.nlpsol("inverse_smallest", self._smallest_nlp, self.opts, stop=interrupted)
            solver = self._smallest
            lbg, ubg = np.concatenate([lbg, -bands]), np.concatenate([ubg, bands])
        args = {"x0": x0, "lbx": lbx, "ubx": ubx, "lbg": lbg, "ubg": ubg}
        if self.gate is not None:
            args["p"] = 0.0 if at_end else 1.0
        with DeferredInterrupts():  # a signal stops IPOPT at its next iteration, then is raised
            sol = solver(**args)
        check_interrupt()  # also a signal noted by an outer context, which stopped IPOPT too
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
        rows, batch = self.model.forward(hp, self.convention)
        check_interrupt()
        out = []
        for i in range(len(zs)):
            values = {k: finite_or_none(v) for k, v in zip(self.model.quantities, rows[i], strict=True)}
            ok = bool(batch.converged[i])
            if self.steering_names:
                weave_values = characteristic_performance(self.problem, hp[i])[0] if ok else {}
                values.update({k: finite_or_none(weave_values.get(k)) for k in self.steering_names})
            sigma = self.forward_sigmas(hp[i], rows[i]) if ok and self.robust else None
            objective, violation = self.score(values, sigma) if ok else (math.inf, math.inf)
            out.append({"values": values, "converged": ok, "error": batch.errors[i],
                        "objective": objective, "violation": violation, "sigma": sigma})  # fmt: skip
        return out

    def forward_sigmas(self, hp, values) -> dict:
        """First-order sigma of the robust goals at the design hp [m] by the tolerance analysis.

        :func:`suspopt.studies.tolerance.linearise_at` differentiates the forward chain (the nested
        rootfinder of the maximum) rather than the NLP's formulas, so it is also the check of
        the optimiser's sigma; ``values`` is the design's forward row, already computed. None
        where the linearised chain does not reproduce the forward model.
        """
        from suspopt.studies.tolerance import first_order, linearise_at

        lin = linearise_at(self.model.engine, hp, values, self.convention)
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


def start_designs(nlp: TargetNlp, n: int, seed: int) -> np.ndarray:
    """``n`` starting designs (scaled offsets): a seeded Latin hypercube over the design space,
    the first the base design when it lies inside."""
    from scipy.stats import qmc

    k = len(nlp.names)
    unit = qmc.LatinHypercube(d=k, seed=np.random.default_rng(seed)).random(max(n, 1))
    z = nlp.lbz + unit * (nlp.ubz - nlp.lbz)
    if np.all(nlp.lbz <= 0) and np.all(nlp.ubz >= 0):
        z[0] = 0.0  # the base design, when it is inside the design space
    return z[:n]


def feasible(c) -> bool:
    """Whether a candidate meets every range and constraint (and evaluates)."""
    return c["violation"] <= FEAS_TOL and math.isfinite(c["objective"])


def tie_limit(low: float) -> float:
    """Objectives this close to the lowest count as equal (targets met equally well).

    The absolute part is a relative error of about 3e-8 in a target: a tie never trades the
    fourth decimal of a 1900 N target for a smaller change.
    """
    return low + TIE_ABS + TIE_REL * low


def best_candidate(candidates: list):
    """The feasible candidate of lowest objective, the smallest change among ties; else the least
    violation; None when nothing evaluates."""
    ok = [c for c in candidates if feasible(c)]
    if ok:
        low = min(c["objective"] for c in ok)
        return min((c for c in ok if c["objective"] <= tie_limit(low)), key=lambda c: c["norm_mm"])
    finite = [c for c in candidates if math.isfinite(c["violation"])]
    return min(finite, key=lambda c: (c["violation"], c["objective"])) if finite else None


def candidate(nlp: TargetNlp, source: str, z, fwd: dict, x=None, opt=None, opt_sigma=None) -> dict:
    """A design in the pool the best is chosen from: where it comes from, its forward check."""
    return {"source": source, "z": np.asarray(z, dtype=float)[: len(nlp.names)], "x": x, "opt": opt,
            "forward": fwd, "objective": fwd["objective"], "violation": fwd["violation"],
            "norm_mm": nlp.norm_mm(z), "opt_sigma": opt_sigma or {}}  # fmt: skip
