"""Pacejka '87 against properties derived by hand from its formula.

For Fy = D sin(C atan(B a - E (B a - atan(B a)))):
- Fy(0) = 0;
- dFy/da at 0 = B C D = BCD (the cornering stiffness), since atan' = 1 at 0 and the E term
  is O(a^3);
- with C > 1 the sine reaches 1, so the peak |Fy| equals |D|.
"""

import math

import numpy as np
import pytest

from suspopt.tyre import aligning_moment, lateral_force


@pytest.mark.parametrize("fz", [2.0, 4.0, 6.0])
def test_lateral_force_hand_values(problem, fz):
    a1, a2, a3, a4, a5, *_ = problem.lateral.coefficients
    d = a1 * fz**2 + a2 * fz
    bcd = a3 * math.sin(a4 * math.atan(a5 * fz))
    assert lateral_force(fz, 0.0, problem.lateral) == 0.0
    h = 1e-6
    slope = (lateral_force(fz, h, problem.lateral) - lateral_force(fz, -h, problem.lateral)) / (2 * h)
    assert slope == pytest.approx(bcd, rel=1e-8)
    alpha = np.linspace(0, 40, 400001)
    assert lateral_force(fz, alpha, problem.lateral).max() == pytest.approx(d, rel=1e-9)


def test_lateral_force_at_4kn_2deg_by_hand(problem):
    # Fz = 4 kN, alpha = 2 deg, Table 2.2 coefficients, evaluated step by step:
    # D = -22.1*16 + 1011*4 = 3690.4 ; BCD = 1078 sin(1.82 atan(0.832)) = 1027.25...
    # C = 1.3, B = BCD/(C D), E = -0.354*4 + 0.707 = -0.709
    d = 3690.4
    bcd = 1078 * math.sin(1.82 * math.atan(0.832))
    b, c, e = bcd / (1.3 * d), 1.3, -0.709
    x = 2 * b
    expected = d * math.sin(c * math.atan(x - e * (x - math.atan(x))))
    assert 1900 < expected < 2000  # about half the peak at 2 degrees
    assert lateral_force(4.0, 2.0, problem.lateral) == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("fz", [2.0, 4.6, 7.0])
def test_aligning_moment_hand_values(problem, fz):
    a1, a2, a3, a4, a5, *_ = problem.aligning.coefficients
    d = a1 * fz**2 + a2 * fz
    bcd = (a3 * fz**2 + a4 * fz) / math.exp(a5 * fz)
    h = 1e-6
    slope = (aligning_moment(fz, h, problem.aligning) - aligning_moment(fz, -h, problem.aligning)) / (2 * h)
    assert slope == pytest.approx(bcd, rel=1e-7)
    assert slope < 0  # MODEL.md: Mz < 0 at small slip, it steers the wheel out of the turn
    alpha = np.linspace(0, 20, 200001)
    assert np.abs(aligning_moment(fz, alpha, problem.aligning)).max() == pytest.approx(abs(d), rel=1e-8)
