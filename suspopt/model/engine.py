"""Batch evaluation of many configurations on one problem's graph.

An :class:`Engine` owns the :class:`~suspopt.model.axle.AxleGraph` of a problem and calls its
functions on whole batches (CasADi ``map`` over columns, threaded with an explicit thread
count). Everything above this module passes arrays of hardpoint vectors and gets arrays back.
"""

from __future__ import annotations

import logging
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from suspopt.core import maths as m
from suspopt.core.geometry import CONVENTIONS
from suspopt.model.axle import ACCEPT_M, MAX_CONDITION, POINT, AxleGraph, design_factor_expressions

log = logging.getLogger("suspopt")
MAX_THREADS = 8  # more threads than this gain nothing on the graph's batch sizes
_ENGINES: dict = {}


def cache_dir() -> Path:
    """Where compiled graphs are kept: ``$SUSPOPT_CACHE`` or ``~/.cache/suspopt``."""
    return Path(os.environ.get("SUSPOPT_CACHE", Path.home() / ".cache" / "suspopt"))


def default_threads() -> int:
    return max(1, min(os.cpu_count() or 1, MAX_THREADS))


def engine_for(problem, compiled: bool = False) -> Engine:
    """The (cached) engine of a problem; hardpoints are graph inputs, so they are not in the key."""
    key = (compiled, problem.model_key())
    if key not in _ENGINES:
        _ENGINES[key] = Engine(problem, compiled=compiled)
    return _ENGINES[key]


@dataclass
class PointBatch:
    """Outputs of the axle at (configuration, ay) pairs: ``values[i]`` follows the POINT layout."""

    values: np.ndarray
    ok: np.ndarray

    def column(self, name: str) -> np.ndarray:
        return self.values[:, POINT.index(name)]


@dataclass
class SlopeBatch:
    """Rack force, dF/day and slip at (configuration, ay) pairs, with the ok flag."""

    force_N: np.ndarray
    slope_N_per_mps2: np.ndarray
    slip_deg: np.ndarray
    ok: np.ndarray


class Engine:
    """Evaluates the axle graph of one problem on batches of hardpoint vectors [m].

    With ``compiled=True`` the graph is generated as C, compiled once per model into
    :func:`cache_dir` and loaded from there (several times faster than CasADi's virtual machine);
    without a C compiler it falls back to the virtual machine.
    """

    def __init__(self, problem, threads: int | None = None, compiled: bool = False):
        self.problem = problem
        self.graph = AxleGraph(problem)
        self.slip = problem.load_case.start_table(problem.vehicle, problem.tyre, problem.source)
        self.threads = threads or default_threads()
        self._maps: dict = {}
        factors = [
            m.Function(f"factors_{c}", [self.graph.hp], [design_factor_expressions(self.graph, c)])
            for c in CONVENTIONS
        ]
        # the symbolic ones stay available for graphs built on top (the inverse design's NLP)
        self.factor_functions = dict(zip(CONVENTIONS, factors, strict=True))
        fns = [self.graph.point, self.graph.max_condition, *factors]
        self.compiled = False
        if compiled:
            # the slope function is 3x the point's code: at -Og it compiles in 1.0 s against
            # 1.8 s at -O1 and runs 2.2x faster than at -O0 (0.64 s), bit for bit the same
            loaded = m.compile_functions(fns, cache_dir(), flags_for={"axle_slope": ("-Og",)})
            if loaded is None:
                log.warning("no C compiler found: running the graph in CasADi's virtual machine")
            else:
                fns, self.compiled = loaded, True
        self._point, self._slope = fns[0], fns[1]
        self._factors = dict(zip(CONVENTIONS, fns[2:], strict=True))

    def _mapped(self, key: str, fn, n: int):
        threads = min(self.threads, n)
        if (key, n, threads) not in self._maps:
            mapped = fn.map(n, "thread", threads) if threads > 1 else fn.map(n)
            self._maps[(key, n, threads)] = mapped
        return self._maps[(key, n, threads)]

    def _call(self, key: str, fn, *columns) -> np.ndarray:
        """Call ``fn`` on the columns; batches are padded to a power of two (few maps to keep)."""
        n = columns[0].shape[1]
        size = 1 << max(0, (n - 1).bit_length())
        if size != n:
            columns = [np.hstack([c, np.repeat(c[:, :1], size - n, axis=1)]) for c in columns]
        out = self._mapped(key, fn, size)(*columns)
        return m.to_numpy(out).T[:n]

    def points(self, hp: np.ndarray, ay: np.ndarray) -> PointBatch:
        """Axle outputs at rows of ``hp`` (k, n_hp) and lateral accelerations ``ay`` (k,)."""
        ay = np.asarray(ay, dtype=float)
        alpha0 = self.slip.start(ay)
        vals = self._call("point", self._point, hp.T, ay[None, :], alpha0[None, :])
        col = {k: vals[:, POINT.index(k)] for k in ("residual", "strut_inner_mm", "strut_outer_mm")}
        struts_ok = (col["strut_inner_mm"] > 0) & (col["strut_outer_mm"] > 0)
        return PointBatch(vals, np.isfinite(vals).all(axis=1) & (col["residual"] <= ACCEPT_M) & struts_ok)

    def slopes(self, hp: np.ndarray, ay: np.ndarray) -> SlopeBatch:
        """Rack force, its derivative in ay by AD, and the ok flag, at (hp row, ay) pairs."""
        ay = np.asarray(ay, dtype=float)
        alpha0 = self.slip.start(ay)
        vals = self._call("slope", self._slope, hp.T, ay[None, :], alpha0[None, :])
        col = {k: vals[:, MAX_CONDITION.index(k)] for k in MAX_CONDITION}
        ok = np.isfinite(vals).all(axis=1) & (col["residual"] <= ACCEPT_M)
        return SlopeBatch(col["rack_force_N"], col["slope_N_per_mps2"], col["slip_deg"], ok)

    def design_factors(self, hp: np.ndarray, convention: str = "iso") -> np.ndarray:
        """Design factors (n, len(DESIGN_FACTORS)) in mm and degrees."""
        return self._call(f"factors_{convention}", self._factors[convention], hp.T)
