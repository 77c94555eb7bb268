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

from . import maths as m
from .geometry import design_spin_axis, foot_on_line, roll_centre_z
from .hardpoints import HARDPOINTS

KNUCKLE_POINTS = ("h3", "h5", "h6", "h8")
POSE_SIZE = 7  # knuckle origin Om (3) and unit quaternion e (4)
STATE_SIZE = 8  # a pose and the strut length, the unknowns of the load-case solvers


def pose_origin(x):
    """Knuckle origin Om of a pose vector x = (Om, e) [m]."""
    return x[0:3]


def pose_quaternion(x):
    """Unit quaternion e of a pose vector x = (Om, e)."""
    return x[3:7]


def state_pose(y):
    """The pose part of a solver state y = (Om, e, L)."""
    return y[0:POSE_SIZE]


def state_strut_length(y):
    """The strut length L of a solver state y = (Om, e, L) [m]."""
    return y[POSE_SIZE]


def quaternion_matrix(e):
    """Euler-Rodrigues rotation matrix of a unit quaternion (thesis eq. 3.1)."""
    e0, e1, e2, e3 = e[0], e[1], e[2], e[3]
    return m.vertcat(
        m.horzcat(2 * e0**2 + 2 * e1**2 - 1, 2 * e1 * e2 - 2 * e0 * e3, 2 * e0 * e2 + 2 * e1 * e3),
        m.horzcat(2 * e0 * e3 + 2 * e1 * e2, 2 * e0**2 + 2 * e2**2 - 1, 2 * e2 * e3 - 2 * e0 * e1),
        m.horzcat(2 * e1 * e3 - 2 * e0 * e2, 2 * e0 * e1 + 2 * e2 * e3, 2 * e0**2 + 2 * e3**2 - 1),
    )


def angular_velocity(e, e_dot):
    """World-frame angular velocity of R = B(e) B0 for a quaternion rate e_dot."""
    e0, ev = e[0], e[1:4]
    d0, dv = e_dot[0], e_dot[1:4]
    return 2 * (e0 * dv - d0 * ev + m.cross(ev, dv))


def _length_residual(d, length):
    return (m.dot(d, d) - length**2) / (2 * length)


@dataclass
class RigidCorner:
    """What every corner type shares: a rigid knuckle or upright posed by x = (Om, e).

    The fields: ``hp`` (the symbolic hardpoint vector), ``points`` (every hardpoint), the design
    frame B0 and origin Om0, ``local`` (the knuckle points in B0 about Om0), ``axle_local`` (the
    spin axis in B0) and the loaded radius. A subclass sets the points' roles (``WHEEL_CENTRE``,
    ``OUTER_TRACK_ROD``, ``INNER_TRACK_ROD``), adds the fields of its own links, and supplies its
    closure ``residual``, its held ``design_coordinate``, its ``steering_axis`` and its roll centre.
    """

    WHEEL_CENTRE = OUTER_TRACK_ROD = INNER_TRACK_ROD = ""

    hp: object
    points: dict
    design_frame: object
    design_origin: object
    local: dict
    axle_local: object
    loaded_radius: float

    def design_pose(self):
        """Pose vector (Om, e) of the design position."""
        return m.vertcat(self.design_origin, 1, 0, 0, 0)

    def orientation(self, x):
        return quaternion_matrix(pose_quaternion(x)) @ self.design_frame

    def knuckle_points(self, x) -> dict:
        """Moved knuckle points and the outboard spin axis (``axle``) for pose x."""
        om, rot = pose_origin(x), self.orientation(x)
        out = {h: om + rot @ q for h, q in self.local.items()}
        out["axle"] = rot @ self.axle_local
        return out

    def wheel_centre(self, x):
        return self.knuckle_points(x)[self.WHEEL_CENTRE]

    def spin_axis(self, x):
        """Outboard unit spin axis of the wheel at pose x."""
        return self.knuckle_points(x)["axle"]

    def outer_track_rod(self, x):
        return self.knuckle_points(x)[self.OUTER_TRACK_ROD]

    def inner_track_rod(self, rack_travel):
        """The rack end of the track rod, moved by the rack travel along +y [m]."""
        return self.points[self.INNER_TRACK_ROD] + m.vertcat(0, rack_travel, 0)

    def contact_point(self, x, normal):
        """Lowest point of the wheel circle with respect to the ground normal [m]."""
        p = self.knuckle_points(x)
        a = p["axle"]
        down = -(normal - m.dot(normal, a) * a)
        return p[self.WHEEL_CENTRE] + self.loaded_radius * m.unit(down)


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
            _length_residual(arm, self.arm_radius),
            m.dot(self.arm_axis, arm),
            _length_residual(p["h6"] - h7, self.rod_length),
            m.dot(rot[:, 0], h4 - om),
            m.dot(rot[:, 1], h4 - om),
            _length_residual(h4 - om, strut_length),
            m.dot(pose_quaternion(x), pose_quaternion(x)) - 1,
        )


def ground_normal(roll_rad):
    """Normal of the ground seen from the body, rolled by phi with its left side dropping."""
    return m.vertcat(0, -m.sin(roll_rad), m.cos(roll_rad))


def ground_inboard(roll_rad, inboard: float = 1.0):
    """Unit vector along the rolled ground toward the corner's inboard side (+y for the left)."""
    return inboard * m.vertcat(0, m.cos(roll_rad), m.sin(roll_rad))


def corner_type(suspension: str):
    """The corner class of a suspension type (``"mcpherson"`` or ``"double_wishbone"``)."""
    if suspension == "double_wishbone":
        from .double_wishbone import DoubleWishboneCorner

        return DoubleWishboneCorner
    return McPhersonCorner
