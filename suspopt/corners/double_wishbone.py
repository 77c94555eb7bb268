"""Kinematics of one double-wishbone (SLA) corner as a rootfinder on the upright pose.

Points (left corner, suspopt frame, m):

- body: ``lower_front_pivot``, ``lower_rear_pivot``, ``upper_front_pivot``, ``upper_rear_pivot``
  (the wishbones' pivots), ``inner_track_rod`` (on the rack), ``damper_upper``;
- upright: ``lower_ball_joint``, ``upper_ball_joint``, ``outer_track_rod``, ``wheel_centre`` and
  ``spindle`` (the inner end of the spin axis: static camber and toe come from it); an offset of
  the ``wheel_centre`` moves the ``spindle`` with it (``SPEC.moves_with``), so it moves the wheel
  and keeps its static camber and toe, as an offset of h8 does on a McPherson corner; only an
  offset of the ``spindle`` turns the spin axis;
- lower wishbone: ``damper_lower`` (the damper acts on the lower wishbone).

The upright is a rigid body with pose x = (Om, e), Om its origin (the lower ball joint at design)
and e a unit quaternion, orientation R = B(e) B0 as for the McPherson knuckle. Seven equations in
the seven unknowns, for a damper length L and a rack travel s (the inner track-rod joint moves by
s along +y):

1, 2. the lower ball joint keeps its distances to both lower pivots;
3, 4. the upper ball joint keeps its distances to both upper pivots;
5. the track rod keeps its length;
6. the damper, from ``damper_upper`` to ``damper_lower`` turned with the lower wishbone, has
   length L (the wishbone's angle about its pivot axis follows from the lower ball joint);
7. |e| = 1.

The damper length is the held suspension coordinate of the load case, as the strut length is for
McPherson. The steering axis runs through the two ball joints. The roll centre is the kinematic
one (docs/model.md §3.3): the line through the contact point perpendicular to the front-view
velocity in bump of the upright's material point there (the line through the front-view instant
centre), where it crosses the car's centre plane.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from suspopt.core import maths as m
from suspopt.core.geometry import foot_on_line
from suspopt.corners.base import (
    MAX_DAMPER_RATIO,
    MAX_WHEEL_ANGLE_DEG,
    MIN_LENGTH_M,
    POSE_SIZE,
    CornerType,
    RigidCorner,
    axis_angle_checks,
    distance_to_line_rows,
    length_residual,
    material_velocity,
    norm_rows,
    outboard_of_axis,
    pose_quaternion,
)  # fmt: skip

POINTS = (
    "lower_front_pivot", "lower_rear_pivot", "upper_front_pivot", "upper_rear_pivot",
    "lower_ball_joint", "upper_ball_joint", "outer_track_rod", "inner_track_rod",
    "wheel_centre", "spindle", "damper_lower", "damper_upper",
)  # fmt: skip
# the analogues of the thesis' eight: both ball joints in x, y, z and the wheel centre in x, y
FACTORS = (
    "lower_ball_joint_dx_mm", "lower_ball_joint_dy_mm", "lower_ball_joint_dz_mm",
    "upper_ball_joint_dx_mm", "upper_ball_joint_dy_mm", "upper_ball_joint_dz_mm",
    "wheel_centre_dx_mm", "wheel_centre_dy_mm",
)  # fmt: skip

UPRIGHT_POINTS = ("lower_ball_joint", "upper_ball_joint", "outer_track_rod", "wheel_centre", "spindle")


def _rotate(v, axis, cos, sin):
    """v turned about the unit ``axis`` by the angle of (cos, sin) (Rodrigues)."""
    return v * cos + m.cross(axis, v) * sin + axis * m.dot(axis, v) * (1 - cos)


@dataclass
class DoubleWishboneCorner(RigidCorner):
    """Symbolic geometry of one double-wishbone corner from its 36 hardpoint coordinates [m]."""

    type_name = "double_wishbone"
    coordinate_name = "damper length"
    WHEEL_CENTRE, OUTER_TRACK_ROD, INNER_TRACK_ROD = "wheel_centre", "outer_track_rod", "inner_track_rod"
    n_coordinates = 3 * len(POINTS)

    lengths: dict  # of the links, at design [m]

    @classmethod
    def build(cls, hp, loaded_radius_m: float, camber_rad: float = 0.0, toe_rad: float = 0.0,
              outboard: float = -1.0):  # fmt: skip
        """Corner from the 36-vector of POINTS [m]; static camber and toe come from the spindle.

        ``camber_rad`` and ``toe_rad`` must be 0 (the problem file refuses them for this type).
        """
        p = {h: hp[3 * i : 3 * i + 3] for i, h in enumerate(POINTS)}
        lower, upper = p["lower_ball_joint"], p["upper_ball_joint"]
        z_k = m.unit(upper - lower)
        x_k = m.unit(m.cross(p["outer_track_rod"] - lower, z_k))
        b0 = m.horzcat(x_k, m.cross(z_k, x_k), z_k)
        lengths = {
            "lower_front": m.norm(lower - p["lower_front_pivot"]),
            "lower_rear": m.norm(lower - p["lower_rear_pivot"]),
            "upper_front": m.norm(upper - p["upper_front_pivot"]),
            "upper_rear": m.norm(upper - p["upper_rear_pivot"]),
            "track_rod": m.norm(p["outer_track_rod"] - p["inner_track_rod"]),
            "damper": m.norm(p["damper_lower"] - p["damper_upper"]),
        }
        local = {h: b0.T @ (p[h] - lower) for h in UPRIGHT_POINTS}
        axle = m.unit(p["wheel_centre"] - p["spindle"])
        return cls(
            hp=hp, points=p, design_frame=b0, design_origin=lower, local=local,
            axle_local=b0.T @ axle, loaded_radius=loaded_radius_m, lengths=lengths,
        )  # fmt: skip

    # -- pose -------------------------------------------------------------------------------

    @property
    def design_coordinate(self):
        """The held suspension coordinate at design: the damper length [m]."""
        return self.lengths["damper"]

    def damper_lower(self, x):
        """The damper's lower end, turned with the lower wishbone about its pivot axis."""
        b = self.points
        axis = m.unit(b["lower_rear_pivot"] - b["lower_front_pivot"])
        centre = foot_on_line(b["lower_ball_joint"], b["lower_front_pivot"], b["lower_rear_pivot"])
        r0 = b["lower_ball_joint"] - centre
        r = self.knuckle_points(x)["lower_ball_joint"] - centre
        scale = m.norm(r) * m.norm(r0)
        cos, sin = m.dot(r, r0) / scale, m.dot(axis, m.cross(r0, r)) / scale
        return centre + _rotate(b["damper_lower"] - centre, axis, cos, sin)

    def residual(self, x, damper_length, rack_travel):
        """The seven closure equations (module docstring) [m]."""
        p, b, length = self.knuckle_points(x), self.points, self.lengths
        e = pose_quaternion(x)
        return m.vertcat(
            length_residual(p["lower_ball_joint"] - b["lower_front_pivot"], length["lower_front"]),
            length_residual(p["lower_ball_joint"] - b["lower_rear_pivot"], length["lower_rear"]),
            length_residual(p["upper_ball_joint"] - b["upper_front_pivot"], length["upper_front"]),
            length_residual(p["upper_ball_joint"] - b["upper_rear_pivot"], length["upper_rear"]),
            length_residual(p["outer_track_rod"] - self.inner_track_rod(rack_travel), length["track_rod"]),
            length_residual(self.damper_lower(x) - b["damper_upper"], damper_length),
            m.dot(e, e) - 1,
        )

    # -- roles ------------------------------------------------------------------------------

    def steering_axis(self, x):
        p = self.knuckle_points(x)
        return p["lower_ball_joint"], p["upper_ball_joint"]

    def design_steering_axis(self):
        return self.points["lower_ball_joint"], self.points["upper_ball_joint"]

    def roll_centre_z(self, x, contact):
        """Kinematic roll centre height at pose x [m, frame z] (module docstring).

        The pose's rate in bump is d x / d L at fixed rack, by the implicit function theorem on
        the closure; the velocity is that of the upright's material point at the contact patch
        (:func:`~suspopt.corners.base.material_velocity`, perpendicular to the line from the
        front-view instant centre), and the roll centre is where the line through the contact
        point perpendicular to it meets y = 0.
        """
        xs, ls = m.sym("x_rc", POSE_SIZE), m.sym("L_rc")
        closure = self.residual(xs, ls, 0)
        x_l = -m.solve(m.jacobian(closure, xs), m.jacobian(closure, ls))
        point = self.contact_point(xs, m.vertcat(0, 0, 1))
        velocity = material_velocity(xs, x_l, point)
        z = point[2] + point[1] * velocity[1] / velocity[2]
        # the pose's damper length: the one that closes equation 6 at x
        length = m.norm(self.damper_lower(x) - self.points["damper_upper"])
        return m.substitute(m.substitute(z, xs, x), ls, length)

    def design_roll_centre_z(self, contact):
        return self.roll_centre_z(self.design_pose(), contact)


def _static_angles_ok(p: dict):
    """|static camber| and |static toe| of the spin axis spindle -> wheel_centre within the bound
    (the definitions of the kinematic sweeps: front-view and top-view angles)."""
    a = p["wheel_centre"] - p["spindle"]
    inboard = p["spindle"][:, 1] - p["wheel_centre"][:, 1] >= MIN_LENGTH_M
    limit = np.tan(np.radians(MAX_WHEEL_ANGLE_DEG))
    camber_ok = np.abs(a[:, 2]) <= limit * np.abs(a[:, 1])
    toe_ok = np.abs(a[:, 0]) <= limit * np.abs(a[:, 1])
    return ~inboard | camber_ok, ~inboard | toe_ok  # no spin axis: said by its own check


def _damper_moves(p: dict):
    """The damper changes length with wheel travel: at the design, per unit turn of the lower
    wishbone, the lower ball joint's vertical speed over the damper's rate of length is at most
    MAX_DAMPER_RATIO (a damper across the wishbone's motion gave damper ratios of 1e16)."""
    front, rear = p["lower_front_pivot"], p["lower_rear_pivot"]
    axis = (rear - front) / norm_rows(rear - front)[:, None]
    joint_speed = np.cross(axis, p["lower_ball_joint"] - front)[:, 2]
    damper = p["damper_lower"] - p["damper_upper"]
    damper_rate = np.sum(np.cross(axis, p["damper_lower"] - front) * damper, axis=1) / norm_rows(damper)
    return np.abs(joint_speed) <= MAX_DAMPER_RATIO * np.abs(damper_rate)


def mechanism_checks(p: dict) -> list:
    """The checks of docs/model.md §2.5 on rows of points (m): (ok per row, what is wrong).

    The last ones are plausibility bounds (``implausible: ...``): shapes that close but give
    numbers no corner has.
    """
    lbj, ubj = p["lower_ball_joint"], p["upper_ball_joint"]
    camber_ok, toe_ok = _static_angles_ok(p)
    checks = []
    for arm in ("lower", "upper"):
        front, rear, joint = p[f"{arm}_front_pivot"], p[f"{arm}_rear_pivot"], p[f"{arm}_ball_joint"]
        checks += [
            (norm_rows(rear - front) >= MIN_LENGTH_M,
             f"the {arm} wishbone pivots {arm}_front_pivot and {arm}_rear_pivot coincide"),
            (distance_to_line_rows(joint, front, rear) >= MIN_LENGTH_M,
             f"the {arm}_ball_joint lies on its wishbone's pivot axis (an arm of zero length)"),
        ]  # fmt: skip
    return checks + [
        (ubj[:, 2] - lbj[:, 2] >= MIN_LENGTH_M,
         "the upper_ball_joint is not above the lower_ball_joint (the steering axis must point up)"),
        (norm_rows(p["outer_track_rod"] - p["inner_track_rod"]) >= MIN_LENGTH_M,
         "the track rod outer_track_rod-inner_track_rod has zero length"),
        (norm_rows(p["damper_upper"] - p["damper_lower"]) >= MIN_LENGTH_M,
         "the damper damper_lower-damper_upper has zero length"),
        (p["spindle"][:, 1] - p["wheel_centre"][:, 1] >= MIN_LENGTH_M,
         "the spindle point is not inboard of the wheel_centre (no spin axis)"),
        (distance_to_line_rows(p["outer_track_rod"], lbj, ubj) >= MIN_LENGTH_M,
         "the outer_track_rod lies on the steering axis (no steering arm)"),
        (outboard_of_axis(p["wheel_centre"], lbj, ubj),
         "the wheel_centre is inboard of the steering axis lower_ball_joint-upper_ball_joint"),
        *axis_angle_checks(lbj, ubj, "lower_ball_joint-upper_ball_joint"),
        (camber_ok, f"implausible: the spindle puts static camber beyond ±{MAX_WHEEL_ANGLE_DEG:g}°"),
        (toe_ok, f"implausible: the spindle puts static toe beyond ±{MAX_WHEEL_ANGLE_DEG:g}°"),
        (_damper_moves(p),
         f"implausible: the damper damper_lower-damper_upper barely changes length with wheel travel "
         f"(a damper ratio beyond MAX_DAMPER_RATIO = {MAX_DAMPER_RATIO:g})"),
    ]  # fmt: skip


SPEC = CornerType(
    name="double_wishbone", label="double wishbone", points=POINTS, default_factors=FACTORS,
    corner=DoubleWishboneCorner, checks=mechanism_checks, held="damper_length_mm", static_angles=False,
    moves_with={"wheel_centre": ("spindle",)},
)  # fmt: skip
