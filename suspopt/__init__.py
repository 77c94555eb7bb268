"""suspopt: front-suspension design (McPherson, double wishbone) on one CasADi graph.

The package is cut in layers; each imports only the layers below it (docs/architecture.md, checked
by the import contract in ``pyproject.toml``):

- :mod:`suspopt.cli`          the command line, one module per command
- :mod:`suspopt.report`       the analysis written as Markdown and HTML
- :mod:`suspopt.statistics`   the thesis' regression study of a sweep, and across types
- :mod:`suspopt.studies`      designs, sweeps (local or Dask), inverse design, Pareto, tolerances
- :mod:`suspopt.model`        the axle graph, the batched engine, SPPs, one configuration, Lotus sweeps
- :mod:`suspopt.io`           problem files and the files around them
- :mod:`suspopt.loadcases`    the load cases (a registry): today the front axle's steady turn
- :mod:`suspopt.corners`      the corner types (a registry): McPherson, double wishbone
- :mod:`suspopt.tyres`        the tyre models (a registry): Pacejka '87 tables, MF 6.1 files
- :mod:`suspopt.figures`      every figure, from arrays and tables
- :mod:`suspopt.core`         the CasADi wall (maths), design-factor geometry, units, validators

CasADi is imported only by :mod:`suspopt.core.maths`, the wall the model code is written against.

The public names below are loaded on first use (PEP 562), so ``import suspopt`` costs next to
nothing and a command imports only the modules it needs.
"""

from __future__ import annotations

import importlib as _importlib
from typing import TYPE_CHECKING as _TYPE_CHECKING

from suspopt._version import __version__ as __version__

# the module that defines them -> public names
_MODULES = {
    "statistics.analysis": ("Analysis", "analyze", "CrossType", "cross_type"),
    "errors": ("ProblemError", "ModelFailure", "SweepInterrupted"),
    "model.evaluate": ("Result", "evaluate", "performance_function"),
    "core.geometry": ("DESIGN_FACTORS", "design_factors"),
    "studies.optimise.inverse": ("InverseResult", "inverse"),
    "studies.optimise.targets": ("load_targets", "Targets"),
    "model.performance": ("PERFORMANCE",),
    "io.problem": ("Problem", "load_problem"),
    "studies.sweep.run": ("sweep",),
    "model.kinematic_sweeps": ("travel_curves", "steering_sweep", "roll_sweep"),
    "corners.hardpoints": ("flat_m",),
    "report.analysis": ("write_report",),
    "tyres.tir": ("read_tir", "TyreFile"),
    "studies.tolerance": ("tolerance", "load_tolerances", "ToleranceResult", "Tolerances"),
    "studies.optimise.pareto": ("pareto", "ParetoResult"),
}
_EXPORTS = {name: module for module, names in _MODULES.items() for name in names}

__all__ = [
    "DESIGN_FACTORS", "PERFORMANCE", "Analysis", "CrossType", "InverseResult", "ModelFailure", "ParetoResult",
    "Problem", "ProblemError", "Result", "SweepInterrupted", "Targets", "ToleranceResult", "Tolerances",
    "TyreFile", "analyze", "cross_type",
    "design_factors", "evaluate", "flat_m", "inverse", "load_problem", "load_targets",
    "load_tolerances", "pareto", "performance_function", "read_tir", "roll_sweep",
    "steering_sweep", "sweep", "tolerance", "travel_curves", "write_report",
]  # fmt: skip


def __getattr__(name: str):
    module = _EXPORTS.get(name)
    if module is None:
        return _submodule(name)
    value = getattr(_importlib.import_module(f"suspopt.{module}"), name)
    globals()[name] = value
    return value


def _submodule(name: str):
    """``suspopt.studies``, ``suspopt.version`` and the like, imported when first asked for."""
    missing = AttributeError(f"module {__name__!r} has no attribute {name!r}")
    if name.startswith("_"):
        raise missing
    try:
        return _importlib.import_module(f"{__name__}.{name}")
    except ModuleNotFoundError as exc:
        if exc.name != f"{__name__}.{name}":
            raise
        raise missing from None


def __dir__():
    return sorted({*globals(), *__all__})


if _TYPE_CHECKING:  # for type checkers and IDEs: the names as eager imports
    from suspopt.core.geometry import DESIGN_FACTORS, design_factors
    from suspopt.corners.hardpoints import flat_m
    from suspopt.errors import ModelFailure, ProblemError, SweepInterrupted
    from suspopt.io.problem import Problem, load_problem
    from suspopt.model.evaluate import Result, evaluate, performance_function
    from suspopt.model.kinematic_sweeps import roll_sweep, steering_sweep, travel_curves
    from suspopt.model.performance import PERFORMANCE
    from suspopt.report.analysis import write_report
    from suspopt.statistics.analysis import Analysis, CrossType, analyze, cross_type
    from suspopt.studies.optimise.inverse import InverseResult, inverse
    from suspopt.studies.optimise.pareto import ParetoResult, pareto
    from suspopt.studies.optimise.targets import Targets, load_targets
    from suspopt.studies.sweep.run import sweep
    from suspopt.studies.tolerance import ToleranceResult, Tolerances, load_tolerances, tolerance
    from suspopt.tyres.tir import TyreFile, read_tir
