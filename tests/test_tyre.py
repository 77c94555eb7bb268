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
from pacejka87_reference import magic_formula

from suspopt.tyres.pacejka87 import aligning_moment, lateral_force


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
    assert slope < 0  # docs/model.md §4: Mz < 0 at small slip, it steers the wheel out of the turn
    alpha = np.linspace(0, 20, 200001)
    assert np.abs(aligning_moment(fz, alpha, problem.aligning)).max() == pytest.approx(abs(d), rel=1e-8)


# -- absolute values from the published equations --------------------------------------------
#
# The thesis' eq. 2.3-2.8 (Pacejka '87, pure slip, no shifts) with its Table 2.2, written out here
# on their own, in the thesis' arrangement of eq. 2.3 (B a + E (atan(B a) - B a)), with plain
# math and none of suspopt's helpers:
#   D = a1 Fz² + a2 Fz                                    (2.4)
#   C = 1.3 (lateral), 2.4 (aligning)                     (2.5)
#   BCD = a3 sin(a4 atan(a5 Fz))           lateral        (2.6; the listing's atan, the text's
#   BCD = (a3 Fz² + a4 Fz) / exp(a5 Fz)    aligning             "tan" is a misprint)
#   B = BCD / (C D)                                       (2.7)
#   E = a6 Fz² + a7 Fz + a8                               (2.8)

TABLE_2_2 = {
    "lateral": (1.3, (-22.1, 1011.0, 1078.0, 1.82, 0.208, 0.0, -0.354, 0.707)),
    "aligning": (2.4, (-2.72, -2.28, -1.86, -2.73, 0.110, -0.07, 0.643, -4.04)),
}

# (Fz [kN], alpha [deg]) -> (Fy [N], Mz [N·m]) from the same equations evaluated at 40 significant
# digits with mpmath (not a test dependency), rounded to 17: an anchor that does not rest on
# double-precision arithmetic at all.
PUBLISHED = {
    (2.0, 0.5): (350.12811874966752, -5.1418420811338744),
    (2.0, 2.0): (1197.0564019391611, -15.374537451042576),
    (2.0, 5.0): (1828.9000145059935, -3.1815761414998847),
    (2.0, 10.0): (1932.8194786926101, 4.741782891571314),
    (4.6, 0.5): (528.57929430808859, -15.583833147079857),
    (4.6, 2.0): (2013.2144493606905, -56.120842288243599),
    (4.6, 5.0): (3761.1073970338218, -49.55940533739839),
    (4.6, 10.0): (4182.4514470444366, 3.0888130359037417),
    (7.3, 0.5): (525.05233535015815, -26.630191582252509),
    (7.3, 2.0): (2092.6555567048981, -102.79210290874409),
    (7.3, 5.0): (4737.559854876421, -156.47345452749733),
    (7.3, 10.0): (6154.6360464003199, -35.389644650915149),
}
REL_TOL = 1e-12  # two arrangements of the same formula in double precision agree far better


SUSPOPT = {"lateral": lateral_force, "aligning": aligning_moment}


def _suspopt_values(kind, mf):
    return np.array([SUSPOPT[kind](fz, alpha, mf) for fz, alpha in PUBLISHED])


def _published(kind):
    return np.array([v[0 if kind == "lateral" else 1] for v in PUBLISHED.values()])


def test_the_problem_carries_table_2_2(problem):
    for kind, mf in (("lateral", problem.lateral), ("aligning", problem.aligning)):
        assert (mf.shape_factor, mf.coefficients) == TABLE_2_2[kind]


@pytest.mark.parametrize("kind", ["lateral", "aligning"])
def test_tyre_against_the_published_equations(problem, kind):
    mf = getattr(problem, kind)
    values = _suspopt_values(kind, mf)
    np.testing.assert_allclose(values, _published(kind), rtol=REL_TOL, atol=0)
    c, a = TABLE_2_2[kind]
    by_hand = [magic_formula(kind == "lateral", fz, alpha, c, a) for fz, alpha in PUBLISHED]
    np.testing.assert_allclose(values, by_hand, rtol=REL_TOL, atol=0)
    # and the vectorised call (numpy arrays, as the sweeps use it) gives the same numbers
    fz, alpha = np.array(list(PUBLISHED)).T
    np.testing.assert_allclose(SUSPOPT[kind](fz, alpha, mf), values, rtol=1e-15, atol=0)


PERTURBATION = 1e-6  # relative; absolute where the coefficient is zero (lateral a6)


@pytest.mark.parametrize("kind", ["lateral", "aligning"])
@pytest.mark.parametrize("which", ["C", "a1", "a2", "a3", "a4", "a5", "a6", "a7", "a8"])
def test_every_coefficient_moves_the_checked_values(problem, kind, which):
    """A coefficient off by one part in a million fails the check above: it sees every one."""
    from dataclasses import replace

    mf = getattr(problem, kind)
    if which == "C":
        c = mf.shape_factor
        wrong = replace(mf, shape_factor=c * (1 + PERTURBATION))
    else:
        k = int(which[1]) - 1
        coeffs = list(mf.coefficients)
        coeffs[k] = coeffs[k] * (1 + PERTURBATION) if coeffs[k] else PERTURBATION
        wrong = replace(mf, coefficients=tuple(coeffs))
    deviation = np.abs(_suspopt_values(kind, wrong) / _published(kind) - 1).max()
    assert deviation > 1e3 * REL_TOL
