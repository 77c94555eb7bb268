"""Design sizes, levels and seeding."""

import re

import numpy as np
import pytest

from suspopt.corners.hardpoints import THESIS_FACTORS
from suspopt.errors import ProblemError
from suspopt.studies.designs import make_design


def test_thesis512_phases_and_levels():
    d = make_design("thesis512")
    assert len(d) == 512 and list(d.columns) == ["phase", *THESIS_FACTORS]
    p1, p2 = d[d.phase == 1], d[d.phase == 2]
    assert len(p1) == len(p2) == 256
    assert set(np.unique(p1[list(THESIS_FACTORS)])) == {-10.0, 0.0}
    assert set(np.unique(p2[list(THESIS_FACTORS)])) == {0.0, 10.0}
    # every combination once per phase; the all-zero configuration in both phases
    assert not p1.duplicated().any() and not p2.duplicated().any()
    zero = (d[list(THESIS_FACTORS)] == 0).all(axis=1)
    assert zero.sum() == 2 and set(d.loc[zero, "phase"]) == {1, 2}
    # the thesis' loop order: h3z changes fastest, h8x slowest
    assert list(p1["h3_dz_mm"].iloc[:2]) == [-10.0, 0.0]
    assert (p1["h8_dx_mm"].iloc[:128] == -10).all() and (p1["h8_dx_mm"].iloc[128:] == 0).all()


def test_factorial_levels():
    d = make_design("factorial", ["h3_dz_mm", "h4_dx_mm", "h7_dy_mm"], range_mm=5, levels=4)
    assert len(d) == 4**3
    for c in d.columns:
        np.testing.assert_allclose(np.unique(d[c]), [-5, -5 / 3, 5 / 3, 5])
    assert not d.duplicated().any()


def test_lhs_is_stratified_and_seeded():
    d = make_design("lhs", THESIS_FACTORS, range_mm=20, samples=100, seed=7)
    assert d.shape == (100, 8)
    for c in d.columns:
        strata = np.floor((d[c].to_numpy() + 20) / 40 * 100).astype(int)
        assert sorted(strata) == list(range(100))  # one point in each of the 100 strata
    again = make_design("lhs", THESIS_FACTORS, range_mm=20, samples=100, seed=7)
    other = make_design("lhs", THESIS_FACTORS, range_mm=20, samples=100, seed=8)
    assert d.equals(again) and not d.equals(other)


def test_sobol_balanced_and_seeded():
    d = make_design("sobol", THESIS_FACTORS, range_mm=10, samples=256, seed=1)
    assert d.shape == (256, 8)
    assert d.min().min() >= -10 and d.max().max() <= 10
    for c in d.columns:  # a power-of-two Sobol set puts half its points in each half
        assert (d[c] < 0).sum() == 128
    assert d.equals(make_design("sobol", THESIS_FACTORS, range_mm=10, samples=256, seed=1))


@pytest.mark.parametrize(
    "kwargs,message",
    [
        ({"design": "taguchi"}, "design: 'taguchi' is not one of thesis512, factorial, lhs, sobol"),
        ({"design": "lhs", "factors": ["h3_dz"]}, "factors: h3_dz: not an offset name"),
        ({"design": "lhs", "factors": ["h3_dz_mm", "h3_dz_mm"]}, "factors: a factor is named twice"),
        ({"design": "factorial", "levels": 1}, "levels: must be an integer >= 2, got 1"),
        ({"design": "factorial", "levels": 2.5}, "levels: must be an integer >= 2, got 2.5"),
        ({"design": "lhs", "range_mm": -3}, "range_mm: must be a positive number of millimetres, got -3"),
        ({"design": "lhs", "range_mm": float("nan")}, "range_mm: must be a positive number"),
        ({"design": "lhs", "samples": 0}, "samples: must be an integer in 1..5000000, got 0"),
        ({"design": "lhs", "seed": -1}, "seed: must be an integer >= 0, got -1"),
        ({"design": "sobol", "seed": 1.5}, "seed: must be an integer >= 0, got 1.5"),
        ({"design": "thesis512", "factors": ["h3_dz_mm"]}, "factors: thesis512 moves exactly"),
        # settings a design does not use are still checked: they are part of a sweep's plan
        ({"design": "thesis512", "levels": 1}, "levels: must be an integer >= 2"),
    ],
)
def test_design_errors_name_the_keyword(kwargs, message):
    # the library's vocabulary: the message starts with the keyword argument, not a CLI option
    with pytest.raises(ProblemError, match="^" + re.escape(message)):
        make_design(**kwargs)
