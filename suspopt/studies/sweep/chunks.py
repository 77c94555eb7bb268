"""One chunk of a sweep: offsets in, rows and long-format curves out (pure: no files).

The local executor (:mod:`suspopt.studies.sweep.local`), the Dask worker
(:mod:`suspopt.studies.sweep.dask_worker`) and the Monte Carlo of :mod:`suspopt.studies.tolerance`
all evaluate configurations through :func:`evaluate_chunk`, so a chunk is the same whoever
computes it.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from suspopt.core.geometry import DESIGN_FACTORS
from suspopt.corners.hardpoints import offset_column, parse_rate_name
from suspopt.model.performance import CURVE_COLUMNS, NOT_CENTRING, PERFORMANCE, forward_values
from suspopt.model.vehicle_batch import curve_names, evaluate_vehicle_batch, vehicle_performance_names
from suspopt.model.weave import AXLE_CHARACTERISTIC, CHARACTERISTIC, chain_for, characteristic_performance

CURVE_KEEP = ("ay_mps2", "slip_deg", "rack_force_N", "travel_inner_mm", "travel_outer_mm")


def is_vehicle(problem) -> bool:
    """Whether ``problem`` is a whole-car one (``[load_case] type = "vehicle"``)."""
    return problem.load_case.kind == "vehicle"


def weave_names(problem) -> tuple:
    """The weave's characteristic values a row carries, as :func:`~suspopt.model.evaluate.evaluate`
    reports them: none without a steering system, the axle's (no pinion angle) or all of the car's."""
    if chain_for(problem) is None:
        return ()
    return CHARACTERISTIC if is_vehicle(problem) else AXLE_CHARACTERISTIC


def layout(problem) -> tuple[tuple, tuple, int]:
    """A chunk's performance columns, curve columns and curve points per configuration: the
    axle's, or the whole car's (its performance and every output of its graph), each followed by
    the weave's values (:func:`weave_names`)."""
    if is_vehicle(problem):
        performance = (*vehicle_performance_names(), *weave_names(problem))
        return performance, curve_names(problem), problem.load_case.ay_points
    return (*PERFORMANCE, *weave_names(problem)), CURVE_KEEP, len(problem.ay_grid_mps2)


def hardpoint_rows(problem, offsets: pd.DataFrame) -> np.ndarray:
    """The design vectors (:meth:`~suspopt.io.problem.Problem.design_vector`) of the problem moved
    by each row of offsets [mm] (an offset moves its point's followers too:
    :func:`~suspopt.corners.hardpoints.offset_column`) and bushing rate changes [%] (the Monte
    Carlo of rate tolerances; a sweep refuses rates as factors)."""
    hp = np.repeat(problem.design_vector()[None, :], len(offsets), axis=0)
    for name in offsets.columns:
        if name == "phase":
            continue
        if parse_rate_name(name) is not None:
            hp += np.outer(offsets[name].to_numpy(), problem.design_column(name))
        else:
            column = offset_column(name)
            hp[:, : len(column)] += np.outer(offsets[name].to_numpy() * 1e-3, column)
    return hp


def rate_failures(problem, hp: np.ndarray) -> dict:
    """{row: why} of the rows of design vectors that are no design: a bushing rate's factor <= 0 (a
    sample of a rate tolerance beyond -100 %: a rate of zero or below, whose solve may still close
    on a number)."""
    names = problem.rate_names()
    if not names:
        return {}
    factors = hp[:, -len(names):]
    return {
        int(i): "; ".join(f"{k}: a change of {100 * (f - 1):.4g} % takes the rate to or below zero"
                          for k, f in zip(names, factors[i], strict=True) if f <= 0)
        for i in np.flatnonzero((factors <= 0).any(axis=1))
    }  # fmt: skip


def centring_counts(result: pd.DataFrame) -> dict:
    """The manifest's counts of designs that are not centring: those that failed for it (the rack
    force negative at every ay) and the converged ones whose force turns negative at high ay."""
    if "centring" not in result:  # a table written before the column existed
        return {}
    negative = result["centring"].eq(False).fillna(False).to_numpy(bool)
    ok = result["converged"].to_numpy(bool)
    return {
        "not_centring": int((result["error"] == NOT_CENTRING).sum()),
        "converged_not_centring_at_every_ay": int((negative & ok).sum()),
    }


def add_weave_columns(problem, rows: pd.DataFrame, hp: np.ndarray, converged) -> None:
    """The weave's values (:func:`weave_names`) of each converged row of ``hp`` [m], computed as
    :func:`~suspopt.model.evaluate.evaluate` does (one small weave per configuration); <NA> where
    the configuration failed or a value is missing."""
    names = weave_names(problem)
    if not names:
        return
    values = np.full((len(hp), len(names)), np.nan)
    for i in np.flatnonzero(converged):
        got, _ = characteristic_performance(problem, hp[i])
        values[i] = [np.nan if got.get(k) is None else got[k] for k in names]
    values[~np.isfinite(values)] = np.nan  # evaluate reports a value that is not finite as None
    for j, name in enumerate(names):
        rows[name] = pd.array(values[:, j], dtype="Float64")


def evaluate_chunk(engine, problem, offsets: pd.DataFrame, convention: str):
    """Rows and long-format curves of one chunk of configurations (pure: no files).

    A curve point's ``converged`` is true where its own solve closed and its configuration
    converged: every point of a failed configuration is flagged, and the values of a point whose
    own solve failed are NaN.
    """
    hp = hardpoint_rows(problem, offsets)
    values, batch = forward_values(engine, hp, convention)
    columns = [(name, CURVE_COLUMNS.index(name)) for name in CURVE_KEEP]
    point_ok = batch.point_ok & batch.converged[:, None]
    return _frames(problem, offsets, hp, values, PERFORMANCE, batch, columns, point_ok)


def evaluate_vehicle_chunk(factors, problem, offsets: pd.DataFrame, convention: str):
    """:func:`evaluate_chunk` of a whole-car problem: the front corner's design factors (``factors``
    a :class:`~suspopt.model.vehicle_batch.FrontFactors`), the car's performance and its curves
    with every output of the whole-car graph."""
    hp = hardpoint_rows(problem, offsets)
    batch = evaluate_vehicle_batch(factors, problem, hp, convention)
    columns = [(name, j) for j, name in enumerate(curve_names(problem))]
    names = vehicle_performance_names()
    return _frames(problem, offsets, hp, batch.factors, names, batch, columns, batch.point_ok)


def _frames(problem, offsets, hp, factors, names, batch, columns, point_ok):
    """The rows and curves both chunks write from their batch: the design factors, the performance
    ``names``, the weave's values, centring, converged and error per row; the curve ``columns``
    ((name, index in the batch's curves), ...) per point with its ``point_ok``."""
    rows = offsets.copy()
    why = rate_failures(problem, hp)
    bad = np.zeros(len(hp), dtype=bool)
    bad[list(why)] = True
    converged = batch.converged & ~bad
    for j, name in enumerate(DESIGN_FACTORS):
        rows[name] = factors[:, j]
    for j, name in enumerate(names):  # failed rows are NaN there, so <NA> (null) here
        rows[name] = pd.array(np.where(bad, np.nan, batch.performance[:, j]), dtype="Float64")
    add_weave_columns(problem, rows, hp, converged)
    # the rack force positive at every grid ay > 0; <NA> where the curve did not converge
    rows["centring"] = pd.array([None if b else c for b, c in zip(bad, batch.centring, strict=True)],
                                dtype="boolean")  # fmt: skip
    rows["converged"] = converged
    rows["error"] = [why.get(i, e) for i, e in enumerate(batch.errors)]
    point_ok = point_ok & ~bad[:, None]
    k = batch.curves.shape[1]
    curves = pd.DataFrame({"config_id": np.repeat(offsets.index.to_numpy(), k)})
    for name, j in columns:
        curves[name] = batch.curves[:, :, j].ravel()
    curves["converged"] = point_ok.ravel()
    return rows, curves
