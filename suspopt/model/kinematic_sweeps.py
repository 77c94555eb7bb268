"""Kinematic sweeps of the front axle as Lotus Suspension Analysis prints them (docs/model.md §2.6).

Three tables, for every suspension type (the corner is seen only through its roles):

- **bump** (:func:`travel_curves`): both wheels move together; the row is indexed by the bump
  travel, the vertical travel of the contact point (not of the wheel centre), positive up;
- **steering** (:func:`steering_sweep`): the rack moves by s (positive toward +y) with both contact
  points held at their static height;
- **roll** (:func:`roll_sweep`): the body rolls by phi on flat ground (positive: the body's right
  side rises), both contact points on the ground, angles measured against the ground.

The right wheel is the left corner mirrored (y -> -y): its rack travel is -s and its roll -phi,
as in the load case (docs/model.md §5.2). Every position is solved from the previous one
(continuation outward from design, in substeps of at most MAX_SUBSTEP), with its own Newton
rootfinder built here from the corner's closure equations and one extra condition. A position
whose closure residual or extra condition exceeds ``ACCEPT_M`` is flagged (``converged`` false,
every value NaN), and so is the rest of its branch: beyond it the mechanism cannot be followed.

Definitions (left wheel, suspopt frame x rearward, y right, z up; mm and degrees):

- camber: the front-view angle of the wheel plane, the spin axis a projected on the y-z plane,
  ``-atan2(a_z, |a_y|)``, positive with the wheel top leaning outboard; toe: the top-view angle
  ``atan2(-a_x, |a_y|)``, positive toe-in;
- ``damper_ratio``: wheel (contact-point) travel per unit travel of the held suspension
  coordinate (the damper, for McPherson the strut), ``|d bump / d L|`` by the implicit function
  theorem on the closure at fixed rack;
- ``half_track_change_mm``: the contact point's outward lateral travel from design;
- ``mechanical_trail_mm``: in side view (x-z plane), the perpendicular distance from the contact
  point to the steering axis, positive when the axis meets the ground ahead of the contact point
  (Lotus' "mechanical trail": the castor trail at the ground times cos(castor));
- the kinematic roll centre: each wheel's line, in front view, through its contact point and
  perpendicular to the velocity in bump (d/dL at fixed rack) of the wheel's material point at the
  contact patch, so the line through the front-view instant centre (Lotus' construction; the
  geometric contact point, the wheel circle's lowest point, slides round the tyre as camber
  changes: its rate serves only the damper ratio, whose vertical part is the same); in the bump sweep
  the left line meets the mirrored right one on the centre plane, in roll the two lines meet
  off it;
- ``ackermann_pct``: 100 (d_i - d_o) / (d_i,ideal - d_o), d the steer angles (toe change from
  static, positive toward the turn) of the inner and outer wheel, d_i,ideal the inner angle whose
  wheel axis (top view, through the inner contact point) passes through the outer wheel's turn
  centre on the rear-axle line; ``turning_radius_mm`` is Lotus' turning radius, wheelbase
  (cot d_o + cot d_i) / 2 (the mean of the two wheels' distances along the rear-axle line to where
  their axes meet it), and ``turning_radius_outer_mm`` the distance of the outer contact point
  from its own turn centre (the column ``turning_radius_mm`` held before model version 4). All
  three need ``[vehicle] wheelbase_mm`` (without it the columns are left out); straight ahead
  they are undefined (NaN in a converged row).
"""

from __future__ import annotations

import math
import weakref

import numpy as np
import pandas as pd

from suspopt import corners
from suspopt.core import maths as m
from suspopt.core.geometry import STEERING_AXIS_FACTORS, design_factors
from suspopt.core.interrupts import check_interrupt
from suspopt.corners.base import STATE_SIZE, ground_normal, material_velocity, state_pose, state_strut_length
from suspopt.model.axle import ACCEPT_M, MAX_ITER, TOL_M, AxleGraph
from suspopt.model.engine import engine_for

DEFAULT_REACH_MM = 100.0  # the thesis' Figures 3.3 and 3.5 span +-100 mm of wheel travel
DEFAULT_STEP_MM = 2.0
DEFAULT_RACK_MM, DEFAULT_RACK_STEP_MM = 40.0, 2.0  # a rack sweep's default: +-40 mm of rack travel
DEFAULT_ROLL_DEG, DEFAULT_ROLL_STEP_DEG = 3.0, 0.5  # a roll sweep's default: about 0.6 g of body roll
MAX_SUBSTEP = {"bump": 5e-3, "rack": 5e-3, "roll": math.radians(0.5)}  # continuation substeps [m, rad]
_DEG = 180.0 / math.pi


def symmetric_grid(reach: float, step: float) -> np.ndarray:
    """0, +-step, +-2 step, ... inside +-reach, and +-reach itself: symmetric, design included."""
    k = int(math.floor(reach / step * (1 + 1e-12)))
    inner = step * np.arange(-k, k + 1)
    inner = inner[np.abs(inner) < reach * (1 - 1e-12)]
    return np.concatenate([[-reach], inner, [reach]])


def coordinate_column(problem) -> str:
    """Name of the held suspension coordinate's column: the strut or the damper length."""
    return corners.get(problem.suspension).held


def bump_columns(problem) -> tuple:
    return (
        "bump_travel_mm", "wheel_travel_mm", "rack_travel_mm", coordinate_column(problem),
        "camber_deg", "toe_deg", *STEERING_AXIS_FACTORS, "mechanical_trail_mm",
        "half_track_change_mm", "track_change_mm", "roll_centre_height_mm", "damper_ratio", "converged",
    )  # fmt: skip


STEERING_COLUMNS = (
    "rack_travel_mm", "toe_left_deg", "toe_right_deg", "camber_left_deg", "camber_right_deg",
    "ackermann_pct", "turning_radius_mm", "turning_radius_outer_mm", "converged",
)  # fmt: skip
ROLL_COLUMNS = (
    "roll_deg", "camber_left_deg", "camber_right_deg", "toe_left_deg", "toe_right_deg",
    "roll_centre_y_mm", "roll_centre_z_mm", "converged",
)  # fmt: skip
# what one solved state gives, read back by name
STATE = m.Layout(
    "contact", "contact_velocity", "material_velocity", "wheel_centre", "axis_lower", "axis_upper",
    "spin_axis", "residual", "coordinate",
)  # fmt: skip
_SIZES = {"residual": 1, "coordinate": 1}


class SweepSolvers:
    """Rootfinders and outputs of one corner for the three sweeps; ``hp`` is an input everywhere.

    - ``bump(y0, [bump, rack], hp)``: the state y = (x, L) whose contact point (ground normal z)
      lies ``bump`` [m] above its design height, rack at ``rack`` [m];
    - ``roll(y0, [phi, rc_z], hp)``: the state whose contact point lies on the ground rolled by
      ``phi`` [rad, the load case's sign: ground_normal(phi)] about the body point (y 0, z rc_z),
      rack at 0;
    - ``state(hp, y, rack, phi)``: the STATE quantities of a solved state (ground normal of phi).
    """

    def __init__(self, graph):
        c, hp = graph.corner, graph.hp
        up = m.vertcat(0, 0, 1)
        self.design_contact_z = graph.ground_z
        y, p = m.sym("y", STATE_SIZE), m.sym("p", 2)
        x, length = state_pose(y), state_strut_length(y)
        bump_res = m.vertcat(
            c.residual(x, length, p[1]), c.contact_point(x, up)[2] - self.design_contact_z - p[0]
        )
        self.bump = m.rootfinder(
            "sweep_bump", m.Function("sweep_bump_g", [y, p, hp], [bump_res]), tol=TOL_M, max_iter=MAX_ITER
        )
        roll_res = m.vertcat(c.residual(x, length, 0), graph.ground_residual(x, p[0], p[1]))
        self.roll = m.rootfinder(
            "sweep_roll", m.Function("sweep_roll_g", [y, p, hp], [roll_res]), tol=TOL_M, max_iter=MAX_ITER
        )
        self.roll_ground = m.Function("sweep_ground", [y, p, hp], [graph.ground_residual(x, p[0], p[1])])
        self.bump_height = m.Function(
            "sweep_height", [y, hp], [c.contact_point(x, up)[2] - self.design_contact_z]
        )
        # outputs of a solved state: the velocities in L (of the geometric contact point and of the
        # wheel's material point there) by the implicit function theorem on the closure at fixed rack
        s, phi = m.sym("s"), m.sym("phi")
        closure = c.residual(x, length, s)
        x_l = -m.solve(m.jacobian(closure, x), m.jacobian(closure, length))
        n = ground_normal(phi)
        contact = c.contact_point(x, n)
        lower, upper = c.steering_axis(x)
        values = {
            "contact": contact,
            "contact_velocity": m.jacobian(contact, x) @ x_l,
            "material_velocity": material_velocity(x, x_l, contact),
            "wheel_centre": c.wheel_centre(x),
            "axis_lower": lower,
            "axis_upper": upper,
            "spin_axis": c.spin_axis(x),
            "residual": m.norm_inf(closure),
            "coordinate": length,
        }
        self.state = m.Function("sweep_state", [hp, y, s, phi], [STATE.stack(values)])
        self.design_guess = graph.design_guess

    def values(self, hp, y, rack, phi=0.0) -> dict:
        column = m.to_numpy(self.state(hp, y, rack, phi)).ravel()
        check_interrupt()  # as after every solve: a signal noted meanwhile is acted on at once
        out, i = {}, 0
        for k in STATE:
            size = _SIZES.get(k, 3)
            out[k] = column[i : i + size] if size > 1 else float(column[i])
            i += size
        return out


_SOLVERS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def solvers_for(graph) -> SweepSolvers:
    """The (cached) sweep solvers of an axle graph."""
    if graph not in _SOLVERS:
        _SOLVERS[graph] = SweepSolvers(graph)
    return _SOLVERS[graph]


# -- continuation ------------------------------------------------------------------------------


def _branch(solve, ok, targets, y_start, max_step):
    """Solve ``targets`` (one branch, outward from 0) by continuation; [(y or None)] per target."""
    out, y, prev = [], y_start, 0.0
    for t in targets:
        n = max(1, math.ceil(abs(t - prev) / max_step * (1 - 1e-12)))
        for k in range(1, n + 1):
            tk = prev + (t - prev) * k / n
            y_new = m.to_numpy(solve(y, tk)).ravel()
            check_interrupt()  # a signal noted during the solve (CasADi would have swallowed it)
            if not (np.all(np.isfinite(y_new)) and ok(y_new, tk)):
                return out + [None] * (len(targets) - len(out))
            y = y_new
        out.append(y)
        prev = t
    return out


def continuation(solve, ok, targets, y0, max_step) -> dict:
    """{target: y or None} over both branches (>= 0 upward, < 0 downward) from design y0."""
    values = np.unique(np.asarray(targets, dtype=float))
    up, down = values[values >= 0], values[values < 0][::-1]
    found = dict(zip(up, _branch(solve, ok, up, y0, max_step), strict=True))
    found.update(zip(down, _branch(solve, ok, down, y0, max_step), strict=True))
    return found


# -- geometry of one wheel (numbers) -----------------------------------------------------------


def wheel_angles_fv(a) -> tuple[float, float]:
    """Camber (front view) and toe (top view) [deg] of an outboard spin axis a (either side)."""
    camber = -math.atan2(a[2], abs(a[1]))
    toe = math.atan2(-a[0], abs(a[1]))
    return _DEG * camber + 0.0, _DEG * toe + 0.0


def mechanical_trail(contact, lower, upper) -> float:
    """Side-view distance from the contact point to the steering axis, + when it meets ahead."""
    d, r = upper - lower, contact - lower
    return float((r[0] * d[2] - r[2] * d[0]) / math.hypot(d[0], d[2]))


def roll_centre_line_z(contact, velocity) -> float:
    """Where the front-view line through the contact point, perpendicular to its velocity, meets y=0."""
    return float(contact[2] + contact[1] * velocity[1] / velocity[2])


def line_meet(p1, v1, p2, v2):
    """Front-view intersection (y, z) of the lines through p_i perpendicular to v_i."""
    a = np.array([[v1[1], v1[2]], [v2[1], v2[2]]])
    b = np.array([v1[1] * p1[1] + v1[2] * p1[2], v2[1] * p2[1] + v2[2] * p2[2]])
    return np.linalg.solve(a, b)


def mirror(v):
    """v seen from the other side: y -> -y."""
    return np.array([v[0], -v[1], v[2]])


# -- the sweeps --------------------------------------------------------------------------------


def corner_graph(problem):
    """The graph of the problem's (front) corner: the axle engine's, or for a whole-car problem an
    AxleGraph of its own (the kinematics read the corner functions only, no load case)."""
    if problem.load_case.kind == "axle":
        return engine_for(problem).graph
    key = problem.model_key()
    if key not in _CORNER_GRAPHS:
        _CORNER_GRAPHS[key] = AxleGraph(problem)
    return _CORNER_GRAPHS[key]


_CORNER_GRAPHS: dict = {}


def _setup(problem, offsets):
    graph = corner_graph(problem)
    hp = problem.design_vector(offsets)
    sv = solvers_for(graph)
    y0 = m.to_numpy(sv.design_guess(hp)).ravel()
    return graph, hp, sv, y0


def bump_ok(sv, hp, rack):
    def ok(y, z):
        res = sv.values(hp, y, rack)["residual"]
        height = m.to_float(sv.bump_height(y, hp))
        return res <= ACCEPT_M and abs(height - z) <= ACCEPT_M and state_strut_length(y) > 0

    return ok


def roll_ok(sv, hp, rc_z):
    """Whether a state y is a closed corner on the ground rolled by phi about the roll centre at
    height ``rc_z``: the test of the roll sweep's continuation (and of the 3-D view's)."""

    def ok(y, phi):
        res = sv.values(hp, y, 0.0, phi)["residual"]
        ground = m.to_float(sv.roll_ground(y, m.vertcat(phi, rc_z), hp))
        return res <= ACCEPT_M and abs(ground) <= ACCEPT_M and state_strut_length(y) > 0

    return ok


def travel_curves(problem, offsets=None, travel_mm=None, rack_travel_mm: float = 0.0):
    """The bump sweep: design factors and Lotus' bump columns over contact-point travel.

    Parameters
    ----------
    travel_mm : array_like, optional
        Bump travel positions [mm]: the contact point's vertical travel from design, positive in
        bump; default -100 .. 100 in 2 mm steps.
    rack_travel_mm : float
        Rack position held during the sweep [mm].

    Returns
    -------
    pandas.DataFrame with :func:`bump_columns`; a position that could not be closed has
    ``converged`` false and NaN values.
    """
    graph, hp, sv, y0 = _setup(problem, offsets)
    if travel_mm is None:
        travel_mm = symmetric_grid(DEFAULT_REACH_MM, DEFAULT_STEP_MM)
    travel = np.asarray(travel_mm, dtype=float)
    rack = rack_travel_mm * 1e-3
    found = continuation(
        lambda y, z: sv.bump(y, m.vertcat(z, rack), hp), bump_ok(sv, hp, rack), travel * 1e-3, y0,
        MAX_SUBSTEP["bump"],
    )  # fmt: skip
    design = sv.values(hp, y0, 0.0)
    columns = bump_columns(problem)
    coordinate = coordinate_column(problem)
    loaded_radius_mm = problem.vehicle.loaded_radius_mm
    rows = []
    for t in travel:
        y = found[t * 1e-3]
        row = {"bump_travel_mm": t, "rack_travel_mm": rack_travel_mm, "converged": y is not None}
        if y is not None:
            v = sv.values(hp, y, rack)
            lower, upper, centre, contact = (
                v[k] * 1e3 for k in ("axis_lower", "axis_upper", "wheel_centre", "contact")
            )
            f = design_factors(lower, upper, centre, loaded_radius_mm)
            row.update({k: f[k] for k in STEERING_AXIS_FACTORS})
            row["camber_deg"], row["toe_deg"] = wheel_angles_fv(v["spin_axis"])
            row["wheel_travel_mm"] = centre[2] - design["wheel_centre"][2] * 1e3
            row[coordinate] = v["coordinate"] * 1e3
            row["mechanical_trail_mm"] = mechanical_trail(contact, lower, upper)
            row["half_track_change_mm"] = design["contact"][1] * 1e3 - contact[1]
            row["track_change_mm"] = 2.0 * row["half_track_change_mm"]
            rc = roll_centre_line_z(v["contact"], v["material_velocity"])
            row["roll_centre_height_mm"] = 1e3 * (rc - v["contact"][2])
            row["damper_ratio"] = abs(v["contact_velocity"][2])
        rows.append(row)
    return pd.DataFrame(rows, columns=list(columns))


def _steer_angles(toe_left, toe_right, toe0):
    """Steer angles toward +y (a right turn) of the left and right wheel [deg]."""
    return toe_left - toe0, -(toe_right - toe0)


WHEELBASE_COLUMNS = ("ackermann_pct", "turning_radius_mm", "turning_radius_outer_mm")


def lotus_turning_radius(d_outer_deg, d_inner_deg, wheelbase_mm) -> float:
    """Lotus' turning radius [mm]: wheelbase (cot d_outer + cot d_inner) / 2, steer angles [deg]."""
    cot_outer, cot_inner = (1.0 / math.tan(math.radians(d)) for d in (d_outer_deg, d_inner_deg))
    return 0.5 * wheelbase_mm * (cot_outer + cot_inner)


def ackermann(contact_left, contact_right, toe_left, toe_right, toe0, wheelbase_mm):
    """Ackermann %, Lotus' turning radius and the outer wheel's [mm] (module docstring); NaN straight
    ahead.

    Contact points [mm] of the left and right wheel (suspopt frame), toe [deg] as in the table.
    """
    d_left, d_right = _steer_angles(toe_left, toe_right, toe0)
    if wheelbase_mm is None or d_left + d_right == 0:
        return math.nan, math.nan, math.nan
    right_turn = d_left + d_right > 0
    # (forward, toward the turn) coordinates; the rear axle lies a wheelbase behind the front
    side = 1.0 if right_turn else -1.0
    outer, inner = (contact_left, contact_right) if right_turn else (contact_right, contact_left)
    d_outer = math.radians(side * (d_left if right_turn else d_right))
    d_inner = math.radians(side * (d_right if right_turn else d_left))
    rear = -(0.5 * (contact_left[0] + contact_right[0]) + wheelbase_mm)
    f_o, l_o, f_i, l_i = -outer[0], side * outer[1], -inner[0], side * inner[1]
    if d_outer <= 0:
        return math.nan, math.nan, math.nan
    centre_l = l_o + (f_o - rear) / math.tan(d_outer)
    ideal = math.atan2(f_i - rear, centre_l - l_i)
    radius = (f_o - rear) / math.sin(d_outer)
    # an inner wheel not steered toward the turn has no axis line meeting the rear axle inside it
    lotus = math.nan
    if d_inner > 0:
        lotus = lotus_turning_radius(math.degrees(d_outer), math.degrees(d_inner), wheelbase_mm)
    return 100.0 * (d_inner - d_outer) / (ideal - d_outer), lotus, radius


def steering_sweep(problem, offsets=None, rack_mm=None):
    """The rack sweep with both contact points at their static height (STEERING_COLUMNS).

    ``ackermann_pct``, ``turning_radius_mm`` and ``turning_radius_outer_mm`` are left out when the
    problem has no ``[vehicle] wheelbase_mm``.
    """
    graph, hp, sv, y0 = _setup(problem, offsets)
    if rack_mm is None:
        rack_mm = symmetric_grid(DEFAULT_RACK_MM, DEFAULT_RACK_STEP_MM)
    rack = np.asarray(rack_mm, dtype=float)
    targets = np.concatenate([rack, -rack]) * 1e-3

    def ok(y, s):
        res = sv.values(hp, y, s)["residual"]
        return (
            res <= ACCEPT_M
            and abs(m.to_float(sv.bump_height(y, hp))) <= ACCEPT_M
            and state_strut_length(y) > 0
        )

    found = continuation(
        lambda y, s: sv.bump(y, m.vertcat(0.0, s), hp), ok, targets, y0, MAX_SUBSTEP["rack"]
    )
    toe0 = wheel_angles_fv(sv.values(hp, y0, 0.0)["spin_axis"])[1]
    wheelbase = problem.vehicle.wheelbase_mm
    rows = []
    for s in rack:
        y_left, y_right = found[s * 1e-3], found[-s * 1e-3]
        row = {"rack_travel_mm": s, "converged": y_left is not None and y_right is not None}
        if row["converged"]:
            left, right = sv.values(hp, y_left, s * 1e-3), sv.values(hp, y_right, -s * 1e-3)
            row["camber_left_deg"], row["toe_left_deg"] = wheel_angles_fv(left["spin_axis"])
            row["camber_right_deg"], row["toe_right_deg"] = wheel_angles_fv(right["spin_axis"])
            row["ackermann_pct"], row["turning_radius_mm"], row["turning_radius_outer_mm"] = ackermann(
                left["contact"] * 1e3, mirror(right["contact"]) * 1e3, row["toe_left_deg"],
                row["toe_right_deg"], toe0, wheelbase,
            )  # fmt: skip
        rows.append(row)
    # the ideal inner angle and the turn centre need the wheelbase: without it both are left out
    columns = [c for c in STEERING_COLUMNS if wheelbase is not None or c not in WHEELBASE_COLUMNS]
    return pd.DataFrame(rows, columns=columns)


def static_roll_centre_z(sv, hp, y0) -> float:
    """Height z of the static kinematic roll centre in the body frame [m]."""
    v = sv.values(hp, y0, 0.0)
    return roll_centre_line_z(v["contact"], v["material_velocity"])


def _ground_frame(phi):
    """Ground frame of the left wheel's rolled ground: along it (toward +y) and its normal."""
    n = m.to_numpy(ground_normal(phi)).ravel()
    return np.array([0.0, n[2], -n[1]]), n


def _against_ground(a, phi):
    """A body-frame vector in the rolled ground's frame (x, along the ground, normal)."""
    along, n = _ground_frame(phi)
    return np.array([a[0], a @ along, a @ n])


def roll_sweep(problem, offsets=None, roll_deg=None):
    """Body roll on flat ground (ROLL_COLUMNS); positive roll raises the body's right side.

    The body rolls about its static kinematic roll centre (a point fixed in the body on the
    centre plane); each contact point lies on the ground. The roll centre in roll is where the
    two wheels' lines meet, given along the ground from where the body's centre plane meets it
    (positive toward the right) and as height above the ground.
    """
    graph, hp, sv, y0 = _setup(problem, offsets)
    if roll_deg is None:
        roll_deg = symmetric_grid(DEFAULT_ROLL_DEG, DEFAULT_ROLL_STEP_DEG)
    roll = np.asarray(roll_deg, dtype=float)
    rc_z = static_roll_centre_z(sv, hp, y0)
    # the left wheel sees the ground rolled by -phi (the load case's sign), the mirrored right +phi
    targets = np.concatenate([-roll, roll]) * (math.pi / 180.0)

    found = continuation(
        lambda y, phi: sv.roll(y, m.vertcat(phi, rc_z), hp), roll_ok(sv, hp, rc_z), targets, y0,
        MAX_SUBSTEP["roll"],
    )  # fmt: skip
    rows = []
    for r in roll:
        phi = math.radians(r)
        y_left, y_right = found[-phi], found[phi]
        row = {"roll_deg": r, "converged": y_left is not None and y_right is not None}
        if row["converged"]:
            left, right = sv.values(hp, y_left, 0.0, -phi), sv.values(hp, y_right, 0.0, phi)
            row["camber_left_deg"], row["toe_left_deg"] = wheel_angles_fv(
                _against_ground(left["spin_axis"], -phi)
            )
            row["camber_right_deg"], row["toe_right_deg"] = wheel_angles_fv(
                _against_ground(right["spin_axis"], phi)
            )
            centre = line_meet(
                left["contact"], left["material_velocity"],
                mirror(right["contact"]), mirror(right["material_velocity"]),
            )  # fmt: skip
            along, n = _ground_frame(-phi)
            # where the centre plane y = 0 meets the ground (the left contact point lies on it)
            origin = np.array([0.0, 0.0, (n @ left["contact"]) / n[2]])
            rel = np.array([0.0, centre[0], centre[1]]) - origin
            row["roll_centre_y_mm"] = 1e3 * (rel @ along) + 0.0
            row["roll_centre_z_mm"] = 1e3 * (rel @ n)
        rows.append(row)
    return pd.DataFrame(rows, columns=list(ROLL_COLUMNS))


def first_failure(df, index: str) -> str:
    """'' when every row converged; otherwise how far the sweep got, naming the column."""
    bad = int((~df["converged"]).sum())
    if not bad:
        return ""
    reached = df.loc[df["converged"], index]
    label = index.removesuffix("_mm").removesuffix("_deg").replace("_", " ")
    unit = "mm" if index.endswith("_mm") else "deg"
    where = f"beyond {label} {reached.min():g} .. {reached.max():g} {unit}" if len(reached) else "at all"
    return f"FAILED at {bad} of {len(df)} positions: no closed geometry {where}"
