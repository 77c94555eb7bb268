"""suspopt: front-suspension design (McPherson, double wishbone) on one CasADi graph.

The pipeline, one module each:

- :mod:`suspopt.problem`      problem files -> frozen, validated dataclasses
- :mod:`suspopt.hardpoints`   hardpoint names and offsets
- :mod:`suspopt.geometry`     design factors (pure functions, any suspension type)
- :mod:`suspopt.mechanism`    is the corner a mechanism at all (checked before solving)
- :mod:`suspopt.kinematics`   knuckle-pose closure equations of a McPherson corner; corner roles
- :mod:`suspopt.double_wishbone` upright-pose closure equations of a double wishbone
- :mod:`suspopt.tyre`         Pacejka '87 lateral force and aligning moment
- :mod:`suspopt.tir`          TNO/TYDEX .tir property files; :mod:`suspopt.mf61` the MF 6.1 model
- :mod:`suspopt.loadcase`     steady-turn roll, load transfer and slip angle
- :mod:`suspopt.axle`         the CasADi graph: roll -> travel -> loads -> rack force
- :mod:`suspopt.engine`       batched (mapped, threaded) calls of the graph
- :mod:`suspopt.performance`  steering performance parameters from the curve
- :mod:`suspopt.evaluate`     one configuration, as a result object
- :mod:`suspopt.travel`       bump, rack and roll sweeps as Lotus prints them
- :mod:`suspopt.designs`      designs of experiments over hardpoint offsets
- :mod:`suspopt.sweeps`       chunked, resumable forward sweeps to disk (:mod:`suspopt.version`)
- :mod:`suspopt.targets`      targets files: values, ranges, scatter limits, design space
- :mod:`suspopt.inverse`      inverse design with IPOPT on the same graph
- :mod:`suspopt.tolerance`    hardpoint scatter -> scatter of the factors and SPPs (first order, MC)
- :mod:`suspopt.pareto`       Pareto fronts between two SPPs or design factors
- :mod:`suspopt.regression`   the thesis' polynomial models, elimination, VIF, CV R²
- :mod:`suspopt.sensitivity`  exact local (AD) and global (Sobol) sensitivities
- :mod:`suspopt.analysis`     the statistical study of a sweep; :mod:`suspopt.report` writes it
- :mod:`suspopt.plots`        the figures; :mod:`suspopt.figure_process` draws a sweep's in a helper
- :mod:`suspopt.cli`          the command line

CasADi is imported only by :mod:`suspopt.maths`, the wall the model code is written against.

The public names below are loaded on first use (PEP 562), so ``import suspopt`` costs next to
nothing and a command imports only the modules it needs.
"""

from __future__ import annotations

import importlib as _importlib
import sys as _sys
import types as _types
from typing import TYPE_CHECKING as _TYPE_CHECKING

__version__ = "0.1.0"

# public name -> the module that defines it
_EXPORTS = {
    "Analysis": "analysis", "analyze": "analysis", "CrossType": "analysis", "cross_type": "analysis",
    "ProblemError": "errors",
    "Result": "evaluate", "evaluate": "evaluate", "performance_function": "evaluate",
    "DESIGN_FACTORS": "geometry", "design_factors": "geometry",
    "InverseResult": "inverse", "inverse": "inverse", "load_targets": "targets",
    "PERFORMANCE": "performance",
    "Problem": "problem", "load_problem": "problem",
    "sweep": "sweeps",
    "travel_curves": "travel", "steering_sweep": "travel", "roll_sweep": "travel",
    "flat_m": "hardpoints",
    "write_report": "report",
    "read_tir": "tir",
    "tolerance": "tolerance", "load_tolerances": "tolerance", "ToleranceResult": "tolerance",
    "pareto": "pareto", "ParetoResult": "pareto",
}  # fmt: skip

__all__ = [
    "DESIGN_FACTORS", "PERFORMANCE", "Analysis", "CrossType", "InverseResult", "ParetoResult",
    "Problem", "ProblemError", "Result", "ToleranceResult", "analyze", "cross_type",
    "design_factors", "evaluate", "flat_m", "inverse", "load_problem", "load_targets",
    "load_tolerances", "pareto", "performance_function", "read_tir", "roll_sweep",
    "steering_sweep", "sweep", "tolerance", "travel_curves", "write_report",
]  # fmt: skip


# functions named like the module that defines them: suspopt.evaluate is the function
_SHADOWED = {name for name, module in _EXPORTS.items() if name == module}


def __getattr__(name: str):
    module = _EXPORTS.get(name)
    if module is None:
        return _submodule(name)
    value = getattr(_importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def _submodule(name: str):
    """``suspopt.sweeps`` and the like: the eager imports of earlier versions made every submodule
    an attribute of the package, so one is imported when it is first asked for."""
    missing = AttributeError(f"module {__name__!r} has no attribute {name!r}")
    if name.startswith("__"):
        raise missing
    try:
        return _importlib.import_module(f".{name}", __name__)
    except ModuleNotFoundError as exc:
        if exc.name != f"{__name__}.{name}":
            raise
        raise missing from None


class _Package(_types.ModuleType):
    """The import system binds each submodule on its package when it first loads it; where a
    public function has its module's name (``evaluate``, ``inverse``) the function keeps the
    name, whoever imports that module first -- as the eager ``from .evaluate import evaluate``
    of earlier versions did."""

    def __setattr__(self, name, value):
        if name in _SHADOWED and isinstance(value, _types.ModuleType):
            value = getattr(value, name)
        super().__setattr__(name, value)


_sys.modules[__name__].__class__ = _Package


def __dir__():
    return sorted({*globals(), *__all__})


if _TYPE_CHECKING:  # for type checkers and IDEs: the names as eager imports
    from .analysis import Analysis, CrossType, analyze, cross_type
    from .errors import ProblemError
    from .evaluate import Result, evaluate, performance_function
    from .geometry import DESIGN_FACTORS, design_factors
    from .hardpoints import flat_m
    from .inverse import InverseResult, inverse
    from .pareto import ParetoResult, pareto
    from .performance import PERFORMANCE
    from .problem import Problem, load_problem
    from .report import write_report
    from .sweeps import sweep
    from .targets import load_targets
    from .tir import read_tir
    from .tolerance import ToleranceResult, load_tolerances, tolerance
    from .travel import roll_sweep, steering_sweep, travel_curves
