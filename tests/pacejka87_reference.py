"""Pacejka '87 pure-slip Magic Formula (thesis eq. 2.3-2.8, no shifts), written out on its own.

Independent of suspopt's tyre module: tests/test_tyre.py checks it against the published values
and uses it to check suspopt; tests/test_rack_force_analytic.py builds its closed form on it.
"""

import math


def magic_formula(lateral: bool, fz_kn, alpha_deg, c, a):
    """Fy [N] (``lateral``) or Mz [N m] at load ``fz_kn`` and slip ``alpha_deg``; ``c`` the shape
    factor, ``a`` the eight coefficients."""
    d = a[0] * fz_kn**2 + a[1] * fz_kn
    if lateral:
        bcd = a[2] * math.sin(a[3] * math.atan(a[4] * fz_kn))
    else:
        bcd = (a[2] * fz_kn**2 + a[3] * fz_kn) / math.exp(a[4] * fz_kn)
    b = bcd / (c * d)
    e = a[5] * fz_kn**2 + a[6] * fz_kn + a[7]
    x = b * alpha_deg
    return d * math.sin(c * math.atan(x + e * (math.atan(x) - x)))
