"""Design factors against hand-computed geometry, both conventions, both sides."""

import math

import numpy as np
import pytest

from suspopt import design_factors
from suspopt.errors import ProblemError

# A hand-made axis: lower (0, -700, 0), upper (100, -600, 1000) mm, wheel centre (10, -760, 300),
# Re = 300 mm. The ground is at z = 0, so G = the lower point; W at z = 300 is (30, -670, 300).
LOWER, UPPER, WC, RE = (0, -700, 0), (100, -600, 1000), (10, -760, 300), 300
HAND = {
    "castor_deg": math.degrees(math.atan(0.1)),  # top 100 mm rearward over 1000 mm
    "kpi_deg": math.degrees(math.atan(0.1)),  # top 100 mm inboard over 1000 mm
    "castor_trail_mm": 10.0,  # x_P - x_G = 10 - 0: axis meets the ground ahead of P
    "scrub_radius_mm": 60.0,  # G at y = -700 is 60 mm inboard of P at y = -760
    "kingpin_offset_wc_mm": 90.0,  # W at y = -670, 90 mm inboard of the centre
    "castor_offset_wc_mm": 20.0,  # W at x = 30, 20 mm behind the centre
    "camber_deg": 0.0,
    "toe_deg": 0.0,
}


def _mirror(p):
    return (p[0], -p[1], p[2])


def test_iso_factors_by_hand():
    f = design_factors(LOWER, UPPER, WC, RE)
    for k, v in HAND.items():
        assert f[k] == pytest.approx(v, abs=1e-12), k


def test_iso_factors_same_on_the_right_side():
    f = design_factors(_mirror(LOWER), _mirror(UPPER), _mirror(WC), RE)
    for k, v in HAND.items():
        assert f[k] == pytest.approx(v, abs=1e-12), k


def test_thesis_base_values(problem):
    h = problem.hardpoints_mm
    f = design_factors(h["h3"], h["h4"], h["h8"], problem.vehicle.loaded_radius_mm, "thesis")
    base = {
        "kpi_deg": 13.03, "castor_deg": 3.25, "castor_trail_mm": 16.51, "scrub_radius_mm": -7.73,
        "kingpin_offset_wc_mm": 57.65, "castor_offset_wc_mm": 12.98,
    }  # fmt: skip
    for k, v in base.items():
        assert round(f[k], 2) == pytest.approx(v, abs=1e-9), k
    right = design_factors(
        _mirror(h["h3"]),
        _mirror(h["h4"]),
        _mirror(h["h8"]),
        problem.vehicle.loaded_radius_mm,
        "thesis",
    )
    for k in base:
        assert right[k] == pytest.approx(f[k], abs=1e-12)


def test_iso_base_values_by_hand(problem):
    # h4 - h3 = (37.298, 151.848, 655.935) mm; ground at z = 259.1 - 289 = -29.9 mm
    h = problem.hardpoints_mm
    f = design_factors(h["h3"], h["h4"], h["h8"], 289.0, steering_point=h["h6"])
    d = np.subtract(h["h4"], h["h3"])
    tg = (-29.9 - h["h3"][2]) / d[2]
    tw = (h["h8"][2] - h["h3"][2]) / d[2]
    assert f["castor_deg"] == pytest.approx(math.degrees(math.atan2(37.298, 655.935)), abs=1e-9)
    assert f["kpi_deg"] == pytest.approx(math.degrees(math.atan2(151.848, 655.935)), abs=1e-9)
    assert f["castor_trail_mm"] == pytest.approx(1728.1 - (1721.542 + tg * d[0]), abs=1e-9)
    assert f["scrub_radius_mm"] == pytest.approx((-724.545 + tg * d[1]) + 756.71, abs=1e-9)
    assert f["kingpin_offset_wc_mm"] == pytest.approx((-724.545 + tw * d[1]) + 756.71, abs=1e-9)
    assert f["castor_offset_wc_mm"] == pytest.approx((1721.542 + tw * d[0]) - 1728.1, abs=1e-9)
    # the corrected trail differs from the thesis' 16.51 mm: its formula is wrong (docs/model.md §8.1)
    assert f["castor_trail_mm"] == pytest.approx(16.358, abs=1e-3)
    # steering arm: distance from h6 to the axis
    u = d / np.linalg.norm(d)
    r = np.subtract(h["h6"], h["h3"])
    assert f["steering_arm_mm"] == pytest.approx(np.linalg.norm(r - np.dot(r, u) * u), abs=1e-9)


def test_camber_and_toe_signs():
    # left wheel, outboard axis -y; top leaning inboard puts the outboard end up: negative camber
    g = math.radians(2.0)
    f = design_factors(LOWER, UPPER, WC, RE, spin_axis=(0, -math.cos(g), math.sin(g)))
    assert f["camber_deg"] == pytest.approx(-2.0, abs=1e-12)
    # toe-in: the front (-x) of the left wheel turns inboard (+y), the outboard end of the axis
    # swings forward (-x)
    t = math.radians(0.3)
    f = design_factors(LOWER, UPPER, WC, RE, spin_axis=(-math.sin(t), -math.cos(t), 0))
    assert f["toe_deg"] == pytest.approx(0.3, abs=1e-12)
    f = design_factors(
        _mirror(LOWER), _mirror(UPPER), _mirror(WC), RE, spin_axis=(-math.sin(t), math.cos(t), 0)
    )
    assert f["toe_deg"] == pytest.approx(0.3, abs=1e-12)


def test_graph_factors_equal_the_pure_function(engine, hp, problem):
    from suspopt.core.geometry import DESIGN_FACTORS

    h = problem.hardpoints_mm
    for conv in ("iso", "thesis"):
        graph = dict(zip(DESIGN_FACTORS, engine.design_factors(hp[None, :], conv)[0], strict=True))
        pure = design_factors(h["h3"], h["h4"], h["h8"], 289.0, conv, steering_point=h["h6"])
        for k, v in pure.items():
            assert graph[k] == pytest.approx(v, abs=1e-9), (conv, k)


def test_roll_centre_height_by_hand(engine, hp, problem):
    """Front-view construction done here with plain 2-D line algebra."""
    from suspopt.core.geometry import DESIGN_FACTORS

    h = {k: np.array(v) for k, v in problem.hardpoints_mm.items()}
    t = (h["h3"][0] - h["h1"][0]) / (h["h2"][0] - h["h1"][0])
    pivot = h["h1"] + t * (h["h2"] - h["h1"])
    # lower arm line y-z: through pivot and h3; strut-perpendicular through h4
    s = h["h4"] - h["h5"]
    a1 = np.array([[h["h3"][1] - pivot[1], s[2]], [h["h3"][2] - pivot[2], -s[1]]])
    rhs = h["h4"][1:] - pivot[1:]
    lam, _ = np.linalg.solve(a1, rhs)
    ic = pivot[1:] + lam * (h["h3"][1:] - pivot[1:])
    p = np.array([h["h8"][1], h["h8"][2] - 289.0])
    z_rc = p[1] + (ic[1] - p[1]) * (0 - p[0]) / (ic[0] - p[0])
    got = engine.design_factors(hp[None, :])[0][DESIGN_FACTORS.index("roll_centre_height_mm")]
    assert got == pytest.approx(z_rc - p[1], abs=1e-9)


def test_bad_convention_is_an_error():
    with pytest.raises(ProblemError, match="convention: 'lotus' is not one of iso, thesis"):
        design_factors(LOWER, UPPER, WC, RE, "lotus")
