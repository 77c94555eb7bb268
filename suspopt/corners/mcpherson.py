"""Kinematics of one McPherson corner as a rootfinder on the knuckle pose.

The knuckle (with the strut tube and the wheel) is a rigid body. Its pose is the origin Om of a
knuckle frame and a unit quaternion e = (e0, e1, e2, e3); its orientation is R = B(e) B0, where
B(e) is the Euler-Rodrigues matrix (thesis eq. 3.1) and B0 the design orientation, so the design
pose is e = (1, 0, 0, 0). The knuckle frame is orthonormal: Z' along the strut (h5 -> h4), X'
normal to the strut and the track rod, Y' = Z' x X'; Om is the foot of h6 on the strut axis.
Knuckle points are kept as local coordinates q_i = B0^T (h_i - Om0).

Seven equations in the seven unknowns, for a strut length L and a rack travel s (h7 moves by s
along +y):

1. wishbone length |p3 - O| = Rw (O: foot of h3 on the pivot axis h1-h2)      (3.3)
2. wishbone plane (h1 - h2) . (p3 - O) = 0                                     (3.4)
3. track-rod length |p6 - (h7 + s y)| = Rs                                     (3.5)
4, 5. strut top on the strut axis: X'.(h4 - Om) = Y'.(h4 - Om) = 0              (3.7, 3.8)
6. strut length |h4 - Om| = L                                                   (3.6)
7. quaternion norm |e| = 1                                                      (3.2)

Lengths are in metres; length equations are written as (|d|^2 - l^2) / (2 l) so that every
residual is a length of the same scale as a position error.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from suspopt.core import maths as m
from suspopt.core.geometry import design_spin_axis, foot_on_line, roll_centre_z
from suspopt.corners.base import (
    MIN_LENGTH_M,
    CornerType,
    RigidCorner,
    axis_angle_checks,
    distance_to_line_rows,
    length_residual,
    norm_rows,
    outboard_of_axis,
    pose_origin,
    pose_quaternion,
)  # fmt: skip

HARDPOINTS = ("h1", "h2", "h3", "h4", "h5", "h6", "h7", "h8")
# the thesis' study: h3 x,y,z, h4 x,y,z and h8 x,y
THESIS_FACTORS = (
    "h3_dx_mm", "h3_dy_mm", "h3_dz_mm", "h4_dx_mm", "h4_dy_mm", "h4_dz_mm", "h8_dx_mm", "h8_dy_mm",
)  # fmt: skip
KNUCKLE_POINTS = ("h3", "h5", "h6", "h8")


@dataclass
class McPhersonCorner(RigidCorner):
    """Symbolic geometry of one McPherson corner, derived from its 24 hardpoint coordinates [m].

    The rest of the model (load case, rack force, design factors, travel curves) sees a corner
    only through its roles: the pose and its closure residual with one held suspension
    coordinate (here the strut length), the steering axis, the track rod's two ends, the wheel
    centre and spin axis, the contact point and the roll centre. Another suspension type is
    another class with the same roles (docs/model.md §2.7).
    """

    type_name = "mcpherson"
    coordinate_name = "strut length"
    WHEEL_CENTRE, OUTER_TRACK_ROD, INNER_TRACK_ROD = "h8", "h6", "h7"
    n_coordinates = 3 * len(HARDPOINTS)

    arm_axis: object
    arm_centre: object
    arm_radius: object
    rod_length: object
    design_strut_length: object

    @classmethod
    def build(
        cls, hp, loaded_radius_m: float, camber_rad: float = 0.0, toe_rad: float = 0.0,
        outboard: float = -1.0,
    ):  # fmt: skip
        """Corner from a 24-vector h1x .. h8z [m]; ``outboard`` -1 for the left side, +1 right."""
        pts = {h: hp[3 * i : 3 * i + 3] for i, h in enumerate(HARDPOINTS)}
        arm_axis = m.unit(pts["h1"] - pts["h2"])
        arm_centre = foot_on_line(pts["h3"], pts["h1"], pts["h2"])
        z_k = m.unit(pts["h4"] - pts["h5"])
        x_k = m.unit(m.cross(pts["h7"] - pts["h6"], z_k))
        y_k = m.cross(z_k, x_k)
        b0 = m.horzcat(x_k, y_k, z_k)
        om0 = foot_on_line(pts["h6"], pts["h5"], pts["h4"])
        local = {h: b0.T @ (pts[h] - om0) for h in KNUCKLE_POINTS}
        axle = design_spin_axis(camber_rad, toe_rad, outboard=outboard)
        return cls(
            hp=hp,
            points=pts,
            arm_axis=arm_axis,
            arm_centre=arm_centre,
            arm_radius=m.norm(pts["h3"] - arm_centre),
            rod_length=m.norm(pts["h6"] - pts["h7"]),
            design_frame=b0,
            design_origin=om0,
            design_strut_length=m.norm(pts["h4"] - om0),
            local=local,
            axle_local=b0.T @ axle,
            loaded_radius=loaded_radius_m,
        )

    @property
    def design_coordinate(self):
        """The held suspension coordinate at design: the strut length [m]."""
        return self.design_strut_length

    # -- roles ------------------------------------------------------------------------------

    def steering_axis(self, x):
        """(lower, upper) points of the steering axis at pose x: ball joint h3 and strut top h4."""
        return self.knuckle_points(x)["h3"], self.points["h4"]

    def design_steering_axis(self):
        return self.points["h3"], self.points["h4"]

    def roll_centre_z(self, x, contact):
        """Height of the front-view roll centre at pose x (arm-line construction) [m, frame z]."""
        p, b = self.knuckle_points(x), self.points
        return roll_centre_z(b["h1"], b["h2"], p["h3"], b["h4"], p["h5"], contact)

    def design_roll_centre_z(self, contact):
        b = self.points
        return roll_centre_z(b["h1"], b["h2"], b["h3"], b["h4"], b["h5"], contact)

    def residual(self, x, strut_length, rack_travel):
        """The seven closure equations (module docstring) [m]."""
        om, rot = pose_origin(x), self.orientation(x)
        p = self.knuckle_points(x)
        h4 = self.points["h4"]
        h7 = self.inner_track_rod(rack_travel)
        arm = p["h3"] - self.arm_centre
        return m.vertcat(
            length_residual(arm, self.arm_radius),
            m.dot(self.arm_axis, arm),
            length_residual(p["h6"] - h7, self.rod_length),
            m.dot(rot[:, 0], h4 - om),
            m.dot(rot[:, 1], h4 - om),
            length_residual(h4 - om, strut_length),
            m.dot(pose_quaternion(x), pose_quaternion(x)) - 1,
        )


def mechanism_checks(p: dict) -> list:
    """The checks of docs/model.md §2.5 on rows of points (m): (ok per row, what is wrong)."""
    checks = [
        (norm_rows(p["h2"] - p["h1"]) >= MIN_LENGTH_M,
         "the lower wishbone pivots h1 and h2 coincide (no pivot axis)"),
        (np.abs(p["h2"][:, 0] - p["h1"][:, 0]) >= MIN_LENGTH_M,
         "the lower wishbone pivot axis h1-h2 runs across the car (x of h1 and h2 equal)"),
        (distance_to_line_rows(p["h3"], p["h1"], p["h2"]) >= MIN_LENGTH_M,
         "the ball joint h3 lies on the wishbone pivot axis h1-h2 (an arm of zero length)"),
        (norm_rows(p["h4"] - p["h3"]) >= MIN_LENGTH_M,
         "the steering axis h3-h4 has zero length (h3 and h4 coincide)"),
        (p["h4"][:, 2] - p["h3"][:, 2] >= MIN_LENGTH_M,
         "the strut top h4 is not above the ball joint h3 (the steering axis must point up)"),
        (norm_rows(p["h4"] - p["h5"]) >= MIN_LENGTH_M,
         "the strut points h4 and h5 coincide (no strut axis)"),
        (p["h4"][:, 2] - p["h5"][:, 2] >= MIN_LENGTH_M,
         "the strut top h4 is not above the slider point h5 (the strut must point up)"),
        (norm_rows(p["h6"] - p["h7"]) >= MIN_LENGTH_M,
         "the track rod h6-h7 has zero length (h6 and h7 coincide)"),
        (distance_to_line_rows(p["h6"], p["h3"], p["h4"]) >= MIN_LENGTH_M,
         "the outer track-rod joint h6 lies on the steering axis h3-h4 (no steering arm)"),
    ]  # fmt: skip
    checks.append((
        outboard_of_axis(p["h8"], p["h3"], p["h4"]),
        "the wheel centre h8 is inboard of the steering axis h3-h4",
    ))  # fmt: skip
    return checks + axis_angle_checks(p["h3"], p["h4"], "h3-h4")


SPEC = CornerType(
    name="mcpherson", label="McPherson", points=HARDPOINTS, default_factors=THESIS_FACTORS,
    corner=McPhersonCorner, checks=mechanism_checks, held="strut_length_mm", static_angles=True,
    roll_centre="the thesis' arm-line construction (the load case's roll axis too)",
)  # fmt: skip
