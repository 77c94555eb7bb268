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
from suspopt.corners.hardpoints import flat_m, offset_index
from suspopt.model.performance import CURVE_COLUMNS, PERFORMANCE, forward_values

CURVE_KEEP = ("ay_mps2", "slip_deg", "rack_force_N", "travel_inner_mm", "travel_outer_mm")


def hardpoint_rows(problem, offsets: pd.DataFrame) -> np.ndarray:
    """The flat hardpoint vectors [m] of the problem moved by each row of offsets [mm]."""
    hp = np.repeat(flat_m(problem.hardpoints_mm)[None, :], len(offsets), axis=0)
    for name in offsets.columns:
        if name != "phase":
            hp[:, offset_index(name)] += offsets[name].to_numpy() * 1e-3
    return hp


def evaluate_chunk(engine, problem, offsets: pd.DataFrame, convention: str):
    """Rows and long-format curves of one chunk of configurations (pure: no files).

    A curve point's ``converged`` is true where its own solve closed and its configuration
    converged: every point of a failed configuration is flagged, and the values of a point whose
    own solve failed are NaN.
    """
    values, batch = forward_values(engine, hardpoint_rows(problem, offsets), convention)
    rows = offsets.copy()
    for j, name in enumerate(DESIGN_FACTORS):
        rows[name] = values[:, j]
    for j, name in enumerate(PERFORMANCE):  # failed rows are NaN there, so <NA> (null) here
        rows[name] = pd.array(batch.performance[:, j], dtype="Float64")
    rows["converged"] = batch.converged
    rows["error"] = batch.errors
    n, k, _ = batch.curves.shape
    curves = pd.DataFrame({"config_id": np.repeat(offsets.index.to_numpy(), k)})
    for name in CURVE_KEEP:
        curves[name] = batch.curves[:, :, CURVE_COLUMNS.index(name)].ravel()
    curves["converged"] = (batch.point_ok & batch.converged[:, None]).ravel()
    return rows, curves
