"""The differentiable graph: hardpoints and ay -> roll, wheel travel, tyre loads, rack force.

One :class:`AxleGraph` per problem (vehicle, tyre, loaded radius, static wheel angles); the
hardpoints are an input, so the same compiled graph serves every configuration of a sweep and
the inverse design.

Rack force (MODEL.md section 4): the tyre loads on each wheel act at its contact point P, in the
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

from . import maths as m
from .geometry import roll_centre_z
from .kinematics import Corner, angular_velocity, ground_inboard, ground_normal
from .loadcase import G, axle_lateral_force_n, vertical_loads_n
from .tyre import aligning_moment, lateral_force

TOL_M = 1e-12  # Newton stopping tolerance on the residual's inf-norm [m]
ACCEPT_M = 1e-9  # a solution whose residual exceeds this is reported as failed [m]
MAX_ITER = 60

POINT_OUTPUTS = (
    "rack_force_N", "rack_force_moment_N", "slip_deg", "travel_inner_mm", "travel_outer_mm",
    "fz_inner_N", "fz_outer_N", "fy_inner_N", "fy_outer_N", "mz_inner_Nm", "mz_outer_Nm",
    "strut_inner_mm", "strut_outer_mm", "residual",
)  # fmt: skip


class AxleGraph:
    """CasADi functions of one problem; hardpoints ``hp`` (24, m) are an input everywhere."""

    def __init__(self, problem, side: str = "left"):
        v = problem.vehicle
        self.problem = problem
        self.mass = v.front_axle_mass_kg
        self.re = v.loaded_radius_mm * 1e-3
        self.roll_per_mps2 = math.radians(v.roll_gradient_deg_per_g) / G
        hp = m.sym("hp", 24)
        self.hp = hp
        # the right corner (used only to check the mirror construction) is built from the
        # mirrored hardpoints; its loads are then given in its own inboard/up directions
        self.inboard = 1.0 if side == "left" else -1.0
        corner_hp = hp if side == "left" else hp * m.DM([1, -1, 1] * 8)
        self.corner = Corner.build(
            corner_hp, self.re, math.radians(problem.static_camber_deg),
            math.radians(problem.static_toe_deg), outboard=-self.inboard,
        )  # fmt: skip
        c = self.corner
        pts = c.points
        design_contact = c.contact_point(c.design_pose(), m.vertcat(0, 0, 1))
        self.ground_z = design_contact[2]
        self.roll_centre_z = roll_centre_z(
            pts["h1"], pts["h2"], pts["h3"], pts["h4"], pts["h5"], design_contact
        )
        self.design_guess = m.Function(
            "design_guess", [hp], [m.vertcat(c.design_pose(), c.design_strut_length)]
        )

    # -- kinematics ---------------------------------------------------------------------------

    def _ground_residual(self, x, roll):
        n = ground_normal(roll)
        p = self.corner.contact_point(x, n)
        return (
            -m.sin(roll) * p[1]
            + m.cos(roll) * (p[2] - self.roll_centre_z)
            - (self.ground_z - self.roll_centre_z)
        )

    @cached_property
    def kinematics(self):
        """(hp, strut_length, rack_travel, x0) -> pose x; strut length and rack travel in m."""
        x, ls = m.sym("x", 7), m.sym("ls", 2)
        g = m.Function("kin_g", [x, ls, self.hp], [self.corner.residual(x, ls[0], ls[1])])
        rf = m.rootfinder("kin", g, tol=TOL_M, max_iter=MAX_ITER)
        x0, hpm, length, travel = m.msym("x0", 7), m.msym("hp", 24), m.msym("L"), m.msym("s")
        sol = rf(x0, m.vertcat(length, travel), hpm)
        return m.Function("kinematics", [hpm, length, travel, x0], [sol])

    @cached_property
    def travel_solver(self):
        """(hp, wheel_travel, rack_travel, y0) -> (x, L): wheel-centre travel imposed [m]."""
        y, p = m.sym("y", 8), m.sym("p", 2)
        x, ls = y[0:7], y[7]
        res = m.vertcat(
            self.corner.residual(x, ls, p[1]),
            self.corner.knuckle_points(x)["h8"][2] - self.corner.points["h8"][2] - p[0],
        )
        g = m.Function("travel_g", [y, p, self.hp], [res])
        rf = m.rootfinder("travel", g, tol=TOL_M, max_iter=MAX_ITER)
        y0, hpm, wheel, rack = m.msym("y0", 8), m.msym("hp", 24), m.msym("z"), m.msym("s")
        sol = rf(y0, m.vertcat(wheel, rack), hpm)
        return m.Function("travel_solver", [hpm, wheel, rack, y0], [sol])

    @cached_property
    def pose_points(self):
        """(hp, x) -> moved h3, h5, h6, h8, spin axis and contact point (ground z up) [m]."""
        x = m.sym("x", 7)
        p = self.corner.knuckle_points(x)
        outs = [p["h3"], p["h5"], p["h6"], p["h8"], p["axle"]]
        outs.append(self.corner.contact_point(x, m.vertcat(0, 0, 1)))
        return m.Function("pose_points", [self.hp, x], outs)

    @cached_property
    def closure_residual(self):
        """(hp, x, strut_length, rack_travel) -> the seven closure residuals [m]."""
        x, ls = m.sym("x", 7), m.sym("ls", 2)
        return m.Function("closure", [self.hp, x, ls[0], ls[1]], [self.corner.residual(x, ls[0], ls[1])])

    @cached_property
    def roll_solver(self):
        """(hp, roll, y0) -> (x, L): the pose whose contact point lies on the rolled ground."""
        y, roll = m.sym("y", 8), m.sym("roll")
        res = m.vertcat(self.corner.residual(y[0:7], y[7], 0), self._ground_residual(y[0:7], roll))
        g = m.Function("roll_g", [y, roll, self.hp], [res])
        return m.rootfinder("roll", g, tol=TOL_M, max_iter=MAX_ITER)

    # -- rack force of one corner --------------------------------------------------------------

    @cached_property
    def corner_loads(self):
        """(hp, y, roll, [Fy_inboard, Fz, Mz_up]) -> [Q, Q_moment, steer_rate, travel, residual].

        Q by virtual work, Q_moment by the moment about the steering axis over the track-rod
        lever arm (the cross-check), steer_rate = yaw rate per unit rack travel [rad/m].
        """
        c = self.corner
        y, roll, loads, s = m.sym("y", 8), m.sym("roll"), m.sym("loads", 3), m.sym("s")
        x, ls = y[0:7], y[7]
        closure = c.residual(x, ls, s)
        x_s = -m.solve(m.jacobian(closure, x), m.jacobian(closure, s))
        x_s = m.substitute(x_s, s, 0)
        n, lat = ground_normal(roll), ground_inboard(roll, self.inboard)
        contact = c.contact_point(x, n)
        om = x[0:3]
        omega = angular_velocity(x[3:7], x_s[3:7])
        v_contact = x_s[0:3] + m.cross(omega, contact - om)
        force = loads[0] * lat + loads[1] * n
        moment = loads[2] * n
        q_work = m.dot(force, v_contact) + m.dot(moment, omega)
        # second method: moments about the steering axis h3-h4, track-rod lever arm
        p = c.knuckle_points(x)
        axis = m.unit(c.points["h4"] - p["h3"])
        m_axis = m.dot(axis, m.cross(contact - p["h3"], force) + moment)
        rod = m.unit(p["h6"] - c.points["h7"])
        q_moment = m_axis * rod[1] / m.dot(rod, m.cross(axis, p["h6"] - p["h3"]))
        residual = m.norm_inf(m.vertcat(m.substitute(closure, s, 0), self._ground_residual(x, roll)))
        travel = p["h8"][2] - c.points["h8"][2]
        return m.Function(
            "corner_loads",
            [self.hp, y, roll, loads],
            [m.vertcat(q_work, q_moment, omega[2], travel, residual)],
        )

    # -- the axle at one lateral acceleration --------------------------------------------------

    @cached_property
    def slip_solver(self):
        """(residual, rootfinder) of the common slip angle: both tyres' Fy sum to m ay."""
        alpha, ay = m.sym("alpha"), m.sym("ay")
        fy = axle_lateral_force_n(self.problem, ay, alpha, m)
        g = m.Function("slip_g", [alpha, ay], [(fy - self.mass * ay) / (self.mass * G)])
        return g, m.rootfinder("slip", g, tol=1e-14, max_iter=MAX_ITER)

    @cached_property
    def point(self):
        """(hp [24, m], ay [m/s²], alpha0 [deg]) -> the POINT_OUTPUTS column."""
        hp, ay, alpha0 = m.msym("hp", 24), m.msym("ay"), m.msym("alpha0")
        return m.Function("axle_point", [hp, ay, alpha0], [self.point_expression(hp, ay, alpha0)])

    def point_expression(self, hp, ay, alpha0):
        prob = self.problem
        slip_g, slip_rf = self.slip_solver
        alpha = slip_rf(alpha0, ay)
        fz_in, fz_out = vertical_loads_n(prob, ay)
        fy_in = lateral_force(fz_in / 1e3, alpha, prob.lateral, m)
        fy_out = lateral_force(fz_out / 1e3, alpha, prob.lateral, m)
        mz_in = aligning_moment(fz_in / 1e3, alpha, prob.aligning, m)
        mz_out = aligning_moment(fz_out / 1e3, alpha, prob.aligning, m)
        roll = self.roll_per_mps2 * ay
        y0 = self.design_guess(hp)
        y_in = self.roll_solver(y0, roll, hp)
        y_out = self.roll_solver(y0, -roll, hp)
        # inner = left: Fy toward the turn centre is outboard (-y); mirrored outer: inboard
        c_in = self.corner_loads(hp, y_in, roll, m.vertcat(-fy_in, fz_in, mz_in))
        c_out = self.corner_loads(hp, y_out, -roll, m.vertcat(fy_out, fz_out, -mz_out))
        steer = m.sign(c_in[2])
        rack = -steer * (c_in[0] - c_out[0])
        rack_moment = -steer * (c_in[1] - c_out[1])
        # a sum, not fmax: fmax would hide a NaN from one wheel behind the other's number
        residual = c_in[4] + c_out[4] + m.fabs(slip_g(alpha, ay))
        out = m.vertcat(
            rack, rack_moment, alpha, 1e3 * c_in[3], 1e3 * c_out[3], fz_in, fz_out,
            fy_in, fy_out, mz_in, mz_out, 1e3 * y_in[7], 1e3 * y_out[7], residual,
        )  # fmt: skip
        return out

    @cached_property
    def point_slope(self):
        """(hp, ay, alpha0) -> [rack force, d rack force / d ay, residual], by AD."""
        hp, ay, alpha0 = m.msym("hp", 24), m.msym("ay"), m.msym("alpha0")
        out = self.point_expression(hp, ay, alpha0)  # inline, so AD differentiates only F
        return m.Function(
            "axle_slope", [hp, ay, alpha0], [m.vertcat(out[0], m.jacobian(out[0], ay), out[-1])]
        )


def design_factor_expressions(graph: AxleGraph, convention: str):
    """Design factors of the configuration ``graph.hp`` in DESIGN_FACTORS order [mm, deg]."""
    from .geometry import DESIGN_FACTORS, distance_to_line, steering_axis_factors, wheel_angles

    c = graph.corner
    pts = c.points
    values = steering_axis_factors(pts["h3"], pts["h4"], pts["h8"], graph.re, convention, 1.0)
    camber, toe = wheel_angles(c.knuckle_points(c.design_pose())["axle"])
    deg = 180.0 / math.pi
    values.update({
        "camber_deg": deg * camber,
        "toe_deg": deg * toe,
        "roll_centre_height_mm": 1e3 * (graph.roll_centre_z - graph.ground_z),
        "steering_arm_mm": 1e3 * distance_to_line(pts["h6"], pts["h3"], pts["h4"]),
    })  # fmt: skip
    return m.vertcat(*[values[k] for k in DESIGN_FACTORS])


def kinematic_gains_function(graph: AxleGraph):
    """hp -> [camber gain, bump steer] at design [deg per mm of wheel travel], by AD."""
    from .geometry import wheel_angles

    hp, travel = m.msym("hp", 24), m.msym("z")
    y = graph.travel_solver(hp, travel, 0, graph.design_guess(hp))
    x = m.sym("x", 7)
    camber, toe = wheel_angles(graph.corner.knuckle_points(x)["axle"])
    angles = m.Function("angles", [x, graph.hp], [m.vertcat(camber, toe)])(y[0:7], hp)
    gains = m.jacobian(angles, travel) * (180.0 / math.pi) * 1e-3
    return m.Function("kinematic_gains", [hp, travel], [gains])
