"""Pacejka '87 Magic Formula, pure slip, no shifts (thesis eq. 2.3-2.8, Table 2.2).

Units are the formula's own: vertical load Fz in kN, slip angle in degrees, lateral force in N
and aligning moment in N·m. The functions take an array namespace ``xp`` (numpy by default, or
:mod:`suspopt.maths` for CasADi symbols), so the same lines serve the graph and the tests.
"""

from __future__ import annotations

import numpy as np


def _magic(b, c, d, e, alpha_deg, xp):
    ba = b * alpha_deg
    return d * xp.sin(c * xp.atan(ba - e * (ba - xp.atan(ba))))


def lateral_force(fz_kn, alpha_deg, mf, xp=np):
    """Lateral force Fy [N] of a tyre at load ``fz_kn`` [kN] and slip ``alpha_deg`` [deg]."""
    a1, a2, a3, a4, a5, a6, a7, a8 = mf.coefficients
    c = mf.shape_factor
    d = a1 * fz_kn**2 + a2 * fz_kn
    bcd = a3 * xp.sin(a4 * xp.atan(a5 * fz_kn))
    e = a6 * fz_kn**2 + a7 * fz_kn + a8
    return _magic(bcd / (c * d), c, d, e, alpha_deg, xp)


def aligning_moment(fz_kn, alpha_deg, mf, xp=np):
    """Aligning moment Mz [N·m]; negative at small positive slip (it steers out of the turn)."""
    a1, a2, a3, a4, a5, a6, a7, a8 = mf.coefficients
    c = mf.shape_factor
    d = a1 * fz_kn**2 + a2 * fz_kn
    bcd = (a3 * fz_kn**2 + a4 * fz_kn) / xp.exp(a5 * fz_kn)
    e = a6 * fz_kn**2 + a7 * fz_kn + a8
    return _magic(bcd / (c * d), c, d, e, alpha_deg, xp)
