"""Tolerance analysis: hardpoint scatter -> scatter of the design factors and the steering.

Every hardpoint coordinate p_k is taken as an independent normal variable around its drawing
value with standard deviation sigma_k (a tolerances file, in mm). To first order a quantity
q(p) then scatters with

    sigma_q² = J Σ Jᵀ = sum_k (dq/dp_k)² sigma_k²,

J the exact Jacobian of q in the hardpoints by AD through every rootfinder of the chain (the
kinematic closures, the slip solve and the nested Newton on dF/day = 0 that locates the maximum
rack force), and the share of the variance of coordinate k is (dq/dp_k)² sigma_k² / sigma_q².
A Monte Carlo check draws N designs from the same normal distribution and runs them through the
sweep engine (the batch forward model); its sample mean and standard deviation are compared with
the nominal value and the first-order sigma.

A maximum at the end of the ay grid (the curve still rising at ay_max) is F(ay_max): there the
first-order model differentiates F at ay_max, and the ay of the maximum does not scatter.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import pandas as pd

from suspopt import corners
from suspopt.core import maths as m
from suspopt.core.geometry import CONVENTIONS
from suspopt.corners.hardpoints import offsets_of, parse_offset_name, parse_rate_name
from suspopt.errors import ModelFailure, ProblemError, check_int
from suspopt.io.files import read_toml_file, write_text_atomic
from suspopt.model.engine import engine_for
from suspopt.model.evaluate import finite_or_none
from suspopt.model.performance import (
    PERFORMANCE,
    QUANTITIES,
    forward_values,
    max_condition_values,
    rate_expressions,
    spp_function,
)

AGREE_REL_TOL = 1e-6  # the linearised chain must reproduce the forward model's values this well
MC_CHUNK = 256  # Monte Carlo samples per engine call (the sweep's chunk size)
MAX_MC_SAMPLES = 1_000_000  # more than this is a typo, not a study
# a first-order sigma below this fraction of the quantity's size (at least 1 unit) is round-off of
# a quantity the hardpoints do not move (the static camber and toe, set by the problem): it is 0
ROUND_OFF_REL = 1e-10
TORNADO = "max_rack_force_N"  # the quantity of the tornado chart
TORNADO_BARS = 15  # coordinates shown; the rest are summed into one bar
# a standard deviation above this is a unit slip (metres for millimetres), not a tolerance: 1 km gave
# sigma(castor) = 123,332 deg
MAX_SIGMA_MM = 50.0
MAX_SIGMA_PCT = 50.0  # a bushing rate's standard deviation [%]: beyond it a rate nears zero at 2 sigma

# ----------------------------------------------------------------------------------------------
# tolerances file


@dataclass(frozen=True)
class Tolerances:
    """One standard deviation per hardpoint coordinate [mm], keyed by offset name, flat order; and,
    for a problem with bushings, one per bushing rate [% of the problem file's rate], keyed by rate
    name (:meth:`~suspopt.io.problem.Problem.rate_names`)."""

    sigmas_mm: dict
    source: str = "<memory>"
    sigmas_pct: dict = field(default_factory=dict)

    def sigmas(self) -> dict:
        """Every standard deviation by variable name: the coordinates' [mm], then the rates' [%]."""
        return {**self.sigmas_mm, **self.sigmas_pct}

    def vector_m(self, rate_names=()) -> np.ndarray:
        """The standard deviations in the units of a design vector: the coordinates' [m], then the
        factor of each of ``rate_names`` (its % / 100; 0 for a rate these tolerances do not name)."""
        coords = np.array(list(self.sigmas_mm.values()), dtype=float) * 1e-3
        if not rate_names:
            return coords
        return np.concatenate([coords, [self.sigmas_pct.get(k, 0.0) * 0.01 for k in rate_names]])


def _sigma(where: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ProblemError(f"{where}: must be a finite number of millimetres, got {value!r}")
    if value < 0:
        raise ProblemError(f"{where}: a standard deviation cannot be negative, got {value:g} mm")
    if value > MAX_SIGMA_MM:
        raise ProblemError(
            f"{where}: {value:g} mm is no manufacturing tolerance (at most {MAX_SIGMA_MM:g} mm: beyond it "
            "the first-order analysis is meaningless and the points leave the model's validity)"
        )
    return float(value)


def _sigma_pct(where: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ProblemError(f"{where}: must be a finite number of percent of the rate, got {value!r}")
    if not 0 <= value <= MAX_SIGMA_PCT:
        raise ProblemError(
            f"{where}: a bushing rate's standard deviation must be in 0..{MAX_SIGMA_PCT:g} % of its rate "
            f"(beyond it the rate nears zero within two sigma), got {value:g}"
        )
    return float(value)


def _owner(of) -> tuple:
    """(suspension type, problem or None) of a suspension name or a problem."""
    if isinstance(of, str):
        return of, None
    return of.suspension, of


def check_monte_carlo(name: str, value) -> int:
    """A Monte Carlo sample count: 0 (none) or 2..MAX_MC_SAMPLES, since one sample has no scatter;
    ``name`` is the keyword or option it came as."""
    n = check_int(name, value, 0, MAX_MC_SAMPLES)
    if n == 1:
        raise ProblemError(f"{name}: one sample has no standard deviation; give 0 or at least 2, got 1")
    return n


def tolerances_from_dict(doc: dict, suspension=corners.DEFAULT, source: str = "<memory>") -> Tolerances:
    """Tolerances from a parsed tolerances file, for a corner of type ``suspension`` (a name, or
    the problem itself, whose bushing rates the file may then name).

    The table ``[tolerances]`` takes ``default_sigma_mm`` (every coordinate not named; 0 when
    absent), a point name (all three of its coordinates) or an offset name (one coordinate); a
    coordinate named on its own wins over its point, a point over the default. A rate name
    (``h1_radial_pct = 10``) is the standard deviation of that bushing rate in % of the problem
    file's rate (0 for the rates not named).
    """
    suspension, problem = _owner(suspension)
    try:
        unknown = sorted(set(doc) - {"tolerances"})
        if unknown:
            raise ProblemError(f"{unknown[0]}: unknown table (a tolerances file has one table, [tolerances])")
        table = doc.get("tolerances")
        if not isinstance(table, dict):
            raise ProblemError("tolerances: expected a table [tolerances] of standard deviations in mm")
        names = offsets_of(suspension)
        points = corners.get(suspension).points
        kind = corners.get(suspension).label
        default = _sigma("tolerances.default_sigma_mm", table.get("default_sigma_mm", 0.0))
        sigmas = dict.fromkeys(names, default)
        rates = dict.fromkeys(() if problem is None else problem.rate_names(), 0.0)
        by_point, by_offset = {}, {}
        for key, value in table.items():
            if key == "default_sigma_mm":
                continue
            where = f"tolerances.{key}"
            if parse_rate_name(key) is not None:
                if problem is None:
                    raise ProblemError(f"{where}: a bushing rate's tolerance needs the problem it is for")
                problem.check_rate_name(key, "tolerances.")
                rates[key] = _sigma_pct(where, value)
                continue
            if key in points:
                by_point[key] = _sigma(where, value)
                continue
            if key in names:
                by_offset[key] = _sigma(where, value)
                continue
            try:
                point, _ = parse_offset_name(key)
            except ProblemError:
                point = key
            raise ProblemError(
                f"{where}: {point!r} is not a point of this {kind} corner (give default_sigma_mm, a point "
                f"({', '.join(points)}) or one coordinate of it, e.g. {points[2]}_dz_mm)"
            )
        for point, sigma in by_point.items():
            for c in "xyz":
                sigmas[f"{point}_d{c}_mm"] = sigma
        sigmas.update(by_offset)
        return Tolerances(sigmas, source, rates)
    except ProblemError as exc:
        raise ProblemError(f"{source}: {exc}") from None


def load_tolerances(path, suspension=corners.DEFAULT) -> Tolerances:
    """Read a tolerances file (TOML) for a suspension type or a problem (:func:`tolerances_from_dict`);
    every mistake is a :class:`ProblemError` naming file and key."""
    source = str(path)
    doc = read_toml_file(path, "tolerances file")
    return tolerances_from_dict(doc, suspension, source)


def as_tolerances(sigmas, suspension) -> Tolerances:
    """A number (every coordinate, mm), a dict in the file's form or :class:`Tolerances`, for a
    suspension type or a problem (whose bushing rates a dict may name)."""
    owner = suspension
    suspension, problem = _owner(suspension)
    if isinstance(sigmas, Tolerances):
        if list(sigmas.sigmas_mm) != list(offsets_of(suspension)):
            raise ProblemError(f"{sigmas.source}: these tolerances are not for a {suspension} corner")
        if problem is None:
            return sigmas
        for name in sigmas.sigmas_pct:
            if sigmas.sigmas_pct[name]:
                problem.check_rate_name(name, f"{sigmas.source}: tolerances.")
        # a rate of another problem at sigma 0 scatters nothing, but its column would reach the model
        ours = {k: v for k, v in sigmas.sigmas_pct.items() if k in problem.rate_names()}
        return sigmas if ours == sigmas.sigmas_pct else replace(sigmas, sigmas_pct=ours)
    if isinstance(sigmas, int | float) and not isinstance(sigmas, bool):
        return tolerances_from_dict({"tolerances": {"default_sigma_mm": sigmas}}, owner)
    if isinstance(sigmas, dict):
        doc = sigmas if "tolerances" in sigmas else {"tolerances": sigmas}
        return tolerances_from_dict(doc, owner)
    raise ProblemError(f"sigmas: expected a number of mm, a dict or Tolerances, got {type(sigmas).__name__}")


# ----------------------------------------------------------------------------------------------
# the linearised chain


def chain_function(engine, convention: str = "iso", at_end: bool = False):
    """(hp [m], ay guess) -> (QUANTITIES values, their Jacobian in hp [unit per m]), one Function.

    The performance parameters come from :func:`suspopt.model.performance.spp_function` (the nested
    rootfinder on dF/day = 0 around the guess); with ``at_end`` the maximum is F at ay_max.
    """
    hp, guess = m.msym("hp", engine.graph.n_hp), m.msym("ay0")
    factors = engine.factor_functions[convention](hp)
    if at_end:
        ay_max = engine.problem.load_case.ay_max_mps2
        at = max_condition_values(engine, hp, ay_max)
        values = {"max_rack_force_N": at["rack_force_N"], "slip_at_max_deg": at["slip_deg"],
                  "ay_at_max_mps2": m.DM(ay_max), **rate_expressions(engine, hp)}  # fmt: skip
        spp = m.vertcat(*[values[k] for k in PERFORMANCE])
    else:
        spp = spp_function(engine)(hp, guess)[0]
    q = m.vertcat(factors, spp)
    return m.Function(
        f"chain_{convention}_{'end' if at_end else 'interior'}", [hp, guess], [q, m.jacobian(q, hp)]
    )


@dataclass
class Linearisation:
    """Values and exact Jacobian of every quantity at one design (forward-model checked)."""

    nominal: dict  # QUANTITIES -> forward-model value
    jacobian_per_mm: pd.DataFrame  # rows QUANTITIES, columns offset names [unit per mm]
    at_end: bool
    agree: bool  # the linearised chain reproduces the forward model's values


def linearise(problem, offsets: dict | None = None, convention: str = "iso") -> Linearisation:
    """Forward values and the AD Jacobian of every design factor and SPP at a design.

    Raises :class:`ModelFailure` when the forward model fails there (nothing to linearise).
    """
    if convention not in CONVENTIONS:
        raise ProblemError(f"convention: {convention!r} is not one of {', '.join(CONVENTIONS)}")
    hp = problem.design_vector(offsets)
    if problem.load_case.kind == "vehicle":
        return _linearise_vehicle(problem, hp, convention)
    engine = engine_for(problem)
    values, batch = forward_values(engine, hp[None, :], convention)
    if not batch.converged[0]:
        raise ModelFailure(f"the design does not evaluate: {batch.errors[0]}")
    return linearise_at(engine, hp, values[0], convention)


def _linearise_vehicle(problem, hp: np.ndarray, convention: str) -> Linearisation:
    """:func:`linearise` of a whole car: its chain (:meth:`VehicleTargetModel.chain_function`) at
    the forward model's maximum. The grip limit is found by search, so it has no Jacobian row here
    (NaN: its scatter comes from the Monte Carlo only); a maximum at the curve's end is F there,
    its ay held (the grid's end moves with the grip limit, which the chain does not hold)."""
    from suspopt.model.vehicle_targets import target_model_for

    model = target_model_for(problem)
    rows, batch = model.forward(hp[None, :], convention)
    if not batch.converged[0]:
        raise ModelFailure(f"the design does not evaluate: {batch.errors[0]}")
    values = rows[0]
    ay = float(values[model.quantities.index("ay_at_max_mps2")])
    at_end = bool(ay == batch.curves[0, -1, 0])  # the maximum on the curve's last point
    key = (problem.model_key(), convention, at_end)
    if key not in _CHAINS:
        _CHAINS[key] = model.chain_function(convention, at_end)
    q, jac = (m.to_numpy(v) for v in _CHAINS[key](hp, ay))
    rows_of = [model.quantities.index(k) for k in model.symbolic]
    full_q = np.full(len(model.quantities), np.nan)
    full_j = np.full((len(model.quantities), jac.shape[1]), np.nan)
    full_q[rows_of], full_j[rows_of] = q.ravel(), jac
    return _linearisation(problem, model.quantities, values, full_q, full_j, at_end, rows_of)


def linearise_at(engine, hp: np.ndarray, values: np.ndarray, convention: str = "iso") -> Linearisation:
    """The Jacobian at a design whose forward ``values`` (a converged row of
    :func:`~suspopt.model.performance.forward_values`) are already known: nothing is evaluated twice."""
    problem = engine.problem
    values = np.asarray(values, dtype=float)
    ay = float(values[QUANTITIES.index("ay_at_max_mps2")])
    at_end = abs(ay - problem.load_case.ay_max_mps2) <= 1e-12 * problem.load_case.ay_max_mps2
    q, jac = _chain(engine, convention, at_end)(hp, ay)
    return _linearisation(problem, QUANTITIES, values, m.to_numpy(q).ravel(), m.to_numpy(jac), at_end)


def _linearisation(problem, names, values, q, jac, at_end: bool, checked=slice(None)) -> Linearisation:
    """The tail :func:`linearise_at` and :func:`_linearise_vehicle` share: the chain's values ``q``
    and Jacobian ``jac`` [per m of a coordinate] at the forward ``values``, its rows ``checked``
    compared with them."""
    nominal = dict(zip(names, values.tolist(), strict=True))
    # per coordinate -> per offset (an offset moves its point's followers too: moves_with), per
    # rate factor -> per % of the rate
    jac = problem.per_variable(jac)
    want = values[checked]
    agree = bool(np.all(np.abs(q[checked] - want) <= AGREE_REL_TOL * np.maximum(np.abs(want), 1.0)))
    frame = pd.DataFrame(jac, index=list(names), columns=list(problem.variable_names()))
    return Linearisation(nominal, frame, at_end, agree)


_CHAINS: dict = {}


def _chain(engine, convention: str, at_end: bool):
    key = (id(engine), convention, at_end)
    if key not in _CHAINS:
        _CHAINS[key] = chain_function(engine, convention, at_end)
    return _CHAINS[key]


def first_order(lin: Linearisation, tol: Tolerances) -> dict:
    """{quantity: {"sigma": ..., "contributions": {variable: share of the variance}}}; a variable
    the tolerances do not name (a rate of tolerances given as a number) has no scatter."""
    given = tol.sigmas()
    s = np.array([given.get(k, 0.0) for k in lin.jacobian_per_mm.columns], dtype=float)
    terms = (lin.jacobian_per_mm.to_numpy() * s[None, :]) ** 2
    out = {}
    for i, name in enumerate(lin.jacobian_per_mm.index):
        var = float(terms[i].sum())
        if math.sqrt(var) <= ROUND_OFF_REL * max(abs(lin.nominal[name]), 1.0):
            var = 0.0
        shares = terms[i] / var if var > 0 else np.zeros_like(terms[i])
        out[name] = {
            "sigma": math.sqrt(var),
            "contributions": dict(zip(lin.jacobian_per_mm.columns, shares.tolist(), strict=True)),
        }
    return out


# ----------------------------------------------------------------------------------------------
# Monte Carlo through the sweep engine


def evaluate_offsets(
    problem, offsets: pd.DataFrame, convention: str = "iso", progress: bool = False
) -> pd.DataFrame:
    """Rows of :func:`suspopt.studies.sweep.chunks.evaluate_chunk` for an explicit table of offsets [mm].

    The table's columns are offset names; it is evaluated in chunks of the sweep's size, in
    memory (no files). Returns offsets, design factors, SPPs, ``converged`` and ``error``. With
    ``progress`` a bar on a terminal counts the samples.
    """
    from suspopt.studies.sweep.chunks import evaluate_chunk
    from suspopt.studies.sweep.progress import progress_bar

    offsets = offsets.reset_index(drop=True)
    if problem.load_case.kind == "vehicle":
        from suspopt.model.vehicle_batch import front_factors_for
        from suspopt.studies.sweep.chunks import evaluate_vehicle_chunk

        factors = front_factors_for(problem)

        def chunk(part):
            return evaluate_vehicle_chunk(factors, problem, part, convention)[0]
    else:
        engine = engine_for(problem)

        def chunk(part):
            return evaluate_chunk(engine, problem, part, convention)[0]

    bar = progress_bar(progress, len(offsets), [], "monte carlo", unit="sample")
    parts = []
    try:
        for i in range(0, len(offsets), MC_CHUNK):
            parts.append(chunk(offsets.iloc[i : i + MC_CHUNK]))
            bar.update(len(parts[-1]))
    finally:
        bar.close()
    return pd.concat(parts) if parts else offsets.assign(converged=[], error=[])


def normal_samples(tol: Tolerances, n: int, seed: int = 0) -> pd.DataFrame:
    """n draws of every coordinate's offset [mm] and every rate's change [%] from independent
    normals (seeded)."""
    rng = np.random.default_rng(seed)
    sigmas = tol.sigmas()
    s = np.array(list(sigmas.values()), dtype=float)
    return pd.DataFrame(rng.standard_normal((n, len(s))) * s[None, :], columns=list(sigmas))


def monte_carlo_samples(problem, offsets: dict, tol: Tolerances, n: int, seed: int) -> tuple:
    """(the design with its points moved, n normal samples around it): the design's rate changes
    join each sample's, so that a rate's sigma is in % of the problem file's rate, as in the first
    order."""
    moves, rates = problem.split_offsets(offsets)
    samples = normal_samples(tol, n, seed)
    for name, change in rates.items():
        samples[name] = samples[name] + change if name in samples else change
    return problem.with_offsets(moves), samples


def monte_carlo_stats(rows: pd.DataFrame, names=QUANTITIES) -> dict:
    """Sample mean and standard deviation (ddof = 1) of every quantity over the converged rows."""
    good = rows[rows["converged"].to_numpy(bool)]
    out = {}
    for name in names:
        v = good[name].to_numpy(dtype=float, na_value=np.nan)
        v = v[np.isfinite(v)]
        out[name] = {
            "mean": float(v.mean()) if len(v) else None,
            "sigma": float(v.std(ddof=1)) if len(v) > 1 else None,
            "samples": int(len(v)),
        }
    return out


# ----------------------------------------------------------------------------------------------
# the analysis


@dataclass
class ToleranceResult:
    """A tolerance analysis (see :func:`tolerance`); ``samples`` holds the Monte Carlo rows."""

    nominal: dict
    first_order: dict
    monte_carlo: dict
    sigmas_mm: dict
    at_end: bool
    agree: bool
    jacobian_per_mm: pd.DataFrame = field(repr=False, default=None)
    offsets: dict = field(default_factory=dict)
    samples: pd.DataFrame | None = field(default=None, repr=False)
    failed_samples: int = 0
    seed: int = 0
    notes: list = field(default_factory=list)  # what a reader must know to read the sigmas
    sigmas_pct: dict = field(default_factory=dict)  # the bushing rates' [% of the file's rate]

    def agreement(self) -> dict:
        """Monte Carlo sigma over first-order sigma, per quantity (None without a Monte Carlo)."""
        out = {}
        for name, fo in self.first_order.items():
            mc = self.monte_carlo.get(name, {}).get("sigma")
            # None too where the first order has no sigma (NaN: a whole car's grip limit)
            out[name] = None if mc is None or not fo["sigma"] > 0 else mc / fo["sigma"]
        return out

    def to_dict(self) -> dict:
        clean = finite_or_none
        changes = {k: v for k, v in self.offsets.items() if parse_rate_name(k) is not None}  # [%]
        doc = {
            "nominal": {k: clean(v) for k, v in self.nominal.items()},
            "first_order": {
                k: {
                    "sigma": clean(v["sigma"]),
                    "contributions": {c: clean(s) for c, s in v["contributions"].items()},
                }
                for k, v in self.first_order.items()
            },
            "monte_carlo": {
                k: {"mean": clean(v["mean"]), "sigma": clean(v["sigma"]), "samples": v["samples"]}
                for k, v in self.monte_carlo.items()
            },  # fmt: skip
            "sigma_ratio_monte_carlo_over_first_order": {k: clean(v) for k, v in self.agreement().items()},
            "sigmas_mm": dict(self.sigmas_mm),
            **({"sigmas_pct": dict(self.sigmas_pct)} if self.sigmas_pct else {}),
            "offsets_mm": {k: v for k, v in self.offsets.items() if k not in changes},
            **({"rate_changes_pct": changes} if changes else {}),
            "maximum_at_ay_max": self.at_end,
            "linearisation_agrees_with_forward_model": self.agree,
            "notes": list(self.notes),
        }
        if self.samples is not None:
            doc.update(monte_carlo_failed_samples=self.failed_samples, seed=self.seed)
        return doc

    def table(self) -> str:
        """A text table: nominal, first-order sigma, top coordinate, and the Monte Carlo columns."""
        from suspopt.core.units import unit_of

        mc = bool(self.monte_carlo)
        w = max(28, *(len(k) + 2 for k in self.first_order))
        head = f"{'quantity':<{w}s}{'nominal':>12s}{'sigma (1st)':>13s}  {'unit':<9s}{'largest share':<26s}"
        if mc:
            head += f"{'MC mean':>12s}{'MC sigma':>12s}{'ratio':>8s}"
        lines = [head]
        ratio = self.agreement()
        for name in self.first_order:
            fo = self.first_order[name]
            top = max(fo["contributions"].items(), key=lambda kv: kv[1]) if fo["sigma"] > 0 else None
            share = f"{top[0]} {100 * top[1]:.1f} %" if top else "-"
            nom = self.nominal[name]
            line = f"{name:<{w}s}{_num(nom):>12s}{_num(fo['sigma']):>13s}  {unit_of(name):<9s}{share:<26s}"
            if mc:
                r = self.monte_carlo[name]
                q = ratio[name]
                line += f"{_num(r['mean']):>12s}{_num(r['sigma']):>12s}{'-' if q is None else f'{q:.3f}':>8s}"
            lines.append(line)
        return "\n".join(lines + [f"note: {n}" for n in self.notes])


def angle_notes(suspension: str) -> list[str]:
    """Why camber and toe scatter (or do not) on this corner type: one line."""
    spec = corners.get(suspension)
    if spec.static_angles:
        return [
            f"camber_deg and toe_deg: static camber and toe of a {spec.label} problem are inputs "
            "([wheel] table), not results of the points, so their scatter is 0 by construction"
        ]
    followers = ", ".join(f"{p} carries {', '.join(f)}" for p, f in spec.moves_with.items())
    return [
        f"camber_deg and toe_deg of a {spec.label} come from its points (the spin axis), so they scatter "
        f"with them{f' ({followers}, so only the others turn the wheel)' if followers else ''}"
    ]


def _num(v) -> str:
    return "-" if v is None or not math.isfinite(v) else f"{v:.4f}"


def tolerance(problem, sigmas, *, offsets: dict | None = None, monte_carlo: int = 0, seed: int = 0,
              convention: str = "iso", scheduler=None,
              progress: bool = False) -> ToleranceResult:  # fmt: skip
    """First-order (and optionally Monte Carlo) scatter of every design factor and SPP.

    Parameters
    ----------
    problem : Problem
    sigmas : float, dict or Tolerances
        One standard deviation per hardpoint coordinate [mm]: a number for every coordinate, a
        dict in the form of a tolerances file's ``[tolerances]`` table, or :func:`load_tolerances`.
    offsets : dict, optional
        The design analysed, as offsets from the problem's hardpoints [mm].
    monte_carlo : int
        Number of normal samples run through the sweep engine (0: first order only).
    seed : int
        Seed of the Monte Carlo samples.
    scheduler : str or distributed.Client, optional
        Run the Monte Carlo samples on a Dask cluster (``"local:N"``, ``"tcp://host:8786"`` or a
        client), as ``suspopt.sweep(..., scheduler=...)`` does; the samples are the same.
    progress : bool
        A progress bar of the local Monte Carlo samples when stderr is a terminal.
    """
    check_monte_carlo("monte_carlo", monte_carlo)
    check_int("seed", seed, 0)  # numpy's generators take no negative seed
    tol = as_tolerances(sigmas, problem)
    offsets = dict(offsets or {})
    car = problem.load_case.kind == "vehicle"
    if car and scheduler is not None:
        raise ProblemError(
            "scheduler: a whole car's Monte Carlo runs here, one sample after the other (as its "
            "sweeps do); leave the scheduler out"
        )
    lin = linearise(problem, offsets, convention)
    result = ToleranceResult(
        lin.nominal, first_order(lin, tol), {}, dict(tol.sigmas_mm), lin.at_end, lin.agree,
        lin.jacobian_per_mm, offsets, seed=seed, notes=angle_notes(problem.suspension) + (
            ["grip_limit_mps2: found by search, not by an equation of the graph: no first-order sigma "
             "(the Monte Carlo gives its scatter)"] if car else []),
        sigmas_pct=dict(tol.sigmas_pct),
    )  # fmt: skip
    _add_weave_values(problem, offsets, tol, result)
    if monte_carlo >= 2:
        design, samples = monte_carlo_samples(problem, offsets, tol, monte_carlo, seed)
        if scheduler is None:
            rows = evaluate_offsets(design, samples, convention, progress=progress)
        else:
            from suspopt.studies.sweep.dask import evaluate_offsets_on

            rows = evaluate_offsets_on(
                scheduler, design, samples.reset_index(drop=True), convention=convention
            )
        result.samples = rows
        result.failed_samples = int((~rows["converged"].to_numpy(bool)).sum())
        result.monte_carlo = monte_carlo_stats(rows, list(lin.nominal))
    return result


def _add_weave_values(problem, offsets: dict, tol: Tolerances, result: ToleranceResult) -> None:
    """With a steering system: the weave's values join the nominal values and the first order,
    from the Jacobian of their closed forms (checked against the numeric loop): the axle's from its
    engine, the whole car's from :meth:`VehicleTargetModel.characteristic_expressions
    <suspopt.model.vehicle_targets.VehicleTargetModel.characteristic_expressions>`."""
    from suspopt.model.weave import (
        AXLE_CHARACTERISTIC,
        CHARACTERISTIC,
        G,
        chain_for,
        characteristic_expressions,
        weave,
    )

    chain = chain_for(problem)
    if chain is None:
        return
    hp0 = problem.design_vector(offsets)
    loop = weave(problem, hp0).values
    guess = G * (loop["ay_at_0Nm_g"] or 0.0)
    if problem.load_case.kind == "vehicle":
        from suspopt.model.vehicle_targets import target_model_for

        model = target_model_for(problem)
        names = [k for k in CHARACTERISTIC if loop[k] is not None]
        hp = m.msym("hp", model.n_hp)
        q = model.characteristic_expressions(chain, hp, names, guess)
    else:
        engine = engine_for(problem)
        names = [k for k in AXLE_CHARACTERISTIC if loop[k] is not None]
        hp = m.msym("hp", engine.graph.n_hp)
        q = characteristic_expressions(engine, chain, hp, names, guess)
    column = m.vertcat(*q.values())
    values, jac = m.Function("weave_chain", [hp], [column, m.jacobian(column, hp)])(hp0)
    values = m.to_numpy(values).ravel()
    frame = pd.DataFrame(problem.per_variable(m.to_numpy(jac)), index=names,
                         columns=list(problem.variable_names()))  # fmt: skip
    nominal = {name: loop[name] for name in names}
    result.nominal |= nominal
    result.first_order |= first_order(Linearisation(nominal, frame, False, True), tol)
    for i, name in enumerate(names):
        result.agree &= bool(abs(values[i] - loop[name]) <= AGREE_REL_TOL * max(abs(loop[name]), 1.0))


# ----------------------------------------------------------------------------------------------
# outputs


def tornado_figure(result: ToleranceResult, path, quantity: str = TORNADO) -> Path:
    """Tornado chart: the first-order change of ``quantity`` when one coordinate moves by +-1 sigma.

    One bar pair per coordinate, the largest on top, labelled with its share of the variance;
    coordinates beyond TORNADO_BARS are left out (their summed share is in the title).
    """
    from suspopt.figures.tolerance import tornado_figure as draw

    fo = result.first_order[quantity]
    jac = result.jacobian_per_mm.loc[quantity]
    sigmas = {**result.sigmas_mm, **result.sigmas_pct}
    delta = {k: float(jac[k]) * s for k, s in sigmas.items()}  # change at +1 sigma
    items = sorted(
        (kv for kv in fo["contributions"].items() if kv[1] > 0), key=lambda kv: kv[1], reverse=True
    )
    shown, rest = items[:TORNADO_BARS], sum(v for _, v in items[TORNADO_BARS:])
    return draw(
        path, [k for k, _ in shown], [v for _, v in shown], [delta[k] for k, _ in shown],
        quantity=quantity, nominal=result.nominal[quantity], sigma=fo["sigma"],
        left_out=len(items) - len(shown), left_out_share=rest,
    )  # fmt: skip


def write_outputs(result: ToleranceResult, out_dir) -> list:
    """DIR/tolerance.json and DIR/tornado.png."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(json.dumps(result.to_dict(), indent=2, allow_nan=False), out / "tolerance.json")
    return [out / "tolerance.json", tornado_figure(result, out / "tornado.png")]
