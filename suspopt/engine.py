"""Batch evaluation of many configurations on one problem's graph.

An :class:`Engine` owns the :class:`~suspopt.axle.AxleGraph` of a problem and calls its
functions on whole batches (CasADi ``map`` over columns, threaded with an explicit thread
count). Everything above this module passes arrays of hardpoint vectors and gets arrays back.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from . import maths as m
from .axle import ACCEPT_M, POINT_OUTPUTS, AxleGraph, design_factor_expressions
from .geometry import CONVENTIONS, DESIGN_FACTORS
from .loadcase import SlipTable

_RESIDUAL = POINT_OUTPUTS.index("residual")


def default_threads() -> int:
    return max(1, min(os.cpu_count() or 1, 8))


@dataclass
class PointBatch:
    """Outputs of the axle at (configuration, ay) pairs: ``values[i]`` follows POINT_OUTPUTS."""

    values: np.ndarray
    ok: np.ndarray

    def column(self, name: str) -> np.ndarray:
        return self.values[:, POINT_OUTPUTS.index(name)]


class Engine:
    """Evaluates the axle graph of one problem on batches of hardpoint vectors [m]."""

    def __init__(self, problem, threads: int | None = None):
        self.problem = problem
        self.graph = AxleGraph(problem)
        self.slip = SlipTable.build(problem)
        self.threads = threads or default_threads()
        self._maps: dict = {}
        self._factors = {
            c: m.Function(
                f"factors_{c}", [self.graph.hp], [design_factor_expressions(self.graph, c)]
            )
            for c in CONVENTIONS
        }

    def _mapped(self, key: str, fn, n: int):
        if (key, n) not in self._maps:
            mode = "thread" if n > 1 and self.threads > 1 else "serial"
            self._maps[(key, n)] = fn.map(n, mode, self.threads) if mode == "thread" else fn.map(n)
        return self._maps[(key, n)]

    def _call(self, key: str, fn, *columns) -> np.ndarray:
        n = columns[0].shape[1]
        out = self._mapped(key, fn, n)(*columns)
        return m.to_numpy(out).T

    def points(self, hp: np.ndarray, ay: np.ndarray) -> PointBatch:
        """Axle outputs at rows of ``hp`` (k, 24) and lateral accelerations ``ay`` (k,)."""
        ay = np.asarray(ay, dtype=float)
        alpha0 = self.slip.start(ay)
        vals = self._call("point", self.graph.point, hp.T, ay[None, :], alpha0[None, :])
        residual = vals[:, _RESIDUAL]
        struts = vals[
            :, [POINT_OUTPUTS.index("strut_inner_mm"), POINT_OUTPUTS.index("strut_outer_mm")]
        ]
        ok = np.isfinite(vals).all(axis=1) & (residual <= ACCEPT_M) & (struts > 0).all(axis=1)
        return PointBatch(vals, ok)

    def slopes(self, hp: np.ndarray, ay: np.ndarray):
        """Rack force, its derivative in ay by AD, and the ok flag, at (hp row, ay) pairs."""
        ay = np.asarray(ay, dtype=float)
        alpha0 = self.slip.start(ay)
        vals = self._call("slope", self.graph.point_slope, hp.T, ay[None, :], alpha0[None, :])
        ok = np.isfinite(vals).all(axis=1) & (vals[:, 2] <= ACCEPT_M)
        return vals[:, 0], vals[:, 1], ok

    def design_factors(self, hp: np.ndarray, convention: str = "iso") -> np.ndarray:
        """Design factors (n, len(DESIGN_FACTORS)) in mm and degrees."""
        return self._call(f"factors_{convention}", self._factors[convention], hp.T)

    @property
    def factor_names(self):
        return DESIGN_FACTORS
