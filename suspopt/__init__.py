"""suspopt: McPherson front-suspension design on one CasADi graph.

The pipeline, one module each:

- :mod:`suspopt.problem`      problem files -> frozen, validated dataclasses
- :mod:`suspopt.hardpoints`   hardpoint names and offsets
- :mod:`suspopt.geometry`     design factors (pure functions, any suspension type)
- :mod:`suspopt.kinematics`   knuckle-pose closure equations of a McPherson corner
- :mod:`suspopt.tyre`         Pacejka '87 lateral force and aligning moment
- :mod:`suspopt.loadcase`     steady-turn roll, load transfer and slip angle
- :mod:`suspopt.axle`         the CasADi graph: roll -> travel -> loads -> rack force
- :mod:`suspopt.engine`       batched (mapped, threaded) calls of the graph
- :mod:`suspopt.performance`  steering performance parameters from the curve
- :mod:`suspopt.evaluate`     one configuration, as a result object
- :mod:`suspopt.travel`       kinematic curves over wheel travel
- :mod:`suspopt.designs`      designs of experiments over hardpoint offsets
- :mod:`suspopt.sweeps`       chunked, resumable forward sweeps to disk
- :mod:`suspopt.inverse`      inverse design with IPOPT on the same graph
- :mod:`suspopt.regression`   the thesis' polynomial models, elimination, VIF, CV R²
- :mod:`suspopt.sensitivity`  exact local (AD) and global (Sobol) sensitivities
- :mod:`suspopt.analysis`     the statistical study of a sweep; :mod:`suspopt.report` writes it
- :mod:`suspopt.cli`          the command line

CasADi is imported only by :mod:`suspopt.maths`, the wall the model code is written against.
"""

from .analysis import Analysis, analyze
from .errors import ProblemError
from .evaluate import Result, evaluate, performance_function
from .geometry import DESIGN_FACTORS, design_factors
from .inverse import InverseResult, inverse, load_targets
from .performance import PERFORMANCE
from .problem import Problem, load_problem
from .sweeps import sweep
from .travel import travel_curves

__all__ = [
    "DESIGN_FACTORS", "PERFORMANCE", "Analysis", "InverseResult", "Problem",
    "ProblemError", "Result", "analyze", "design_factors", "evaluate", "inverse", "load_problem",
    "load_targets", "performance_function", "sweep", "travel_curves",
]  # fmt: skip
__version__ = "0.1.0"
