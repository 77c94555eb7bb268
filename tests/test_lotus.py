"""The double wishbone against Lotus Suspension Analysis printouts (issue 10, item 4).

Three printed reports: the one problems/lotus_double_wishbone.toml was written from (v4.03, its
points are whole millimetres) and two public ones with points printed to 0.01 mm (v4.03 file
4x4V23.shk, v5.01 file bat.shk). A value is checked to the printed precision (half a unit of the
last printed digit) wherever we reproduce it. Two are not reproduced exactly, and the test says
what the difference is:

- roll-centre height: ours is the derivative (the velocity in bump of the wheel's material point
  at the contact patch, the same as the geometric contact point's at zero camber); Lotus is
  0.03, 0.06 and 0.02 mm higher in the three reports. A one-sided difference over 0.05 mm of
  rebound reproduces all three (49.79, 293.64, 196.90 against 196.89, the last within the
  effect of the 0.01 mm rounding of the printed points, 0.015 mm rms): Lotus evaluates the
  velocity by a small finite step, we by the implicit function theorem.
- damper ratio: ours 1.64650 prints as 1.646 or 1.647 depending on the last digit's rounding;
  the same 0.05 mm rebound chord gives 1.64652, which prints as Lotus' 1.647.
"""

import math
from dataclasses import replace

import pytest

from suspopt import load_problem
from suspopt.model.kinematic_sweeps import travel_curves

HALF_UNIT = {2: 0.0051, 3: 0.00051, 4: 0.000051}  # half a printed unit (0.01, 0.001, 0.0001), + round-off


@pytest.fixture(scope="module")
def lotus():
    return load_problem("problems/lotus_double_wishbone.toml")


@pytest.fixture(scope="module")
def bump(lotus):
    df = travel_curves(lotus, None, [-37.5, -0.05, 0.0, 37.5])
    assert df["converged"].all()
    return df.set_index("bump_travel_mm")


def test_static_values(bump):
    s = bump.loc[0.0]
    # (our column, Lotus' value, printed decimals)
    lotus = [
        ("camber_deg", 0.00, 2), ("toe_deg", 0.00, 2),
        ("castor_deg", 4.94, 2), ("kpi_deg", 7.00, 2),
        ("castor_offset_wc_mm", -0.07, 2),  # Lotus: hub trail
        ("kingpin_offset_wc_mm", 59.11, 2), ("scrub_radius_mm", 25.98, 2),  # at the wheel, at the ground
        ("mechanical_trail_mm", 23.30, 2),
    ]  # fmt: skip
    for column, value, decimals in lotus:
        assert s[column] == pytest.approx(value, abs=HALF_UNIT[decimals]), column


def test_mechanical_trail_is_the_ground_trail_in_side_view(bump):
    # Lotus' 23.30 is not the ground castor trail (23.386 mm) but its side-view perpendicular
    # distance to the axis: 23.386 cos(castor); the other two reports agree (test below)
    s = bump.loc[0.0]
    assert s["castor_trail_mm"] == pytest.approx(23.386, abs=0.001)
    assert s["mechanical_trail_mm"] == pytest.approx(
        s["castor_trail_mm"] * math.cos(math.radians(s["castor_deg"])), abs=1e-9
    )


def test_bump_rows(bump):
    # +-37.5 mm of contact-point travel (bump / rebound), Lotus to 4 decimals
    assert bump.loc[37.5, "camber_deg"] == pytest.approx(-1.8618, abs=HALF_UNIT[4])
    assert bump.loc[-37.5, "camber_deg"] == pytest.approx(1.4532, abs=HALF_UNIT[4])
    assert bump.loc[37.5, "toe_deg"] == pytest.approx(-0.3405, abs=HALF_UNIT[4])
    assert bump.loc[-37.5, "toe_deg"] == pytest.approx(-0.3378, abs=HALF_UNIT[4])
    # the wheel centre travels less, by Re (1 - cos camber): the contact point lies Re below it in
    # the wheel plane (toe 0.34 deg changes the front-view camber from the true one by 1e-5 deg)
    for t in (37.5, -37.5):
        lift = 270.0 * (1 - math.cos(math.radians(bump.loc[t, "camber_deg"])))
        assert bump.loc[t, "wheel_travel_mm"] == pytest.approx(t - lift, abs=1e-4)


def test_roll_centre_and_damper_ratio(bump):
    s = bump.loc[0.0]
    # not to the printed digit (module docstring): ours 49.763 mm and 1.64650
    assert abs(s["roll_centre_height_mm"] - 49.79) < 0.03
    assert abs(s["damper_ratio"] - 1.647) < 0.001


def _rebound_chord(df):
    """Roll-centre height and damper ratio from the chord 0 -> -0.05 mm of the bump table."""
    a, b = df.loc[0.0], df.loc[-0.05]
    dz = b.name - a.name  # contact point's vertical travel
    dy = -(b["half_track_change_mm"] - a["half_track_change_mm"])  # left wheel: outward is -y
    contact_y = -718.0  # the left contact point lies under the wheel centre at design
    height = contact_y * dy / dz
    ratio = abs(dz / (b["damper_length_mm"] - a["damper_length_mm"]))
    return height, ratio


def test_lotus_finite_step_explains_the_last_digits(bump):
    height, ratio = _rebound_chord(bump)
    assert height == pytest.approx(49.79, abs=HALF_UNIT[2])
    assert ratio == pytest.approx(1.647, abs=HALF_UNIT[3])


# two public Lotus reports (right-hand wheel printed for 4x4V23, mirrored here; bat.shk printed
# with y < 0, used as it is); camber and toe 0 in both
V23 = {
    "lower_front_pivot": (-105.88, 240.00, 65.40), "lower_rear_pivot": (116.32, 240.00, 25.57),
    "lower_ball_joint": (-12.46, 562.18, -60.00), "upper_front_pivot": (-184.08, 240.00, 206.34),
    "upper_rear_pivot": (167.42, 240.00, 135.02), "upper_ball_joint": (28.28, 538.13, 80.00),
    "damper_lower": (-7.78, 431.24, 29.98), "damper_upper": (52.33, 262.89, 362.10),
    "outer_track_rod": (58.00, 526.75, 11.78), "inner_track_rod": (75.00, 230.23, 108.91),
    "spindle": (0.0, 551.87, 0.0), "wheel_centre": (0.0, 650.0, 0.0),
}  # fmt: skip
V23 = {k: (x, -y, z) for k, (x, y, z) in V23.items()}
BAT = {
    "lower_front_pivot": (3911.29, -175.37, 427.98), "lower_rear_pivot": (4234.54, -208.31, 305.45),
    "lower_ball_joint": (4066.34, -688.22, 215.95), "upper_front_pivot": (3889.76, -252.86, 643.10),
    "upper_rear_pivot": (4332.88, -269.15, 506.27), "upper_ball_joint": (4128.01, -618.94, 435.27),
    "damper_lower": (4108.06, -532.43, 492.61), "damper_upper": (4155.98, -318.65, 802.41),
    "outer_track_rod": (4024.33, -673.44, 340.23), "inner_track_rod": (3929.26, -287.85, 509.76),
    "spindle": (4092.50, -655.70, 313.10), "wheel_centre": (4092.50, -750.00, 313.10),
}  # fmt: skip
REPORTS = {
    # rolling radius; castor, hub trail, castor offset at ground, KPI, kingpin offset at the wheel
    # and at the ground, mechanical trail, roll-centre height
    "4x4V23": (V23, 279.4, (16.22, 5.00, 76.31, 9.75, 98.13, 50.13, 73.27, 293.64)),
    "bat": (BAT, 225.0, (15.71, 1.16, 62.11, 17.53, 92.47, 21.39, 59.79, 196.89)),
}
COLUMNS = (
    "castor_deg", "castor_offset_wc_mm", "castor_trail_mm", "kpi_deg", "kingpin_offset_wc_mm",
    "scrub_radius_mm", "mechanical_trail_mm",
)  # fmt: skip


@pytest.mark.parametrize("report", sorted(REPORTS))
def test_other_lotus_reports(lotus, report):
    points, radius, printed = REPORTS[report]
    problem = replace(lotus, hardpoints_mm=points, vehicle=replace(lotus.vehicle, loaded_radius_mm=radius))
    df = travel_curves(problem, None, [-0.05, 0.0]).set_index("bump_travel_mm")
    s = df.loc[0.0]
    for column, value in zip(COLUMNS, printed, strict=False):
        assert s[column] == pytest.approx(value, abs=HALF_UNIT[2]), column
    assert s["camber_deg"] == pytest.approx(0.0, abs=1e-9) and s["toe_deg"] == pytest.approx(0.0, abs=1e-9)
    # roll centre: the derivative is 0.02-0.06 mm low, the 0.05 mm rebound chord within the
    # rounding of the printed points (0.015-0.02 mm rms, estimated by perturbing them)
    assert abs(s["roll_centre_height_mm"] - printed[-1]) < 0.07
    a, b = df.loc[0.0], df.loc[-0.05]
    chord = points["wheel_centre"][1] * (b["half_track_change_mm"] - a["half_track_change_mm"]) / 0.05
    assert abs(chord) == pytest.approx(printed[-1], abs=0.015)
