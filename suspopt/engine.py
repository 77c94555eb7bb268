"""Batch evaluation of many configurations on one problem's graph.

An :class:`Engine` owns the :class:`~suspopt.axle.AxleGraph` of a problem and calls its
functions on whole batches (CasADi ``map`` over columns, threaded with an explicit thread
count). Everything above this module passes arrays of hardpoint vectors and gets arrays back.
"""

from __future__ import annotations

import logging
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import maths as m
from .axle import ACCEPT_M, POINT_OUTPUTS, AxleGraph, design_factor_expressions
from .geometry import CONVENTIONS
from .loadcase import SlipTable

_RESIDUAL = POINT_OUTPUTS.index("residual")
log = logging.getLogger("suspopt")


def cache_dir() -> Path:
    """Where compiled graphs are kept: ``$SUSPOPT_CACHE`` or ``~/.cache/suspopt``."""
    return Path(os.environ.get("SUSPOPT_CACHE", Path.home() / ".cache" / "suspopt"))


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
    """Evaluates the axle graph of one problem on batches of hardpoint vectors [m].

    With ``compiled=True`` the graph is generated as C, compiled once per model into
    :func:`cache_dir` and loaded from there (several times faster than CasADi's virtual machine);
    without a C compiler it falls back to the virtual machine.
    """

    def __init__(self, problem, threads: int | None = None, compiled: bool = False):
        self.problem = problem
        self.graph = AxleGraph(problem)
        self.slip = SlipTable.build(problem)
        self.threads = threads or default_threads()
        self._maps: dict = {}
        factors = [
            m.Function(f"factors_{c}", [self.graph.hp], [design_factor_expressions(self.graph, c)])
            for c in CONVENTIONS
        ]
        # the symbolic ones stay available for graphs built on top (the inverse design's NLP)
        self.factor_functions = dict(zip(CONVENTIONS, factors, strict=True))
        fns = [self.graph.point, self.graph.point_slope, *factors]
        self.compiled = False
        if compiled:
            # the slope function is 3x the point's code and called a third as often: -O0 halves
            # its compile time for a small cost in run time
            loaded = m.compile_functions(fns, cache_dir(), flags_for={"axle_slope": ("-O0",)})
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
        """Axle outputs at rows of ``hp`` (k, 24) and lateral accelerations ``ay`` (k,)."""
        ay = np.asarray(ay, dtype=float)
        alpha0 = self.slip.start(ay)
        vals = self._call("point", self._point, hp.T, ay[None, :], alpha0[None, :])
        residual = vals[:, _RESIDUAL]
        struts = vals[:, [POINT_OUTPUTS.index("strut_inner_mm"), POINT_OUTPUTS.index("strut_outer_mm")]]
        ok = np.isfinite(vals).all(axis=1) & (residual <= ACCEPT_M) & (struts > 0).all(axis=1)
        return PointBatch(vals, ok)

    def slopes(self, hp: np.ndarray, ay: np.ndarray):
        """Rack force, its derivative in ay by AD, and the ok flag, at (hp row, ay) pairs."""
        ay = np.asarray(ay, dtype=float)
        alpha0 = self.slip.start(ay)
        vals = self._call("slope", self._slope, hp.T, ay[None, :], alpha0[None, :])
        ok = np.isfinite(vals).all(axis=1) & (vals[:, 2] <= ACCEPT_M)
        return vals[:, 0], vals[:, 1], ok

    def design_factors(self, hp: np.ndarray, convention: str = "iso") -> np.ndarray:
        """Design factors (n, len(DESIGN_FACTORS)) in mm and degrees."""
        return self._call(f"factors_{convention}", self._factors[convention], hp.T)


def rate_expressions(engine: Engine, hp) -> dict:
    """On-centre and drop rates of configuration ``hp`` (symbolic) under their names.

    Each is the change of rack force between the ends of its window, per m/s² and per degree of
    slip; the model is evaluated at the window ends themselves.
    """
    graph, win = engine.graph, engine.problem.performance
    rates = {}
    for label, (a0, a1) in (("on_centre", win.on_centre_window_mps2), ("drop", win.drop_window_mps2)):
        f0 = graph.point_expression(hp, a0, float(engine.slip.start(a0)))
        f1 = graph.point_expression(hp, a1, float(engine.slip.start(a1)))
        rates[f"{label}_rate_N_per_mps2"] = (f1[0] - f0[0]) / (a1 - a0)
        rates[f"{label}_rate_N_per_deg"] = (f1[0] - f0[0]) / (f1[2] - f0[2])
    return rates


def spp_function(engine: Engine):
    """The whole chain as one CasADi Function: (hp [24, m], ay guess) -> the PERFORMANCE values.

    The ay of the maximum is the root of dF/day = 0 found by a Newton rootfinder around the
    guess (a nested rootfinder: F itself contains the kinematic ones), so the function is
    differentiable in the hardpoints by the implicit function theorem and can be mapped over
    many configurations. A second output is |dF/day| at the returned ay [N per m/s²], to check.
    """
    from .performance import PERFORMANCE

    graph, problem = engine.graph, engine.problem
    hp, ay, guess = m.msym("hp", 24), m.msym("ay"), m.msym("ay0")
    slip_start = float(engine.slip.start(problem.ay_grid_mps2[1]))
    force = graph.point_expression(hp, ay, slip_start)[0]
    slope = m.Function("slope", [ay, hp], [m.jacobian(force, ay) / 1e3])
    ay_star = m.rootfinder("ay_star", slope, tol=1e-10, max_iter=50)(guess, hp)
    at_max = graph.point_expression(hp, ay_star, slip_start)
    values = {"max_rack_force_N": at_max[0], "slip_at_max_deg": at_max[2], "ay_at_max_mps2": ay_star}
    values.update(rate_expressions(engine, hp))
    residual = m.fabs(slope(ay_star, hp)) * 1e3
    return m.Function("spp", [hp, guess], [m.vertcat(*[values[k] for k in PERFORMANCE]), residual])
