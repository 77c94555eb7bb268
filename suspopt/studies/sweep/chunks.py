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
from suspopt.corners.hardpoints import flat_m, offset_column
from suspopt.model.performance import CURVE_COLUMNS, NOT_CENTRING, PERFORMANCE, forward_values

CURVE_KEEP = ("ay_mps2", "slip_deg", "rack_force_N", "travel_inner_mm", "travel_outer_mm")


def hardpoint_rows(problem, offsets: pd.DataFrame) -> np.ndarray:
    """The flat hardpoint vectors [m] of the problem moved by each row of offsets [mm] (an offset
    moves its point's followers too: :func:`~suspopt.corners.hardpoints.offset_column`)."""
    hp = np.repeat(flat_m(problem.hardpoints_mm)[None, :], len(offsets), axis=0)
    for name in offsets.columns:
        if name != "phase":
            hp += np.outer(offsets[name].to_numpy() * 1e-3, offset_column(name))
    return hp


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
    # the rack force positive at every grid ay > 0; <NA> where the curve did not converge
    rows["centring"] = pd.array(list(batch.centring), dtype="boolean")
    rows["converged"] = batch.converged
    rows["error"] = batch.errors
    n, k, _ = batch.curves.shape
    curves = pd.DataFrame({"config_id": np.repeat(offsets.index.to_numpy(), k)})
    for name in CURVE_KEEP:
        curves[name] = batch.curves[:, :, CURVE_COLUMNS.index(name)].ravel()
    curves["converged"] = (batch.point_ok & batch.converged[:, None]).ravel()
    return rows, curves
