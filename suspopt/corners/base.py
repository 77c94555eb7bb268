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
from dataclasses import dataclass, field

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


def material_velocity(x, x_dot, point):
    """Velocity of the knuckle's material point at ``point`` for a pose rate x_dot.

    The rigid-body velocity Om_dot + w x (point - Om): the velocity of the wheel's own point at
    the contact patch, which moves about the front-view instant centre; not the rate of the
    geometric contact point (the wheel circle's lowest point), which slides round the tyre as the
    wheel turns.
    """
    e, e_dot = pose_quaternion(x), pose_quaternion(x_dot)
    return pose_origin(x_dot) + m.cross(angular_velocity(e, e_dot), point - pose_origin(x))


def load_power(x, point, force, moment):
    """The virtual power of a force at the knuckle's material point at ``point`` and a moment on
    the knuckle, as a function of the pose rate xd (linear in it): its gradient in xd is the
    loads' generalised force, and at xd = dx/ds their generalised force on s."""
    e = pose_quaternion(x)
    return lambda xd: (m.dot(force, material_velocity(x, xd, point))
                       + m.dot(moment, angular_velocity(e, pose_quaternion(xd))))  # fmt: skip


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
      (McPherson); False if they come from the points (a double wishbone's spindle);
    - ``moves_with``: ``{point: (followers, ...)}``, points an offset of ``point`` moves by the
      same amount (a double wishbone's ``wheel_centre`` carries its ``spindle``, so the spin axis
      and with it static camber and toe stay as they are). Every offset is applied through
      :meth:`offset_matrix`, so a sweep, the inverse design and the tolerances agree;
    - ``roll_centre``: which roll centre its ``roll_centre_height_mm`` design factor is (one line,
      for the outputs' notes).
    """

    name: str
    label: str
    points: tuple[str, ...]
    default_factors: tuple[str, ...]
    corner: type
    checks: Callable
    held: str
    static_angles: bool
    moves_with: dict = field(default_factory=dict, hash=False)
    roll_centre: str = "the kinematic roll centre (contact point through the front-view instant centre)"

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

    def moved_points(self, point: str) -> tuple[str, ...]:
        """The points an offset of ``point`` moves: the point itself and its followers."""
        return (point, *self.moves_with.get(point, ()))

    def offset_matrix(self) -> np.ndarray:
        """(coordinates x offsets): the coordinate displacement of a unit offset, column by column.

        The identity, plus a 1 at every follower's coordinate (``moves_with``).
        """
        n = self.n_coordinates
        out = np.zeros((n, n))
        for i, point in enumerate(self.points):
            for c in range(3):
                for moved in self.moved_points(point):
                    out[3 * self.points.index(moved) + c, 3 * i + c] = 1.0
        return out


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


# plausibility bounds of a design (docs/model.md §2.5): beyond them the closure still "converges",
# to numbers no corner gives (a KPI of -77 deg gave a rack force of -9.2e18 N)
MAX_AXIS_ANGLE_DEG = 45.0  # |KPI| and |castor|: a steering axis leaning further is no steering axis
MAX_WHEEL_ANGLE_DEG = 30.0  # |static camber| and |static toe| from the points
MAX_DAMPER_RATIO = 10.0  # wheel travel per unit of damper travel: a damper that barely moves


def axis_angles_ok(lower, upper):
    """|KPI| (front view) and |castor| (side view) of the axis lower-upper within MAX_AXIS_ANGLE_DEG.

    Rows whose axis does not point up are left to the check that says so (True here).
    """
    d = upper - lower
    up = d[:, 2] >= MIN_LENGTH_M
    limit = np.tan(np.radians(MAX_AXIS_ANGLE_DEG))
    with np.errstate(invalid="ignore", divide="ignore"):
        kpi_ok = np.abs(d[:, 1]) <= limit * d[:, 2]
        castor_ok = np.abs(d[:, 0]) <= limit * d[:, 2]
    return ~up | kpi_ok, ~up | castor_ok


def axis_angle_checks(lower, upper, names: str) -> list:
    kpi_ok, castor_ok = axis_angles_ok(lower, upper)
    return [
        (kpi_ok, f"implausible: the steering axis {names} leans more than {MAX_AXIS_ANGLE_DEG:g}° "
                 "in front view (|KPI|)"),
        (castor_ok, f"implausible: the steering axis {names} leans more than {MAX_AXIS_ANGLE_DEG:g}° "
                    "in side view (|castor|)"),
    ]  # fmt: skip


def outboard_of_axis(centre, lower, upper):
    """At the wheel centre's height the steering axis must not lie outboard of it (left corner)."""
    t = (centre[:, 2] - lower[:, 2]) / (upper[:, 2] - lower[:, 2])
    axis_y = lower[:, 1] + t * (upper[:, 1] - lower[:, 1])
    return axis_y - centre[:, 1] > -MIN_LENGTH_M
