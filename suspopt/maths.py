"""The one wall around CasADi.

Model code builds its expressions from the names here, so that it reads as plain vector maths
and works on CasADi symbols (SX/MX) and on plain numbers alike. Nothing outside this module and
:mod:`suspopt.graph` imports casadi.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

SX = ca.SX
MX = ca.MX
DM = ca.DM
Function = ca.Function

sin, cos, tan = ca.sin, ca.cos, ca.tan
asin, atan, atan2 = ca.asin, ca.atan, ca.atan2
sqrt, exp, fabs, sign = ca.sqrt, ca.exp, ca.fabs, ca.sign
fmax, fmin, if_else = ca.fmax, ca.fmin, ca.if_else
dot, cross = ca.dot, ca.cross
vertcat, horzcat, vec = ca.vertcat, ca.horzcat, ca.vec
jacobian, solve, substitute = ca.jacobian, ca.solve, ca.substitute
mmax, norm_inf = ca.mmax, ca.norm_inf


def sym(name: str, n: int = 1):
    """A column of ``n`` SX symbols."""
    return ca.SX.sym(name, n)


def msym(name: str, n: int = 1, m: int = 1):
    """An MX symbol of shape (n, m)."""
    return ca.MX.sym(name, n, m)


def norm(v):
    return ca.sqrt(ca.dot(v, v))


def unit(v):
    return v / norm(v)


def to_numpy(x) -> np.ndarray:
    """A CasADi value (or number) as a float ndarray of its dense shape."""
    return np.array(ca.DM(x).full(), dtype=float)


def to_float(x) -> float:
    return float(ca.DM(x))


def rootfinder(name: str, residual, *, tol: float, max_iter: int):
    """Newton rootfinder that can be code-generated (CasADi ``fast_newton``).

    ``fast_newton`` returns whatever its last iterate was when it fails (or NaN); callers must
    check the residual of every solution themselves.
    """
    opts = {"abstol": tol, "max_iter": max_iter, "error_on_fail": False}
    return ca.rootfinder(name, "fast_newton", residual, opts)
