"""What every corner type shares: a rigid knuckle or upright, its pose, and the type's spec.

A corner's pose is x = (Om, e): the origin Om of the knuckle (or upright) frame and a unit
quaternion e, orientation R = B(e) B0 with B0 the design orientation, so the design pose is
e = (1, 0, 0, 0). The load-case solvers add one held suspension coordinate L (a strut or damper
length) to make the state y = (Om, e, L).

A corner type is one module (``corners/mcpherson.py``, ``corners/double_wishbone.py``) that
defines a :class:`RigidCorner` subclass and a :class:`CornerType` named ``SPEC``: its points, its
study factors, its mechanism checks and its TOML section. The registry (:mod:`suspopt.corners`)
finds it by name.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from suspopt.core import maths as m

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


def length_residual(d, length):
    """A link-length equation as (|d|² - l²) / (2 l): a length of the scale of a position error [m]."""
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


def ground_normal(roll_rad):
    """Normal of the ground seen from the body, rolled by phi with its left side dropping."""
    return m.vertcat(0, -m.sin(roll_rad), m.cos(roll_rad))


def ground_inboard(roll_rad, inboard: float = 1.0):
    """Unit vector along the rolled ground toward the corner's inboard side (+y for the left)."""
    return inboard * m.vertcat(0, m.cos(roll_rad), m.sin(roll_rad))


# -- the type's spec ----------------------------------------------------------------------------


@dataclass(frozen=True)
class CornerType:
    """Everything suspopt needs to know about one corner type, in one place.

    - ``name``: the ``[suspension] type`` of a problem file; ``label`` how reports name it;
    - ``points``: its hardpoints in the order of the flat coordinate vector;
    - ``default_factors``: the offsets its studies move by default (the thesis' eight analogues);
    - ``corner``: the :class:`RigidCorner` subclass that builds the symbolic corner;
    - ``checks``: ``points -> [(ok per row, text), ...]``, the mechanism checks on rows of
      configurations (NumPy, metres), each text naming the points;
    - ``held``: the column name of its held suspension coordinate (``strut_length_mm``);
    - ``static_angles``: True if the problem's ``[wheel]`` table sets static camber and toe
      (McPherson); False if they come from the points (a double wishbone's spindle).
    """

    name: str
    label: str
    points: tuple[str, ...]
    default_factors: tuple[str, ...]
    corner: type
    checks: Callable
    held: str
    static_angles: bool

    @property
    def offsets(self) -> tuple[str, ...]:
        """Every offset name of the type, in the order of its flat coordinate vector."""
        return tuple(f"{h}_d{c}_mm" for h in self.points for c in "xyz")

    @property
    def wheel_centre(self) -> str:
        """The name of its wheel-centre point."""
        return self.corner.WHEEL_CENTRE

    @property
    def n_coordinates(self) -> int:
        return 3 * len(self.points)


# -- helpers of the mechanism checks (NumPy, rows of configurations, m) ---------------------------

MIN_LENGTH_M = 1e-3  # two points closer than 1 mm are one point for a suspension


def norm_rows(v):
    return np.linalg.norm(v, axis=1)


def distance_to_line_rows(p, a, b):
    """Distance of points p from the lines a-b, row by row."""
    d = b - a
    u = d / norm_rows(d)[:, None]
    r = p - a
    return norm_rows(r - np.sum(r * u, axis=1)[:, None] * u)


def outboard_of_axis(centre, lower, upper):
    """At the wheel centre's height the steering axis must not lie outboard of it (left corner)."""
    t = (centre[:, 2] - lower[:, 2]) / (upper[:, 2] - lower[:, 2])
    axis_y = lower[:, 1] + t * (upper[:, 1] - lower[:, 1])
    return axis_y - centre[:, 1] > -MIN_LENGTH_M
