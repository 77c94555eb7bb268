"""The differentiable graph: hardpoints and ay -> roll, wheel travel, tyre loads, rack force.

One :class:`AxleGraph` per problem (vehicle, tyre, loaded radius, static wheel angles); the
hardpoints are an input, so the same compiled graph serves every configuration of a sweep and
the inverse design.

Rack force (docs/model.md §5): the tyre loads on each wheel act at its contact point P, in the
ground frame rolled with the body: lateral force Fy toward the turn centre along the ground,
vertical force Fz along the ground normal n, aligning moment Mz about n. Their generalised force
on the rack travel s, at fixed strut length, is Q = sum (F . v_s + M . w_s), with v_s the velocity
of the knuckle's material point at P and w_s the knuckle's angular velocity per unit rack travel,
both by the implicit function theorem on the closure equations. The reported rack force is
-sign(steer per +s) Q: positive when it pushes the rack to steer out of the turn (centring).

The right corner is evaluated as the mirror image of the left one: mirrored, its ground rolls by
-phi, its rack travel is -s and its loads are mirrored, which makes Q exactly 0 at ay = 0.
"""

from __future__ import annotations

import math
from functools import cached_property

from suspopt import corners
from suspopt.core import maths as m
from suspopt.corners.base import (
    POSE_SIZE,
    STATE_SIZE,
    angular_velocity,
    ground_inboard,
    ground_normal,
    load_power,
    pose_origin,
    pose_quaternion,
    state_pose,
    state_strut_length,
)  # fmt: skip

TOL_M = 1e-12  # Newton stopping tolerance on the residual's inf-norm [m]: well below round-off of mm
ACCEPT_M = 1e-9  # a solution whose residual exceeds this is reported as failed [m] (1 nm)
MAX_ITER = 60  # Newton iterations; a converging solve needs fewer than 10

POINT = m.Layout(
    "rack_force_N", "rack_force_moment_N", "slip_deg", "travel_inner_mm", "travel_outer_mm",
    "fz_inner_N", "fz_outer_N", "fy_inner_N", "fy_outer_N", "mz_inner_Nm", "mz_outer_Nm",
    "strut_inner_mm", "strut_outer_mm", "residual", "inclination_inner_deg", "inclination_outer_deg",
    "slip_residual",
)  # fmt: skip
# the rack force at one ay, its derivative in ay and the point's residual: what locating the
# maximum needs (one formulation for the batch search, the nested rootfinder, the inverse NLP
# and the local sensitivities)
MAX_CONDITION = m.Layout("rack_force_N", "slope_N_per_mps2", "slip_deg", "residual")
CORNER = m.Layout("q_work_N", "q_moment_N", "steer_rate_rad_per_m", "travel_m", "residual")


def _turn_about(x, point, axis):
    """The pose rate of the knuckle turning at unit rate about the unit ``axis`` through ``point``."""
    e0, ev = pose_quaternion(x)[0], pose_quaternion(x)[1:4]
    return m.vertcat(m.cross(axis, pose_origin(x) - point), -0.5 * m.dot(axis, ev),
                     0.5 * (e0 * axis + m.cross(axis, ev)))  # fmt: skip


def _rack_force_by_moments(corner, x, contact, force, moment, energy=None):
    """The rack force's second method (docs/model.md §5): the tyre loads' moment about the
    corner's steering axis at pose x over the track-rod lever arm; ``energy`` (of the pose x) the
    rotational bushings' on the knuckle, whose moment about the axis is -dU/dphi (§12.6)."""
    lower, upper = corner.steering_axis(x)
    axis = m.unit(upper - lower)
    m_axis = m.dot(axis, m.cross(contact - lower, force) + moment)
    if energy is not None:
        m_axis = m_axis - m.jacobian(energy, x) @ _turn_about(x, lower, axis)
    outer = corner.outer_track_rod(x)
    rod = m.unit(outer - corner.inner_track_rod(0))
    return m_axis * rod[1] / m.dot(rod, m.cross(axis, outer - lower))


class AxleGraph:
    """CasADi functions of one problem; its design vector ``hp`` is an input everywhere: the 3 x points
    hardpoint coordinates [m] (``n_points``), then, for an axle problem with bushings, one factor per
    bushing rate (:meth:`~suspopt.io.problem.Problem.design_vector`); n_hp in all.

    The corner functions live here; the equations of the operating point are the load case's
    (``problem.load_case``), which reads ``vehicle``, ``tyre``, ``max_iter`` and
    ``held_coordinate`` and calls the solvers below.
    """

    max_iter = MAX_ITER
    held_coordinate = staticmethod(state_strut_length)

    def __init__(self, problem, side: str = "left"):
        v = problem.vehicle
        self.vehicle, self.tyre, self.load_case = v, problem.tyre, problem.load_case
        self.bushings = tuple(getattr(problem, "bushings", ()))
        self.loaded_radius_m = v.loaded_radius_mm * 1e-3
        kind = corners.get(problem.suspension).corner
        # the design vector: the hardpoint coordinates, then the factor of each bushing rate
        # (Problem.design_vector; none without bushings, nor for a whole car's rear corner)
        self.n_points = kind.n_coordinates
        rates = problem.rate_names() if hasattr(problem, "rate_names") else ()  # a rear corner's shape: none
        self.n_hp = self.n_points + len(rates)
        hp = m.sym("hp", self.n_hp)
        self.hp = hp
        points_hp = hp if self.n_hp == self.n_points else hp[: self.n_points]
        self.rate_factors = None if self.n_hp == self.n_points else hp[self.n_points :]
        # the right corner (used only to check the mirror construction) is built from the
        # mirrored hardpoints; its loads are then given in its own inboard/up directions
        self.inboard = 1.0 if side == "left" else -1.0
        corner_hp = points_hp if side == "left" else points_hp * m.DM([1, -1, 1] * (self.n_points // 3))
        self.corner = kind.build(
            corner_hp, self.loaded_radius_m, math.radians(problem.static_camber_deg),
            math.radians(problem.static_toe_deg), outboard=-self.inboard,
        )  # fmt: skip
        c = self.corner
        design_contact = c.contact_point(c.design_pose(), m.vertcat(0, 0, 1))
        self.ground_z = design_contact[2]
        self.roll_centre_z = c.design_roll_centre_z(design_contact)
        self.design_guess = m.Function(
            "design_guess", [hp], [m.vertcat(c.design_pose(), c.design_coordinate)]
        )

    # -- kinematics ---------------------------------------------------------------------------

    def ground_residual(self, x, roll, rc_z=None):
        """Distance of the contact point from the ground rolled by ``roll`` about the body point
        (y 0, z ``rc_z``), default the design roll centre [m]."""
        rc_z = self.roll_centre_z if rc_z is None else rc_z
        n = ground_normal(roll)
        p = self.corner.contact_point(x, n)
        return -m.sin(roll) * p[1] + m.cos(roll) * (p[2] - rc_z) - (self.ground_z - rc_z)

    @cached_property
    def kinematics(self):
        """(hp, strut_length, rack_travel, x0) -> pose x; strut length and rack travel in m."""
        x, ls = m.sym("x", POSE_SIZE), m.sym("ls", 2)
        g = m.Function("kin_g", [x, ls, self.hp], [self.corner.residual(x, ls[0], ls[1])])
        rf = m.rootfinder("kin", g, tol=TOL_M, max_iter=MAX_ITER)
        x0, hpm = m.msym("x0", POSE_SIZE), m.msym("hp", self.n_hp)
        length, travel = m.msym("L"), m.msym("s")
        sol = rf(x0, m.vertcat(length, travel), hpm)
        return m.Function("kinematics", [hpm, length, travel, x0], [sol])

    @cached_property
    def travel_solver(self):
        """(hp, wheel_travel, rack_travel, y0) -> (x, L): wheel-centre travel imposed [m]."""
        y, p = m.sym("y", STATE_SIZE), m.sym("p", 2)
        x, ls = state_pose(y), state_strut_length(y)
        res = m.vertcat(
            self.corner.residual(x, ls, p[1]),
            self.corner.wheel_centre(x)[2] - self.corner.points[self.corner.WHEEL_CENTRE][2] - p[0],
        )
        g = m.Function("travel_g", [y, p, self.hp], [res])
        rf = m.rootfinder("travel", g, tol=TOL_M, max_iter=MAX_ITER)
        y0, hpm = m.msym("y0", STATE_SIZE), m.msym("hp", self.n_hp)
        wheel, rack = m.msym("z"), m.msym("s")
        sol = rf(y0, m.vertcat(wheel, rack), hpm)
        return m.Function("travel_solver", [hpm, wheel, rack, y0], [sol])

    @cached_property
    def pose_points(self):
        """(hp, x) -> the corner's moved points by role, ground z up [m].

        Outputs are named: the moved knuckle points under their hardpoint names, ``axis_lower``
        and ``axis_upper`` (the steering axis), ``wheel_centre``, ``outer_track_rod``, ``axle``
        (the outboard spin axis), ``contact`` and ``roll_centre_z``; call
        :meth:`pose_point_values` to get them as a dict.
        """
        x = m.sym("x", POSE_SIZE)
        c = self.corner
        p = c.knuckle_points(x)
        p["axis_lower"], p["axis_upper"] = c.steering_axis(x)
        p["wheel_centre"], p["outer_track_rod"] = c.wheel_centre(x), c.outer_track_rod(x)
        p["contact"] = c.contact_point(x, m.vertcat(0, 0, 1))
        p["roll_centre_z"] = c.roll_centre_z(x, p["contact"])
        names = list(p)
        return m.Function("pose_points", [self.hp, x], [p[k] for k in names], ["hp", "x"], names)

    def pose_point_values(self, hp, x) -> dict:
        """Moved knuckle points, spin axis and contact point of pose x, by name (numbers) [m]."""
        out = self.pose_points.call({"hp": hp, "x": x})
        return {k: m.to_numpy(v).ravel() for k, v in out.items()}

    @cached_property
    def closure_residual(self):
        """(hp, x, strut_length, rack_travel) -> the seven closure residuals [m]."""
        x, ls = m.sym("x", POSE_SIZE), m.sym("ls", 2)
        return m.Function("closure", [self.hp, x, ls[0], ls[1]], [self.corner.residual(x, ls[0], ls[1])])

    @cached_property
    def roll_solver(self):
        """(hp, roll, y0) -> (x, L): the pose whose contact point lies on the rolled ground."""
        y, roll = m.sym("y", STATE_SIZE), m.sym("roll")
        x = state_pose(y)
        res = m.vertcat(self.corner.residual(x, state_strut_length(y), 0), self.ground_residual(x, roll))
        g = m.Function("roll_g", [y, roll, self.hp], [res])
        return m.rootfinder("roll", g, tol=TOL_M, max_iter=MAX_ITER)

    # -- rack force of one corner --------------------------------------------------------------

    @cached_property
    def corner_loads(self):
        """(hp, y, roll, loads) -> the CORNER outputs, by name.

        ``loads`` = [Fy toward the inboard side along the ground, Fz along the ground normal, Mz
        about it] [N, N m]. ``q_work_N`` is the generalised force on the rack travel by virtual
        work, ``q_moment_N`` the same by the moment about the steering axis over the track-rod
        lever arm (the cross-check), ``steer_rate_rad_per_m`` the yaw rate per unit rack travel,
        ``travel_m`` the wheel-centre travel.
        """
        c = self.corner
        y, roll, loads, s = m.sym("y", STATE_SIZE), m.sym("roll"), m.sym("loads", 3), m.sym("s")
        x, ls = state_pose(y), state_strut_length(y)
        closure = c.residual(x, ls, s)
        x_s = -m.solve(m.jacobian(closure, x), m.jacobian(closure, s))
        x_s = m.substitute(x_s, s, 0)
        contact, force, moment = self._tyre_loads(x, roll, loads)
        omega = angular_velocity(pose_quaternion(x), pose_quaternion(x_s))
        q_work = load_power(x, contact, force, moment)(x_s)
        q_moment = _rack_force_by_moments(c, x, contact, force, moment)  # the second method
        residual = m.norm_inf(m.vertcat(m.substitute(closure, s, 0), self.ground_residual(x, roll)))
        travel = c.wheel_centre(x)[2] - c.points[c.WHEEL_CENTRE][2]
        values = {"q_work_N": q_work, "q_moment_N": q_moment, "steer_rate_rad_per_m": omega[2],
                  "travel_m": travel, "residual": residual}  # fmt: skip
        return m.Function(
            "corner_loads", [self.hp, y, roll, loads], [values[k] for k in CORNER],
            ["hp", "y", "roll", "loads"], list(CORNER),
        )  # fmt: skip

    def _tyre_loads(self, x, roll, loads):
        """(contact point, force, moment) of ``loads`` = [Fy inboard, Fz, Mz] at pose x on the
        ground rolled by ``roll``: the tyre loads of the rigid and the compliant corner."""
        c = self.corner
        n = ground_normal(roll)
        if self.tyre.lateral_axis == "body":  # the thesis' loads act along the body's lateral
            lat = ground_inboard(roll, self.inboard)
        else:  # ISO-W: the lateral force acts along the wheel's own y_W, on the ground
            a = c.spin_axis(x)
            lat = -m.unit(a - m.dot(a, n) * n)
        return c.contact_point(x, n), loads[0] * lat + loads[1] * n, loads[2] * n

    # -- the compliant corner (docs/model.md §12.5) ---------------------------------------------

    @cached_property
    def compliant(self):
        """The corner in the problem's bushings (:class:`~suspopt.corners.compliance.CompliantCorner`),
        or None for a rigid corner."""
        from suspopt.corners.compliance import CompliantCorner

        return CompliantCorner(self.corner, self.bushings, self.rate_factors) if self.bushings else None

    @property
    def compliant_size(self) -> int:
        """Unknowns of one compliant corner: pose (7), held coordinate, deflections, multipliers (7)."""
        return STATE_SIZE + self.compliant.n_q + POSE_SIZE

    def _power(self, x, roll, loads):
        """The virtual power of the tyre loads for a pose rate xd, at the material point now at the
        contact patch."""
        return load_power(x, *self._tyre_loads(x, roll, loads))

    @cached_property
    def static_bushing_forces(self):
        """(hp, loads) -> (lam0, f0): the joint forces of the design pose under the tyre loads of
        the static state (as :attr:`corner_loads` takes them, on level ground) and each bushing's
        force there: the preload from which a load case measures the deflections, so that its
        static state is the rigid one."""
        c, cc, loads = self.corner, self.compliant, m.sym("loads", 3)
        x0 = c.design_pose()
        lam0, f0 = cc.static_forces(x0, c.design_coordinate, 0.0, self._power(x0, 0.0, loads))
        return m.Function("static_bushing_forces", [self.hp, loads], [lam0, f0])

    def compliant_corner(self, u, roll, loads, preload):
        """One compliant corner at its unknowns u = (x, L, q, lam) on the ground rolled by ``roll``
        under ``loads`` (as :attr:`corner_loads`): (its rows, the CORNER values).

        Rows: closure, pose, bushings (:meth:`CompliantCorner.loaded_equations`) and the contact
        point on the ground. ``q_work_N`` is the rack's holding force -J_s^T lam; ``q_moment_N``
        the moment about the steering axis of the displaced corner over its track-rod lever arm,
        which statics makes equal: a translational bushing carries no moment about the axis, a
        rotational one's (the top mount's conical rate; the pivots' load the wishbone, whose ball
        joint is on the axis) is -dU/dphi for a turn phi of the knuckle about the axis.
        """
        cc, n_q = self.compliant, self.compliant.n_q
        x, length, q, lam = u[0:POSE_SIZE], u[POSE_SIZE], u[STATE_SIZE:STATE_SIZE + n_q], u[STATE_SIZE + n_q:]
        eq = cc.loaded_equations(x, length, q, lam, 0.0, self._power(x, roll, loads), preload)
        ground = self.ground_residual(x, roll)
        rows = m.vertcat(eq["closure"], eq["pose"], eq["bushings"], ground)
        d = cc.displaced(q)
        contact, force, moment = self._tyre_loads(x, roll, loads)
        energy = cc.rotational_energy(x, q) if cc.has_rotational else None
        q_moment = _rack_force_by_moments(d, x, contact, force, moment, energy)
        xs, ss = m.sym("xs", POSE_SIZE), m.sym("ss")
        closure = d.residual(xs, length, ss)
        x_s = -m.solve(m.jacobian(closure, xs), m.jacobian(closure, ss))
        x_s = m.substitute(x_s, m.vertcat(xs, ss), m.vertcat(x, 0))
        omega = angular_velocity(pose_quaternion(x), pose_quaternion(x_s))
        c = self.corner
        values = {
            "q_work_N": eq["rack_force"],
            "q_moment_N": q_moment,
            "steer_rate_rad_per_m": omega[2],
            "travel_m": c.wheel_centre(x)[2] - c.points[c.WHEEL_CENTRE][2],
            "residual": m.norm_inf(rows),
        }  # fmt: skip
        return rows, values

    def corner_values(self, hp, y, roll, loads) -> dict:
        """:attr:`corner_loads` called by name: a dict of the CORNER outputs."""
        return self.corner_loads.call({"hp": hp, "y": y, "roll": roll, "loads": loads})

    @cached_property
    def inclination(self):
        """(hp, y, roll) -> the wheel's inclination to the rolled ground, asin(a . n) [rad].

        ``a`` is the corner's outboard spin axis: positive when the wheel top leans inboard,
        which is the ISO-W inclination of a left wheel (docs/model.md §4.2).
        """
        y, roll = m.sym("y", STATE_SIZE), m.sym("roll")
        gamma = m.asin(m.dot(self.corner.spin_axis(state_pose(y)), ground_normal(roll)))
        return m.Function("inclination", [self.hp, y, roll], [gamma])

    # -- the axle at one operating point: the load case's equations ---------------------------

    @cached_property
    def slip_solver(self):
        """(residual, rootfinder) of the load case's slip angle (:meth:`LoadCase.slip_solver`)."""
        return self.load_case.slip_solver(self)

    @cached_property
    def compliant_solver_functions(self):
        """(residual, rootfinder, values) of the axle with compliant corners
        (:meth:`~suspopt.loadcases.steady_turn.AxleSteadyTurn.compliant_solver`)."""
        return self.load_case.compliant_solver(self)

    @cached_property
    def point(self):
        """(hp [n_hp, m], ay [m/s²], alpha0 [deg]) -> the POINT column (read it with POINT.index)."""
        hp, ay, alpha0 = m.msym("hp", self.n_hp), m.msym("ay"), m.msym("alpha0")
        return m.Function(
            "axle_point", [hp, ay, alpha0], [POINT.stack(self.point_expression(hp, ay, alpha0))]
        )

    def point_expression(self, hp, ay, alpha0) -> dict:
        """The axle at one lateral acceleration, symbolic: a dict of the POINT quantities, as the
        problem's load case writes them (:meth:`LoadCase.point_expression`)."""
        return self.load_case.point_expression(self, hp, ay, alpha0)

    @cached_property
    def max_condition(self):
        """(hp, ay, alpha0) -> the MAX_CONDITION column: F, dF/day by AD, slip, residual.

        The one formulation of the rack-force maximum (dF/day = 0) that every caller uses: the
        batch search of :mod:`suspopt.model.performance`, the nested rootfinder of the performance
        function, the inverse NLP's stationarity condition and the local sensitivities.
        """
        hp, ay, alpha0 = m.msym("hp", self.n_hp), m.msym("ay"), m.msym("alpha0")
        out = self.point_expression(hp, ay, alpha0)  # inline, so AD differentiates only F
        force = out["rack_force_N"]
        values = {"rack_force_N": force, "slope_N_per_mps2": m.jacobian(force, ay),
                  "slip_deg": out["slip_deg"], "residual": out["residual"]}  # fmt: skip
        return m.Function("axle_slope", [hp, ay, alpha0], [MAX_CONDITION.stack(values)])


def design_factor_expressions(graph: AxleGraph, convention: str):
    """Design factors of the configuration ``graph.hp`` in DESIGN_FACTORS order [mm, deg]."""
    from suspopt.core.geometry import DESIGN_FACTORS, distance_to_line, steering_axis_factors, wheel_angles

    c = graph.corner
    lower, upper = c.design_steering_axis()
    values = steering_axis_factors(
        lower, upper, c.points[c.WHEEL_CENTRE], graph.loaded_radius_m, convention, 1.0
    )
    camber, toe = wheel_angles(c.spin_axis(c.design_pose()))
    deg = 180.0 / math.pi
    values.update({
        "camber_deg": deg * camber,
        "toe_deg": deg * toe,
        "roll_centre_height_mm": 1e3 * (graph.roll_centre_z - graph.ground_z),
        "steering_arm_mm": 1e3 * distance_to_line(c.points[c.OUTER_TRACK_ROD], lower, upper),
    })  # fmt: skip
    return m.vertcat(*[values[k] for k in DESIGN_FACTORS])


def kinematic_gains_function(graph: AxleGraph):
    """hp -> [camber gain, bump steer] at design [deg per mm of wheel travel], by AD."""
    from suspopt.core.geometry import wheel_angles

    hp, travel = m.msym("hp", graph.n_hp), m.msym("z")
    y = graph.travel_solver(hp, travel, 0, graph.design_guess(hp))
    x = m.sym("x", POSE_SIZE)
    camber, toe = wheel_angles(graph.corner.spin_axis(x))
    angles = m.Function("angles", [x, graph.hp], [m.vertcat(camber, toe)])(state_pose(y), hp)
    gains = m.jacobian(angles, travel) * (180.0 / math.pi) * 1e-3
    return m.Function("kinematic_gains", [hp, travel], [gains])
