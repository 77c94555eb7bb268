"""Whole-car configurations in a batch: the front corner's design factors and the car's curves.

The design factors are the axle engine's own functions of the front corner (compiled the same
way, so a whole-car sweep's factors equal an axle sweep's of the same corner to the last bit).
The whole car's curve continues along ay with Python control flow (:meth:`VehicleGraph.solve
<suspopt.model.vehicle.VehicleGraph.solve>`), so it is no mapped graph; but the configurations
are solved in lockstep (:func:`~suspopt.model.vehicle.vehicle_curves`): each round, the solves
that the configurations' continuations ask for next are solved together, every Newton iteration
of them one call of the compiled function mapped over them; the batch is split between threads,
each with a lockstep of its own (a compiled call releases the GIL).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from suspopt.core import maths as m
from suspopt.core.geometry import CONVENTIONS
from suspopt.corners.mechanism import mechanism_faults
from suspopt.model import vehicle
from suspopt.model.axle import AxleGraph, design_factor_expressions
from suspopt.model.engine import cache_dir, default_threads

log = logging.getLogger("suspopt")
_FACTORS: dict = {}


def vehicle_performance_names() -> tuple:
    """The performance of a whole-car evaluation, read when asked (the list may grow)."""
    return tuple(vehicle.VEHICLE_PERFORMANCE)


def curve_names(problem=None) -> tuple:
    """The columns of a whole car's curve point: its ay and every output of the graph, and with a
    steering system (``problem``'s) the pinion angle and the driver's torque; ``sw_angle_deg`` is
    then the driver's angle (the pinion's plus the torsion bar's twist)."""
    from suspopt.model.weave import chain_for

    driver = () if problem is None or chain_for(problem) is None else ("pinion_angle_deg", "sw_torque_Nm")
    return ("ay_mps2", *vehicle.OUTPUTS, *driver)


class FrontFactors:
    """The design factors of a whole-car problem's front corner, as :class:`~suspopt.model.engine.
    Engine` computes them for an axle problem of the same corner; ``functions``: convention ->
    Function hp -> factors (symbolic where not ``compiled``, for the optimisers' chains)."""

    def __init__(self, problem, compiled: bool = True):
        graph = AxleGraph(problem)
        fns = [m.Function(f"factors_{c}", [graph.hp], [design_factor_expressions(graph, c)])
               for c in CONVENTIONS]  # fmt: skip
        self.compiled = False
        if compiled:
            loaded = m.compile_functions(fns, cache_dir())
            if loaded is None:
                log.warning("no C compiler found: running the graph in CasADi's virtual machine")
            else:
                fns, self.compiled = loaded, True
        self.functions = dict(zip(CONVENTIONS, fns, strict=True))

    def __call__(self, hp: np.ndarray, convention: str) -> np.ndarray:
        """(n, len(DESIGN_FACTORS)) for the rows of ``hp`` [m]."""
        fn = self.functions[convention]
        return m.to_numpy(fn.map(len(hp))(hp.T)).T


def front_factors_for(problem, compiled: bool = True) -> FrontFactors:
    """The (cached) :class:`FrontFactors` of a problem's model."""
    key = (compiled, problem.model_key())
    if key not in _FACTORS:
        _FACTORS[key] = FrontFactors(problem, compiled)
    return _FACTORS[key]


@dataclass
class VehicleBatch:
    """n whole-car configurations: failed ones have NaN values and an error text."""

    factors: np.ndarray  # (n, len(DESIGN_FACTORS)), NaN where the corner is no mechanism
    performance: np.ndarray  # (n, len(vehicle_performance_names()))
    curves: np.ndarray  # (n, ay_points, len(curve_names()))
    point_ok: np.ndarray  # (n, ay_points): the point solved and its configuration converged
    converged: np.ndarray  # (n,)
    errors: list
    centring: list  # True / False, None where the curve did not converge


def evaluate_vehicle_batch(factors: FrontFactors, problem, hp: np.ndarray, convention: str,
                           threads: int | None = None) -> VehicleBatch:  # fmt: skip
    """Design factors and whole-car curves of the rows of ``hp`` [m] (front hardpoints), solved on
    ``threads`` threads (default: :func:`~suspopt.model.engine.default_threads`).

    A corner that is no mechanism is not solved (its fault is its error). A point whose own solve
    failed is NaN; ``point_ok`` also flags every point of a failed configuration."""
    from suspopt.model.evaluate import vehicle_outcome, vehicle_summary
    from suspopt.model.weave import chain_for

    names, columns = vehicle_performance_names(), curve_names(problem)
    n, k = len(hp), problem.load_case.ay_points
    values = factors(hp, convention)
    perf = np.full((n, len(names)), np.nan)
    curves = np.full((n, k, len(columns)), np.nan)
    point_ok = np.zeros((n, k), bool)
    converged = np.zeros(n, bool)
    errors, centring = [""] * n, [None] * n
    todo = []
    for i, fault in enumerate(mechanism_faults(hp, problem.suspension)):
        if fault:
            values[i] = np.nan
            errors[i] = fault
        else:
            todo.append(i)
    solved = vehicle.vehicle_curves(problem, hp[todo], max(1, min(threads or default_threads(), len(todo))))
    driver = chain_for(problem) is not None  # the driver's columns: the curve's table adds them
    for i, one in zip(todo, solved, strict=True):
        if len(one.ay_mps2) != k:  # only the grip probe's curve has another length: no grid reached
            error = vehicle_summary(one)[2]
            errors[i] = error or f"no grip limit found below {vehicle.GRIP_MAX_MPS2:g} m/s²"
            continue
        performance, converged[i], errors[i], centring[i] = vehicle_summary(one)
        if driver:  # ay_mps2, the outputs, the driver's, in one read (a column at a time cost 2 ms)
            block = vehicle_outcome(problem, hp[i], one).curve[list(columns)].to_numpy(float)
        else:
            block = np.column_stack([one.ay_mps2, *one.columns.values()])
        ok = one.converged  # a point whose own solve failed is NaN
        curves[i, :, 0] = block[:, 0]
        curves[i, :, 1:] = np.where(ok[:, None], block[:, 1:], np.nan)
        point_ok[i] = ok & converged[i]
        if converged[i]:
            perf[i] = [np.nan if performance.get(p) is None else performance[p] for p in names]
    return VehicleBatch(values, perf, curves, point_ok, converged, errors, centring)
