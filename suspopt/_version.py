"""The package version and the version of the model's results.

``__version__`` is the package's one version (``pyproject.toml`` reads it from here).

``MODEL_VERSION`` names the numbers the model computes, not the code that computes them. Bump it
in the same commit as any change that alters a result (a value in a sweep table or a curve, a
convergence flag, a column's name or type), and only then: a sweep's ``plan.json`` and every
chunk it writes carry it, and ``sweep(..., resume=True)`` reuses nothing written under another
value, so a resumed sweep never mixes rows of two models. Refactorings that leave every result
equal to the last digit keep it.

History: "1" the first sweeps (no version recorded); "2" curves with a per-point ``converged``
column and NaN at every point that failed; "3" corners that are no mechanism flagged before
solving, and a peak inside the last grid interval located there instead of at ay_max; "4" a
double wishbone's wheel-centre offset carries its spindle (static camber and toe held), the
kinematic roll centre from the wheel's material point at the contact patch, Lotus' turning
radius (the outer wheel's as ``turning_radius_outer_mm``), a ``centring`` column and designs that
are not centring at any ay failed, and the plausibility bounds of the mechanism checks.
"""

__version__ = "0.1.0"
MODEL_VERSION = "4"
