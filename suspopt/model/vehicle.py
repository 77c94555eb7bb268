"""The whole car in a steady turn: four corners on their springs, one CasADi rootfinder.

Frame: the body's (x rearward, y right, z up); the turn is a steady LEFT turn (centre toward -y).
The ground is seen from the body: its normal n(roll, pitch) and the distance d of the centre of
gravity G above it, heave = d - d0. Roll > 0 drops the ground's left side (the body leans to the
right, outward); pitch > 0 drops its rear side (the nose dives). The left corners are the given
ones; each right corner is its left one evaluated in the mirror frame (y -> -y): mirrored ground,
rack travel -s, mirrored loads, as in :class:`~suspopt.model.axle.AxleGraph`.

Unknowns (41): heave, roll, pitch, the rack travel s, the body slip angle beta at G, each corner's
state y = (pose, held coordinate L) and each wheel's vertical load Fz. Equations (41): per corner
its closure (7), its contact point on the ground (1), the equilibrium of its held coordinate (1):
the virtual work of its tyre loads, spring and anti-roll bar per unit dL at fixed rack travel;
for the car (5): the tyre forces normal to G's velocity sum to m ay, their normal components to
m g, and their moments about G vanish. The equations are in docs/model.md ("Whole car"). A corner
in bushings adds its deflections and joint forces to its state and its equilibrium to its rows
(:class:`~suspopt.corners.compliance.CompliantCorner`, docs/model.md §12.7).

:class:`VehicleGraph` builds the symbolic residual (the front hardpoints an input, so derivatives
reach the design) and a numeric driver, :meth:`VehicleGraph.solve`, which continues the solution
along an ay grid, checks every solution's residual itself and finds the grip limit as the fold
of the curve (pseudo-arclength continuation through it, then day/dp = 0 in one family).
"""

from __future__ import annotations

import logging
import math
import threading
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from suspopt import corners
from suspopt.core import maths as m
from suspopt.corners.base import (
    POSE_SIZE,
    STATE_SIZE,
    angular_velocity,
    load_power,
    material_velocity,
    pose_origin,
    pose_quaternion,
)
from suspopt.corners.compliance import CompliantCorner
from suspopt.model import vehicle_newton

log = logging.getLogger("suspopt")
G = 9.81  # [m/s²], as the axle load case
TOL = 1e-13  # Newton's stopping tolerance on the scaled residual's inf-norm
STEP_TOL = 1e-12  # and on its step's (fast_newton's default)
ACCEPT = 1e-9  # a solution whose scaled residual exceeds this is reported as failed
MAX_ITER = 40
GRIP_TOL_MPS2 = 1e-6  # a curve that ends without a fold: its end to this [m/s²]
GRIP_MAX_MPS2 = 50.0  # the search for the fold above the grid stops here (5 g)
GRIP_STEP_MPS2 = 2.0  # the first continuation step toward the fold from a single point [m/s²]
FOLD_TOL = 1e-9  # the fold's regula falsi stops when its parameter moves less (ay then moves ~1e-18)
FOLD_MAX_ITER = 60
FOLD_NEWTON_ITER = 5  # Newton's iterations in the fold search: a step from its predictor needs fewer
# beyond the fold Newton ends near it (the least residual in that family), at an ay that the next
# steps aim FOLD_AIM of the way to, until they are within FOLD_NEAR_MPS2 of it
FOLD_AIM = 0.9
FOLD_NEAR_MPS2 = 1e-4
# a step whose Newton moved farther than this share of the step from its predictor left the curve
# (another branch of solutions, with a fold of its own): it counts as failed
FOLD_JUMP = 0.5
WHEELS = ("fl", "fr", "rl", "rr")
MIRROR = (1.0, -1.0, 1.0)
_DEG = 180.0 / math.pi
# unknowns: body (5), then the four states, then the four loads [kN]; a state is (pose, held
# coordinate), and for a corner in bushings also its deflections [m] and joint forces [kN]
# (:attr:`VehicleGraph.n_unknowns`: 41 for a rigid car)
BODY = ("heave_m", "roll_rad", "pitch_rad", "rack_m", "beta_rad")
PER_WHEEL = ("fz_N", "fy_N", "mz_Nm", "slip_deg", "steer_deg", "camber_deg", "travel_mm",
             "contact_x_mm", "contact_y_mm", "contact_z_mm", "q_N")  # fmt: skip
OUTPUTS = (
    "sw_angle_deg", "rack_travel_mm", "body_slip_deg", "roll_deg", "heave_mm", "pitch_deg",
    "rack_force_N", "drag_N", "mean_front_steer_deg", "mean_rear_steer_deg",
    "front_roll_centre_height_mm", "rear_roll_centre_height_mm",
    *[f"{w}_{k}" for w in WHEELS for k in PER_WHEEL],
)  # fmt: skip
OUT = m.Layout(*OUTPUTS)
# the outputs whose rates the driver reads: the on-centre performance, the rack force's maximum
RATES = m.Layout("sw_angle_deg", "mean_front_steer_deg", "roll_deg", "rack_force_N")
_RACK = RATES.index("rack_force_N")
_FORCE = OUT.index("rack_force_N")


def _mirror(v):
    return m.vertcat(v[0], -v[1], v[2])


def ground_normal(roll, pitch):
    """Unit normal of the ground seen from the body (module docstring for the signs)."""
    return m.vertcat(m.sin(pitch) * m.cos(roll), -m.sin(roll), m.cos(pitch) * m.cos(roll))


@dataclass
class _Axle:
    """An axle: its left corner (built once; the right is its mirror image), tyre, spring, bar."""

    corner: object
    rack: bool  # steered: the front; the rear's inner track-rod point is fixed (rack travel 0)
    tyre: object
    spring_N_per_m: float
    free_length_m: object  # None until the design preload sets it [m]
    design_contact: object  # the left contact point at design, ground z up [m]
    bar_N_per_m: object  # the bar's rate at the wheels k_w [N/m]
    compliant: CompliantCorner | None = None  # the corner in its bushings; None: rigid
    pivots: tuple = tuple(range(POSE_SIZE))  # the row order of its closure's eliminations (lu_solve)

    @property
    def state_size(self) -> int:
        """(pose, L), and with bushings their deflections and one joint force per closure row."""
        return STATE_SIZE + (self.compliant.n_q + POSE_SIZE if self.compliant else 0)

    @property
    def track_m(self):
        return -2 * self.design_contact[1]

    @property
    def design_wheel_z(self):
        return self.corner.wheel_centre(self.corner.design_pose())[2]


@dataclass(slots=True)
class _Point:
    """A point solved in the family e.w = p (w = (z, ay)): its unknowns, outputs, residual's
    inf-norm, whether it converged, and the family's tangent there (along ay: (dz/day, 1), and the
    RATES outputs' rates dRATES/day)."""

    z: np.ndarray
    ay: float
    out: np.ndarray
    residual: float
    ok: bool
    dw: np.ndarray
    dout: np.ndarray


@dataclass
class VehicleCurve:
    """The solved curve: one value per ay in ``columns`` (NaN where ``converged`` is False)."""

    ay_mps2: np.ndarray
    columns: dict
    converged: np.ndarray
    residual: np.ndarray
    grip_limit_mps2: float = math.nan
    performance: dict = field(default_factory=dict)
    states: list = field(default_factory=list, repr=False)  # the unknown vectors (None where failed)
    points: list = field(default_factory=list, repr=False)  # each with its tangent (None where failed)
    # SPP name -> why it is None (a window beyond the curve, a maximum not located)
    failures: dict = field(default_factory=dict)
    # where the maximum rack force lies: "stationary" (dF/day = 0 between grid points) or "end"
    # (the force still rises at the curve's last converged ay); "" where it was not located
    maximum_at: str = ""


class VehicleGraph:
    """The whole car: front corner (hardpoints ``hp`` symbolic), rear corner (numbers), car data.

    ``front_suspension``: the front corner's type name; ``front_tyre`` and the front's static
    camber and toe [deg] (its loaded radius is ``car.loaded_radius_mm``); ``rear`` a
    :class:`~suspopt.loadcases.whole_car.RearAxle`; ``car`` a :class:`Car`; ``front_setup`` an
    :class:`AxleSetup`; ``steering`` a :class:`Steering`; ``front_bushings`` the front corner's
    :class:`~suspopt.corners.compliance.Bushing` s (the rear's are ``rear.bushings``): a corner with
    bushings is compliant (docs/model.md §12.7); with ``rate_factors`` the input ``hp`` is the
    design vector, the front hardpoints followed by a factor per front bushing rate (§12.8). With
    ``compiled`` the numeric driver
    (:meth:`solve`) runs its two functions compiled to C, cached as the axle's graphs are (the
    first build on a machine takes about a minute); the symbolic functions stay symbolic.
    """

    def __init__(self, front_suspension, front_tyre, car, front_setup, rear, steering,
                 front_static_camber_deg=0.0, front_static_toe_deg=0.0, compiled: bool = False,
                 front_bushings=(), rate_factors: bool = False, front_design_hp=None,
                 pivots: tuple | None = None):  # fmt: skip
        from suspopt.corners.hardpoints import flat_m

        self.compiled = compiled
        self._local = threading.local()
        self.car, self.steering, self.rear = car, steering, rear
        self.mass = car.mass_kg
        self.weight = self.mass * G
        self.speed = car.speed_mps
        kind = corners.get(front_suspension).corner
        self.front_kind = front_suspension
        self.front_static_deg = (front_static_camber_deg, front_static_toe_deg)
        # with ``rate_factors`` the input is the design vector: the front hardpoints, then a factor
        # per front bushing rate (docs/model.md §12.8)
        n_factors = 2 * len(front_bushings) if rate_factors else 0
        self.n_hp = kind.n_coordinates + n_factors
        self.hp = m.sym("hp", self.n_hp)
        front_hp = self.hp[: kind.n_coordinates] if n_factors else self.hp
        factors = self.hp[kind.n_coordinates :] if n_factors else None
        front = kind.build(front_hp, car.loaded_radius_mm * 1e-3, math.radians(front_static_camber_deg),
                           math.radians(front_static_toe_deg), outboard=-1.0)  # fmt: skip
        rear_kind = corners.get(rear.suspension).corner
        rear_hp = m.DM(flat_m(rear.points_mm))
        back = rear_kind.build(rear_hp, rear.loaded_radius_mm * 1e-3, math.radians(rear.static_camber_deg),
                               math.radians(rear.static_toe_deg), outboard=-1.0)  # fmt: skip
        # each corner's 7x7 eliminations pivot as at its design pose: the rear's points are numbers,
        # the front's are the symbols hp, so its order is that at ``front_design_hp`` (natural without)
        self.front_design_hp = None if front_design_hp is None else np.asarray(front_design_hp, dtype=float)
        # the pivot orders (front 7x7, rear 7x7, front axle block, rear axle block): given, or
        # threshold partial pivoting at the design (:meth:`pivot_orders`); the front's 7x7 in the
        # natural order without a design (its points are symbols)
        self._given = pivots
        if pivots is None:
            front_order = tuple(range(POSE_SIZE)) if front_design_hp is None else front_pivots(
                front_suspension, front_design_hp, car, front_static_camber_deg, front_static_toe_deg
            )
            pivots = (front_order, closure_pivots(back))
        self.orders = tuple(pivots)
        pivots = {"front": pivots[0], "rear": pivots[1]}
        self.axles = {}
        for name, c, tyre, setup, rack, bushings in (
            ("front", front, front_tyre, front_setup, True, front_bushings),
            ("rear", back, rear.tyre, rear.setup, False, rear.bushings),
        ):
            free = setup.spring_free_length_mm
            contact = c.contact_point(c.design_pose(), m.vertcat(0, 0, 1))
            # roll stiffness at the wheels K [N m/rad] = k_w track² (equal and opposite forces k_w dz)
            bar = setup.anti_roll_bar_Nm_per_deg * _DEG / (2 * contact[1]) ** 2
            self.axles[name] = _Axle(c, rack, tyre, setup.spring_rate_N_per_mm * 1e3,
                                     None if free is None else free * 1e-3, contact, bar,
                                     CompliantCorner(c, bushings, factors if rack else None)
                                     if bushings else None, pivots[name])  # fmt: skip
        # where each wheel's state starts in z, and the number of unknowns
        sizes = [self._corner_of(w).state_size for w in WHEELS]
        self._starts = [len(BODY) + sum(sizes[:i]) for i in range(4)]
        self.n_unknowns = len(BODY) + sum(sizes) + 4
        self._e_ay = np.eye(self.n_unknowns + 1)[-1]  # the family e.w = ay: the curve along ay
        self._w = self.n_unknowns + 1  # w = (z, ay)
        self._out_end = self._w + len(OUT)  # where OUT ends in the column of :attr:`_arc`
        self._preload = {}  # wheel -> its bushings' forces f0 at the static design state
        # the design ground: through the front and rear design contact points (level if they agree)
        cf, cr = self.axles["front"].design_contact, self.axles["rear"].design_contact
        self.design_pitch = -m.atan((cr[2] - cf[2]) / (cr[0] - cf[0]))
        n0 = ground_normal(0, self.design_pitch)
        along = m.vertcat(m.cos(self.design_pitch), 0, -m.sin(self.design_pitch))
        a, h = car.cog_behind_front_axle_mm * 1e-3, car.cog_height_mm * 1e-3
        self.cog = m.vertcat(cf[0], 0, cf[2]) + a * along + h * n0
        self.design_height = h
        self.wheelbase = car.wheelbase_mm * 1e-3
        self._design_preload()

    # -- the wheels -----------------------------------------------------------------------------

    def _corner_of(self, wheel):
        return self.axles["front" if wheel[0] == "f" else "rear"]

    def _wheel(self, wheel, y, n, s, v_cog, yaw_rate, fz, bar_force):
        """One wheel at state y: its loads, slip, angles and the generalised force on its L.

        Everything is in the body frame except the corner's own functions, which see the right
        wheels in the mirror frame. ``bar_force`` is the anti-roll bar's force up on its contact
        point [N]. A compliant corner's ``closure`` is its closure, pose and bushing rows
        (:meth:`~suspopt.corners.compliance.CompliantCorner.loaded_equations`) and its ``q`` the
        balance of its held coordinate, spring against joint forces.
        """
        ax = self._corner_of(wheel)
        c, cc = ax.corner, ax.compliant
        right = wheel[1] == "r"
        flip = _mirror if right else (lambda v: v)
        x, length = y[:POSE_SIZE], y[POSE_SIZE]
        rack = (-s if right else s) if ax.rack else 0
        n_c = flip(n)  # the ground normal the corner sees
        contact_c = c.contact_point(x, n_c)
        if cc is None:
            closure = c.residual(x, length, rack)
        else:
            deflection, lam = y[STATE_SIZE : STATE_SIZE + cc.n_q], 1e3 * y[STATE_SIZE + cc.n_q :]
        contact, spin = flip(contact_c), flip(c.spin_axis(x))  # body frame, spin axis outboard
        heading = m.cross(n, spin) if right else m.cross(spin, n)  # forward on the ground
        heading = m.unit(heading)
        v = v_cog + yaw_rate * m.cross(n, contact - self.cog)
        slip_deg = _DEG * m.atan2(m.dot(n, m.cross(v, heading)), m.dot(v, heading))
        lean = m.asin(m.dot(spin, n))  # > 0: the wheel top leans inboard
        tyre = ax.tyre
        gamma = (-lean if right else lean) if tyre.feels_inclination else 0.0
        fy, mz = tyre.loads(fz, slip_deg, gamma, "outer" if right else "inner", m)
        if tyre.lateral_axis == "body":
            lat = m.vertcat(0, -1, 0)
            lat = m.unit(lat - m.dot(lat, n) * n)
        else:
            lat = m.cross(n, heading)
        force, moment = fy * lat + fz * n, mz * n
        # virtual work on L at fixed rack travel, in the corner's frame (a moment mirrors with -1)
        xs, ls = m.sym("xs", POSE_SIZE), m.sym("ls")
        cl = c.residual(xs, ls, rack) if cc is None else cc.residual(xs, deflection, ls, rack)
        x_l = -m.lu_solve(m.jacobian(cl, xs), m.jacobian(cl, ls), ax.pivots)
        x_l = m.substitute(x_l, m.vertcat(xs, ls), m.vertcat(x, length))
        omega = angular_velocity(pose_quaternion(x), pose_quaternion(x_l))
        v_l = pose_origin(x_l) + m.cross(omega, contact_c - pose_origin(x))
        load_c = flip(force) + m.vertcat(0, 0, bar_force)
        moment_c = -flip(moment) if right else moment
        power = load_power(x, contact_c, load_c, moment_c)  # at the wheel's material point
        extra = {}
        if cc is None:
            q_tyre = m.dot(load_c, v_l) + m.dot(moment_c, omega)
            q = q_tyre + ax.spring_N_per_m * (ax.free_length_m - length)
        else:
            eq = cc.loaded_equations(x, length, deflection, lam, rack, power, self._preload.get(wheel))
            closure = m.vertcat(eq["closure"], eq["pose"], eq["bushings"])
            q = ax.spring_N_per_m * (ax.free_length_m - length) - eq["length"]
            extra = {"rack_force": eq["rack_force"], "deflection": deflection, "contact_c": contact_c}
        travel = c.wheel_centre(x)[2] - ax.design_wheel_z
        fwd = m.vertcat(-1, 0, 0)
        fwd = m.unit(fwd - m.dot(fwd, n) * n)
        steer = m.atan2(m.dot(n, m.cross(fwd, heading)), m.dot(fwd, heading))
        return {
            "closure": closure, "ground": m.dot(n, contact - self.cog), "q": q, "force": force,
            "moment": moment, "contact": contact, "fy": fy, "mz": mz, "slip_deg": slip_deg,
            "velocity": flip(v_l), "power": power, "bar_force": bar_force,
            "steer": steer, "camber": -lean, "travel": travel, "x": x, "length": length, "rack": rack,
            **extra,
        }  # fmt: skip

    def _wheels(self, z, ay):
        """The four wheels of unknowns z at ay, and the body quantities."""
        heave, roll, pitch, s, beta = (z[i] for i in range(len(BODY)))
        ends = [*self._starts[1:], self.n_unknowns - 4]
        states = [z[a:b] for a, b in zip(self._starts, ends, strict=True)]
        fz = [1e3 * z[self.n_unknowns - 4 + i] for i in range(4)]
        n = ground_normal(roll, self.design_pitch + pitch)
        fwd = m.vertcat(-1, 0, 0)
        fwd = m.unit(fwd - m.dot(fwd, n) * n)
        left = m.cross(n, fwd)
        v_hat = m.cos(beta) * fwd + m.sin(beta) * left
        yaw_rate = ay / self.speed
        travels = []
        for w, y in zip(WHEELS, states, strict=True):
            ax = self._corner_of(w)
            travels.append(ax.corner.wheel_centre(y[:POSE_SIZE])[2] - ax.design_wheel_z)
        out = {}
        for i, (w, y) in enumerate(zip(WHEELS, states, strict=True)):
            ax = self._corner_of(w)
            other = travels[i ^ 1]  # the same axle's other wheel
            bar_force = -ax.bar_N_per_m * (travels[i] - other)
            out[w] = self._wheel(w, y, n, s, self.speed * v_hat, yaw_rate, fz[i], bar_force)
            out[w]["fz"] = fz[i]
        body = {"n": n, "v_hat": v_hat, "heave": heave, "roll": roll, "pitch": pitch, "s": s, "beta": beta}
        return out, body

    def _residual(self, wheels, body, ay):
        n, v_hat = body["n"], body["v_hat"]
        d = self.design_height + body["heave"]
        rows = []
        for w in WHEELS:
            q = wheels[w]
            rows += [q["closure"], q["ground"] + d, q["q"] / self.weight]
        force = sum((wheels[w]["force"] for w in WHEELS), m.vertcat(0, 0, 0))
        moment = sum((m.cross(wheels[w]["contact"] - self.cog, wheels[w]["force"]) + wheels[w]["moment"]
                      for w in WHEELS), m.vertcat(0, 0, 0))  # fmt: skip
        centre = m.cross(n, v_hat)  # toward the turn centre, on the ground
        rows += [
            (m.dot(force, centre) - self.mass * ay) / self.weight,
            (m.dot(force, n) - self.weight) / self.weight,
            moment / self.weight,  # [m]: about G, the inertial force at G has none
        ]
        return m.vertcat(*rows), force

    # -- the design preload -------------------------------------------------------------------

    def _design_unknowns(self, forces=None):
        """The design state: no heave, roll, pitch, rack, body slip; static loads [kN]; a compliant
        corner undeflected, its joint forces ``forces[wheel]`` [N] (none: zero)."""
        cf, cr = self.axles["front"].design_contact, self.axles["rear"].design_contact
        share_front = (cr[0] - self.cog[0]) / (cr[0] - cf[0])  # = (L - a)/L for a level design
        fz_f, fz_r = self.weight * share_front / 2, self.weight * (1 - share_front) / 2
        ys = []
        for w in WHEELS:
            ax = self._corner_of(w)
            c = ax.corner
            ys.append(m.vertcat(c.design_pose(), c.design_coordinate))
            if ax.compliant is not None:
                lam = m.DM.zeros(POSE_SIZE) if forces is None else forces[w] / 1e3
                ys.append(m.vertcat(m.DM.zeros(ax.compliant.n_q), lam))
        return m.vertcat(0, 0, 0, 0, 0, *ys, fz_f / 1e3, fz_f / 1e3, fz_r / 1e3, fz_r / 1e3)

    def _design_preload(self):
        """Free lengths of ``spring_preload = "design"``: the design is the equilibrium at ay = 0.

        A compliant corner's bushings are preloaded by their forces at the static design state
        (:meth:`~suspopt.corners.compliance.CompliantCorner.static_forces`): its deflections are
        measured from there, and its joint forces there start the solver."""
        design = [name for name, ax in self.axles.items() if ax.free_length_m is None]
        for name in design:
            self.axles[name].free_length_m = 0.0
        compliant = [w for w in WHEELS if self._corner_of(w).compliant is not None]
        if not compliant:
            z0 = self._design_unknowns()
            wheels, _ = self._wheels(z0, 0.0)  # at design the bar is slack
            balance = {w: wheels[w]["q"] for w in ("fl", "rl")}
        else:  # the bushings' equations differentiate in the state: built on symbols, then evaluated
            zs = m.sym("z_design", self.n_unknowns)
            wheels, _ = self._wheels(zs, 0.0)
            z0, forces = self._design_unknowns(), {}
            for w in compliant:
                q = wheels[w]
                cc = self._corner_of(w).compliant
                lam0, f0 = cc.static_forces(q["x"], q["length"], q["rack"], q["power"])
                forces[w], self._preload[w] = m.substitute(lam0, zs, z0), m.substitute(f0, zs, z0)
            z0 = self._design_unknowns(forces)  # the held coordinates' balance reads the joint forces
            balance = {w: m.substitute(wheels[w]["q"], zs, z0) for w in ("fl", "rl")}
        for name in design:
            ax = self.axles[name]
            # q = q_tyre + k (L_free - L) = 0; evaluated with L_free = 0 it is q_tyre - k L
            ax.free_length_m = -balance["fl" if name == "front" else "rl"] / ax.spring_N_per_m
        self.design_guess = m.Function("vehicle_design_guess", [self.hp], [z0])

    # -- symbolic functions -------------------------------------------------------------------

    @cached_property
    def _symbols(self):
        z, ay = m.sym("z", self.n_unknowns), m.sym("ay")
        wheels, body = self._wheels(z, ay)
        res, force = self._residual(wheels, body, ay)
        return z, ay, wheels, body, res, force

    @cached_property
    def residual(self):
        """(z, ay, hp) -> the scaled residuals (lengths in m, forces over m g or in kN; 41 for a
        rigid car)."""
        z, ay, _, _, res, _ = self._symbols
        return m.Function("vehicle_residual", [z, ay, self.hp], [res], ["z", "ay", "hp"], ["r"])

    @cached_property
    def rootfinder(self):
        """(z0, ay, hp) -> z: Newton on :attr:`residual` (check its residual: it fails silently)."""
        z, ay, _, _, res, _ = self._symbols
        g = m.Function("vehicle_g", [z, m.vertcat(ay, self.hp)], [res])
        rf = m.rootfinder("vehicle", g, tol=TOL, max_iter=MAX_ITER)
        z0, ayx, hpx = m.msym("z0", self.n_unknowns), m.msym("ay"), m.msym("hp", self.n_hp)
        return m.Function("vehicle_solve", [z0, ayx, hpx], [rf(z0, m.vertcat(ayx, hpx))])

    def _roll_centre_height(self, left, right, body):
        """The kinematic roll centre of an axle at its state, above the ground [m].

        In the body's front view (y, z) each wheel's line runs through its contact point normal
        to the velocity of the wheel's material point there as the corner travels (its held
        coordinate moving, the rack held): it passes through the wheel's front-view instant
        centre. The two lines meet at the roll centre, taken at the axle's mean contact x; its
        height is its distance from the ground plane along the ground normal.
        """
        (c1, v1), (c2, v2) = ((w["contact"], w["velocity"]) for w in (left, right))
        b1, b2 = v1[1] * c1[1] + v1[2] * c1[2], v2[1] * c2[1] + v2[2] * c2[2]
        det = v1[1] * v2[2] - v1[2] * v2[1]
        y = (b1 * v2[2] - b2 * v1[2]) / det
        z = (v1[1] * b2 - v2[1] * b1) / det
        point = m.vertcat((c1[0] + c2[0]) / 2, y, z)
        return m.dot(body["n"], point - self.cog) + self.design_height + body["heave"]

    def _outputs(self):
        z, ay, wheels, body, res, force = self._symbols
        steer_rate = self._steer_rate_per_m()
        sign = m.sign(steer_rate)
        values = {
            "sw_angle_deg": sign * self.steering.steering_wheel_deg(1e3 * body["s"]),
            "rack_travel_mm": 1e3 * body["s"],
            "body_slip_deg": _DEG * body["beta"],
            "roll_deg": _DEG * body["roll"],
            "heave_mm": 1e3 * body["heave"],
            "pitch_deg": _DEG * body["pitch"],
            "rack_force_N": -sign * self._rack_work(wheels),
            "drag_N": -m.dot(force, body["v_hat"]),
            "mean_front_steer_deg": _DEG * (wheels["fl"]["steer"] + wheels["fr"]["steer"]) / 2,
            "mean_rear_steer_deg": _DEG * (wheels["rl"]["steer"] + wheels["rr"]["steer"]) / 2,
            "front_roll_centre_height_mm": 1e3 * self._roll_centre_height(wheels["fl"], wheels["fr"], body),
            "rear_roll_centre_height_mm": 1e3 * self._roll_centre_height(wheels["rl"], wheels["rr"], body),
        }
        for w in WHEELS:
            q = wheels[w]
            values.update({
                f"{w}_fz_N": q["fz"], f"{w}_fy_N": q["fy"], f"{w}_mz_Nm": q["mz"],
                f"{w}_slip_deg": q["slip_deg"], f"{w}_steer_deg": _DEG * q["steer"],
                f"{w}_camber_deg": _DEG * q["camber"], f"{w}_travel_mm": 1e3 * q["travel"],
                f"{w}_contact_x_mm": 1e3 * q["contact"][0], f"{w}_contact_y_mm": 1e3 * q["contact"][1],
                f"{w}_contact_z_mm": 1e3 * q["contact"][2], f"{w}_q_N": q["q"],
            })  # fmt: skip
        return z, ay, res, OUT.stack(values)

    @cached_property
    def outputs(self):
        """(z, ay, hp) -> (the OUT column, the residual's inf-norm)."""
        z, ay, res, out = self._outputs()
        return m.Function("vehicle_outputs", [z, ay, self.hp], [out, m.norm_inf(res)])

    @cached_property
    def tangent(self):
        """(z, ay, hp) -> (dz/day, dOUT/day) at a solution, by the implicit-function theorem."""
        z, ay, res, out = self._outputs()
        dz = -m.solve(m.jacobian(res, z), m.jacobian(res, ay))
        dout = m.jacobian(out, z) @ dz + m.jacobian(out, ay)
        return m.Function("vehicle_tangent", [z, ay, self.hp], [dz, dout])

    def _steer_rate_per_m(self):
        """The front-left wheel's yaw rate per unit rack travel at design, its wheel centre held
        at its height (the wheel on the ground, the body still: a steering rig) [rad/m]."""
        c = self.axles["front"].corner
        x, length, s = m.sym("xr", POSE_SIZE), m.sym("lr"), m.sym("sr")
        y = m.vertcat(x, length)
        eq = m.vertcat(c.residual(x, length, s), c.wheel_centre(x)[2])
        y_s = -m.solve(m.jacobian(eq, y), m.jacobian(eq, s))
        y_s = m.substitute(y_s, m.vertcat(y, s), m.vertcat(c.design_pose(), c.design_coordinate, 0))
        return angular_velocity(pose_quaternion(c.design_pose()), pose_quaternion(y_s[:POSE_SIZE]))[2]

    def _rack_work(self, wheels):
        """Q_s: virtual work of the front tyres' loads per unit rack travel, at fixed L [N]; of a
        compliant front, the joint forces' -J_s^T lam less the bar's share (it is not a tyre load)."""
        c = self.axles["front"].corner
        if self.axles["front"].compliant is not None:
            return sum(sign * (wheels[w]["rack_force"] - self._bar_rack_work(wheels[w]))
                       for w, sign in (("fl", 1.0), ("fr", -1.0)))  # fmt: skip
        total = 0
        for w, sign in (("fl", 1.0), ("fr", -1.0)):
            q = wheels[w]
            x, right = q["x"], w[1] == "r"
            flip = _mirror if right else (lambda v: v)
            xs, ls, ss = m.sym("xs", POSE_SIZE), m.sym("ls"), m.sym("ss")
            cl = c.residual(xs, ls, ss)
            x_s = -m.lu_solve(m.jacobian(cl, xs), m.jacobian(cl, ss), self.axles["front"].pivots)
            x_s = m.substitute(x_s, m.vertcat(xs, ls, ss), m.vertcat(x, q["length"], q["rack"]))
            omega = angular_velocity(pose_quaternion(x), pose_quaternion(x_s))
            contact_c = flip(q["contact"])
            v_s = pose_origin(x_s) + m.cross(omega, contact_c - pose_origin(x))
            moment_c = -flip(q["moment"]) if right else q["moment"]
            work = m.dot(flip(q["force"]), v_s) + m.dot(moment_c, omega)
            total = total + sign * work
        return total

    def _bar_rack_work(self, q):
        """The anti-roll bar's work per unit rack travel on a compliant front wheel q, its held
        coordinate and deflections fixed: the part of -J_s^T lam that is not the tyre's [N]."""
        cc = self.axles["front"].compliant
        xs, ss = m.sym("xs", POSE_SIZE), m.sym("ss")
        cl = cc.residual(xs, q["deflection"], q["length"], ss)
        x_s = -m.lu_solve(m.jacobian(cl, xs), m.jacobian(cl, ss), self.axles["front"].pivots)
        x_s = m.substitute(x_s, m.vertcat(xs, ss), m.vertcat(q["x"], q["rack"]))
        return q["bar_force"] * material_velocity(q["x"], x_s, q["contact_c"])[2]

    # -- the numeric driver -------------------------------------------------------------------

    @cached_property
    def _arc(self):
        """Two functions (w0, e, p, hp) stacked -> (w, OUT, the residual's inf-norm, dw/dp,
        dRATES/dp) stacked, for w = (z, ay) (one column in and out: each call converts two arrays
        only): Newton with MAX_ITER iterations for the curve, and with FOLD_NEWTON_ITER for the
        search of the fold, whose steps beyond it fail (a step that needs more is halved).

        Newton from w0 on the residual and e.w = p, then the tangent of that one-parameter family
        at the solution. With e the unit vector of ay and p = ay it is :attr:`rootfinder` and
        :attr:`tangent` in one call; with e along the curve the family passes the fold at the grip
        limit, where ay is a maximum in p (day/dp = 0) and the Jacobian in z alone is singular.
        Compiled to C when the graph is (``compiled``)."""
        w, e, p, res, out, g, jac = self._family
        g_fn = m.Function("vehicle_arc_g", [w, m.vertcat(e, p, self.hp)], [g], {"cse": True})
        rates = m.vertcat(*[out[OUT.index(k)] for k in RATES])
        at_outputs = [out, m.norm_inf(res), jac, m.jacobian(rates, w)]
        at = m.Function("vehicle_arc_at", [w, e, p, self.hp], at_outputs, {"cse": True})
        nw = self._w
        x = m.msym("x", 2 * nw + 1 + self.n_hp)
        w0, ex, px, hpx = x[:nw], x[nw : 2 * nw], x[2 * nw], x[2 * nw + 1 :]
        fns = []
        for name, iterations in (("vehicle_arc", MAX_ITER), ("vehicle_fold", FOLD_NEWTON_ITER)):
            rf = m.rootfinder(name, g_fn, tol=TOL, max_iter=iterations)
            wx = rf(w0, m.vertcat(ex, px, hpx))
            out_x, res_x, jac_g, jac_rates = at(wx, ex, px, hpx)
            # the tangent by a numeric sparse QR (a symbolic solve of this matrix costs more than Newton)
            dw = m.solve(jac_g, m.vertcat(*[0.0] * self.n_unknowns, 1.0), "qr")
            fns.append(m.Function(f"{name}_solve", [x], [m.vertcat(wx, out_x, res_x, dw, jac_rates @ dw)]))
        return self._compile(fns)

    def _compile(self, fns) -> list:
        """``fns`` compiled to C (cached) when the graph is, else as they are (CasADi's virtual
        machine, with a warning where no C compiler is found)."""
        if not self.compiled:
            return fns
        from suspopt.model.engine import cache_dir

        loaded = m.compile_functions(fns, cache_dir())
        if loaded is None:
            log.warning("no C compiler found: running the whole car in CasADi's virtual machine")
            self.compiled = False
            return fns
        return loaded

    # The continuations below are generators: each compiled solve they need they ask for by
    # yielding (w0, e, p, fold), and they are sent its _Point; what they return is their result.
    # :meth:`run` answers one of them solve by solve; :meth:`run_batch` answers many in lockstep,
    # each round's asks solved together (:meth:`_solve_columns`, each Newton iteration of them one
    # mapped call). Either way each configuration sees the same sequence of solves, so its
    # results are the same to the last bit.

    def run(self, steps, hp):
        """The result of the continuation ``steps`` (a generator of this class) for front
        hardpoints ``hp`` [m]: a lockstep of one."""
        return self.run_batch([steps], np.asarray(hp, dtype=float).reshape(1, -1))[0]

    def run_batch(self, steps: list, hps, threads: int = 1) -> list:
        """The results of the continuations ``steps``, one per row of ``hps`` [m], solved in
        lockstep: each round, every continuation's pending solve is a column of one
        :meth:`_solve_columns` (``threads``: for CasADi's maps where it falls back on
        ``fast_newton``; :func:`vehicle_curves` puts shares of a batch on threads)."""
        hps = np.asarray(hps, dtype=float)
        results, asks = [None] * len(steps), {}

        def advance(i, point):
            try:
                asks[i] = next(steps[i]) if point is None else steps[i].send(point)
            except StopIteration as done:
                results[i] = done.value
                asks.pop(i, None)

        for i in range(len(steps)):
            advance(i, None)
        while asks:
            rows = list(asks)
            points = self._solve_columns([asks[i] for i in rows], hps[rows], threads)
            for i, point in zip(rows, points, strict=True):
                advance(i, point)
        return results

    @cached_property
    def _block(self):
        """The :class:`~suspopt.model.vehicle_newton.BlockNewton` of this graph with its two
        functions compiled (when the graph is), or None: without a design state to take its pivot
        orders at (``front_design_hp``), or a Jacobian of another structure, the driver's Newton
        is CasADi's ``fast_newton`` (:attr:`_arc`)."""
        if self.front_design_hp is None or self._blocks is None:
            return None
        if len(self.orders) == 2:  # the axles' orders at this graph's design
            self.orders = self.orders + self._axle_orders(self.front_design_hp)
        rate_rows = [OUT.index(k) for k in RATES]
        block = vehicle_newton.BlockNewton(self, self._blocks, self.orders[2:], rate_rows)
        names, fns = zip(*block.functions.items(), strict=True)
        block.functions = dict(zip(names, self._compile(list(fns)), strict=True))
        return block

    @cached_property
    def _blocks(self):
        """The block structure of the Jacobian (:meth:`BlockNewton.blocks
        <suspopt.model.vehicle_newton.BlockNewton.blocks>`), or None."""
        return vehicle_newton.BlockNewton.blocks(self, WHEELS, len(BODY))

    @cached_property
    def _family(self):
        """(w, e, p, the residual, OUT, g, dg/dw) of the family e.w = p, w = (z, ay): g is the
        residual and that row; equal subexpressions merged (fewer operations). Both Newtons of the
        driver and the pivot orders read it."""
        z, ay, res, out = self._outputs()
        res, out = m.cse([res, out])
        w = m.vertcat(z, ay)
        e, p = m.sym("e", self._w), m.sym("p")
        g = m.vertcat(res, m.dot(e, w) - p)
        return w, e, p, res, out, g, m.jacobian(g, w)

    @cached_property
    def _jacobian(self):
        """(w, e, p, hp) -> the family's Jacobian dg/dw, in CasADi's virtual machine: for the pivot
        orders of a design."""
        w, e, p, _, _, _, jac = self._family
        return m.Function("vehicle_jacobian", [w, e, p, self.hp], [jac])

    def _axle_orders(self, design) -> tuple:
        """The two axle blocks' pivot orders at the design state of the design vector ``design``."""
        z0 = m.to_numpy(self.design_guess(design)).ravel()
        jac = m.to_numpy(self._jacobian(np.append(z0, 0.0), self._e_ay, 0.0, design))
        pattern = np.array(self._jacobian.sparsity_out(0), dtype=bool)
        return vehicle_newton.BlockNewton.orders(self._blocks, jac, pattern)

    def pivot_orders(self, design) -> tuple:
        """Every pivot order the driver takes at the design vector ``design`` (front 7x7, rear
        7x7, and the two axle blocks where the Jacobian has them): graphs of one model with equal
        orders are the same graph."""
        front = front_pivots(self.front_kind, design, self.car, *self.front_static_deg)
        axles = () if self._blocks is None else self._axle_orders(design)
        return (front, self.orders[1], *axles)

    def _evaluate(self, fn, x, threads: int = 1):
        """The rows of function ``fn`` (one column in and out) at the rows of ``x``, in one call
        mapped over them (on ``threads`` of CasADi's threads), through this thread's CasADi buffers,
        which read and write two arrays in place. Above 8 rows the map is of a multiple of 8 (the
        last row repeated), so that few maps are built."""
        n = len(x)
        size = n if n <= 8 else -(-n // 8) * 8
        buffers = self._local.__dict__.setdefault("maps", {})
        key = (fn.name(), size, threads)
        if key not in buffers:
            mapped = fn if size == 1 else fn.map(size, "thread", threads) if threads > 1 else fn.map(size)
            buf, evaluate = mapped.buffer()
            xb, yb = np.zeros((size, fn.nnz_in(0))), np.zeros((size, fn.nnz_out(0)))
            buf.set_arg(0, memoryview(xb))  # C order: a row is a column of the mapped input
            buf.set_res(0, memoryview(yb))
            buffers[key] = (xb, yb, evaluate, buf, mapped)  # buf and mapped: the owners
        xb, yb, evaluate = buffers[key][:3]
        xb[:n] = x
        xb[n:] = x[-1]
        evaluate()
        return yb[:n].copy()

    def _inputs(self, asks, hps) -> np.ndarray:
        """The rows (w0, e, p, hp) of the solves ``asks`` ((w0, e, p, fold) each) at ``hps``."""
        nw = self._w
        x = np.empty((len(asks), 2 * nw + 1 + self.n_hp))
        x[:, :nw] = [a[0] for a in asks]
        x[:, nw : 2 * nw] = [a[1] for a in asks]
        x[:, 2 * nw] = [a[2] for a in asks]
        x[:, 2 * nw + 1 :] = hps
        return x

    def _solve_columns(self, asks, hps, threads: int = 1) -> list:
        """The _Points of the solves ``asks`` ((w0, e, p, fold) each) at the rows of ``hps``:
        Newton from w0 on the residual and e.w = p, with MAX_ITER iterations, or FOLD_NEWTON_ITER
        in the fold search (whose steps beyond the fold fail; a step that needs more is halved).

        With the block Newton each iteration of every column still iterating is one mapped call:
        a column stops when its residual's inf-norm is at most TOL (its tangent from that
        Jacobian), or after a step of inf-norm at most STEP_TOL or its last iteration (then one
        more evaluation gives the tangent at its last iterate), as ``fast_newton`` does; at once
        where its iterate is not finite. A column whose eliminations met a small pivot at its start
        is solved again by ``fast_newton``. Without it, one call of the :attr:`_arc` functions."""
        k, nw, inputs = len(asks), self._w, self._inputs(asks, hps)
        if self._block is None:
            return self._points(self._arc_columns(asks, inputs, threads))
        x, rest = inputs[:, :nw].copy(), inputs[:, nw:]
        max_iter = np.array([FOLD_NEWTON_ITER if a[3] else MAX_ITER for a in asks])
        steps, final, poor = np.zeros(k, int), np.zeros(k, bool), np.zeros(k, bool)
        tangent = np.full((k, nw), np.nan)
        active = np.arange(k)
        while len(active):
            col = self._evaluate(self._block.functions["iterate"], np.hstack([x[active], rest[active]]))
            # the pivots at a column's start, its predictor: a diverging Newton's later iterates
            # leave the region any pivot order was chosen for, and fail with the QR as well
            first = (steps[active] == 0) & (col[:, 0] <= 1.0)  # and only from a guess near a solution
            poor[active[first]] |= col[first, -1] < vehicle_newton.PIVOT_FLOOR
            done = final[active] | (col[:, 0] <= TOL)
            tangent[active[done]] = col[done, 1 + nw : 1 + 2 * nw]
            move, step = active[~done], col[~done, 1 : 1 + nw]
            x[move] -= step
            steps[move] += 1
            norm = np.fmax.reduce(np.abs(step), axis=1, initial=0.0)  # as CasADi's: NaN skipped
            final[move] = (norm <= STEP_TOL) | (steps[move] >= max_iter[move])
            active = move[np.isfinite(x[move]).all(axis=1)]  # a lost one has no tangent: it failed
        done = self._evaluate(self._block.functions["finish"], np.hstack([x, tangent, hps]))
        n_out = len(OUT)
        cols = np.hstack([x, done[:, : n_out + 1], tangent, done[:, n_out + 1 :]])
        if poor.any():  # the design's pivot order did not fit: these by fast_newton's QR
            again = np.nonzero(poor)[0]
            cols[again] = self._arc_columns([asks[i] for i in again], inputs[again], threads)
        return self._points(cols)

    def _points(self, cols) -> list:
        """The :class:`_Point` s of solved columns (rows of ``cols``: w, OUT, the residual's
        inf-norm, dw/dp, dRATES/dp)."""
        nw, end = self._w, self._out_end
        res = cols[:, end]
        ok = np.isfinite(cols[:, :nw]).all(axis=1) & np.isfinite(res) & (res <= ACCEPT)
        d = end + 1 + nw  # where dRATES/dp starts
        return [_Point(c[: nw - 1], float(c[nw - 1]), c[nw:end], float(c[end]), bool(good),
                       c[end + 1 : d], c[d:]) for c, good in zip(cols, ok, strict=True)]  # fmt: skip

    def _arc_columns(self, asks, inputs, threads: int) -> np.ndarray:
        """The solved columns of ``asks`` (their :meth:`_inputs` rows ``inputs``) by the
        :attr:`_arc` functions (``fast_newton``), those of each kind in one mapped call."""
        with _ARC_LOCK:  # built once, whichever thread needs it first
            fns = self._arc
        out = np.empty((len(asks), fns[0].nnz_out(0)))
        for fold in (False, True):
            rows = [i for i, a in enumerate(asks) if a[3] == fold]
            if rows:
                out[rows] = self._evaluate(fns[fold], inputs[rows], threads)
        return out

    def _at_steps(self, z0, ay):
        """Newton at ay from z0; the point's tangent is along ay (dz/day, 1)."""
        return (yield (np.append(z0, ay), self._e_ay, ay, False))

    def _step_steps(self, prev: _Point, ay, before: _Point | None = None):
        """Solve at ay from the point prev (solved along ay): from the cubic through prev and the
        point ``before`` (another solved along ay, before it or beyond ay) with their tangents,
        where given, else from prev's tangent; failing that, from prev itself."""
        guess = prev.z + prev.dw[:-1] * (ay - prev.ay) if before is None else _hermite(before, prev, ay)
        new = yield from self._at_steps(guess, ay)
        if new.ok:
            return new
        return (yield from self._at_steps(prev.z, ay))

    def _at(self, z0, ay, hp) -> _Point:
        return self.run(self._at_steps(z0, ay), hp)

    def _step(self, prev: _Point, ay, hp) -> _Point:
        return self.run(self._step_steps(prev, ay), hp)

    def solve(self, hp, ay_grid, grip: bool = True, windows: dict | None = None,
              performance: bool = True, start: _Point | None = None) -> VehicleCurve:  # fmt: skip
        """The curve over ``ay_grid`` (ascending from 0) for front hardpoints ``hp`` [m].

        ay = 0 from the design; each next point from the last converged one. A point that fails
        is NaN with ``converged`` False, and the points after it are not tried. With ``grip``
        the grip limit is the fold continued to from the last converged point (:meth:`_grip_steps`,
        up to GRIP_MAX_MPS2). With ``windows`` (``{"on_centre_rate": (a0, a1), "drop_rate": (a0,
        a1)}`` [m/s²]) the performance gains the SPPs of :meth:`_spp_steps`. ``performance=False`` leaves
        the performance empty (a curve solved for its grip limit only). ``start``: the solution at
        ``ay_grid[0]`` from the design, where another curve of the same hp has it already.
        """
        return self.run(self.solve_steps(hp, ay_grid, grip, windows, performance, start), hp)

    def solve_steps(self, hp, ay_grid, grip: bool = True, windows: dict | None = None,
                    performance: bool = True, start: _Point | None = None):  # fmt: skip
        """:meth:`solve` as a continuation (a generator for :meth:`run` or :meth:`run_batch`)."""
        hp = np.asarray(hp, dtype=float).ravel()
        ay_grid = np.asarray(ay_grid, dtype=float)
        n = len(ay_grid)
        table = np.full((n, len(OUT)), np.nan)
        converged, residual = np.zeros(n, bool), np.full(n, np.nan)
        states, points = [None] * n, [None] * n
        prev = before = None
        for i, ay in enumerate(ay_grid):
            if i == 0 and start is not None:
                pt = start
            elif prev is None:
                pt = yield from self._at_steps(m.to_numpy(self.design_guess(hp)).ravel(), ay)
            else:
                pt = yield from self._step_steps(prev, ay, before)
            residual[i] = pt.residual
            if not pt.ok:
                break
            table[i], converged[i], states[i], points[i] = pt.out, True, pt.z, pt
            prev, before = pt, prev
        curve = VehicleCurve(ay_grid, {k: table[:, j] for j, k in enumerate(OUT)}, converged, residual,
                             states=states, points=points)  # fmt: skip
        if performance and converged[0] and ay_grid[0] == 0.0:
            curve.performance = self._performance(hp, points[0].dout)
            if windows is not None:
                yield from self._spp_steps(curve, windows)
        if grip and prev is not None:
            step = float(np.max(np.diff(ay_grid))) if n > 1 else GRIP_STEP_MPS2
            curve.grip_limit_mps2 = yield from self._grip_steps(prev, step)
        return curve

    def _grip_steps(self, pt: _Point, step: float):
        """The ay of the fold where the curve through the solved point ``pt`` turns back.

        Pseudo-arclength continuation: each step of length h along the unit tangent e of the
        curve solves the residual with e.w = e.w_last + h (regular through the fold); the first
        step is about ``step`` in ay. When ay falls along a step, the fold lies in that step's
        family, where day/dp changes sign: Illinois regula falsi on day/dp = 0 finds it, and since
        ay is stationary there its error is of second order in p. A step that fails (too far
        beyond the fold, where the curve turned back, or onto another branch) is halved, and the
        next ones stop FOLD_AIM of the way to the ay where its Newton ended (near the fold); a
        curve that ends without a fold (the step below GRIP_TOL_MPS2) ends at its last point;
        none within GRIP_MAX_MPS2: inf.
        """
        sign = 1.0 if step > 0 else -1.0  # the direction in which |ay| grows
        w, t = np.append(pt.z, pt.ay), sign * pt.dw
        h = abs(step) * _norm(t)
        near = None  # the ay where a failed step's Newton ended, beyond w: the fold is about there
        back = None  # the accepted point before w, and its tangent
        while True:
            e = t / _norm(t)  # the family's tangent at w is e itself
            p0 = float(e @ w)
            length = h  # this step's: h, or less to stay short of where a failed one ended
            if near is not None:
                gap = sign * (near - w[-1])
                if gap < FOLD_NEAR_MPS2:  # no fold below it after all: steps of h again
                    near = None
                elif abs(e[-1]) > 0:
                    length = min(h, FOLD_AIM * gap / abs(e[-1]))  # most of the way there, along ay
            guess = w + length * e
            if back is not None and float(e @ back[1]) > 0:  # the cubic through it and w, in e.w
                wb, eb = back[0], float(e @ back[1])
                cubic = _cubic(float(e @ wb), wb, back[1] / eb, p0, w, e, p0 + length)
                # unless it strays from the tangent's guess as far as a jump to another branch
                guess = cubic if _norm(cubic - guess) <= FOLD_JUMP * length else guess
            new = yield (guess, e, p0 + length, True)
            if new.ok and _norm(np.append(new.z, new.ay) - guess) > FOLD_JUMP * length:
                new.ok = False  # Newton jumped to another branch of solutions: too long a step
            if not new.ok:
                h = length / 2
                if h < GRIP_TOL_MPS2:
                    return float(w[-1])
                if np.isfinite(new.ay) and sign * (new.ay - w[-1]) > 0:
                    near = new.ay
                continue
            if sign * new.dw[-1] <= 0:  # ay turned back: the fold is between w and new
                lo, hi = (p0, w, e), (p0 + length, np.append(new.z, new.ay), new.dw)
                return (yield from self._fold_steps(e, sign, lo, hi))
            if abs(new.ay) > GRIP_MAX_MPS2:
                return math.inf
            back, w, t = (w, t), np.append(new.z, new.ay), new.dw  # h kept: a longer step failed before

    def _fold_steps(self, e, sign, lo, hi):
        """The largest |ay| in the family e.w = p, bracketed by lo and hi ((p, w, dw/dp) each)."""
        (p_lo, w_lo, dw_lo), (p_hi, w_hi, dw_hi) = lo, hi
        d_lo, d_hi = sign * dw_lo[-1], sign * dw_hi[-1]
        side, prev, best = 0, math.nan, w_hi[-1] if abs(w_hi[-1]) > abs(w_lo[-1]) else w_lo[-1]
        # the first trial at the maximum of the cubic in p through both ends' ay and day/dp
        mid = _hermite_stationary(p_lo, p_hi, sign * w_lo[-1], sign * w_hi[-1], d_lo, d_hi)
        for _ in range(FOLD_MAX_ITER):
            if d_hi == 0.0:
                return float(w_hi[-1])
            mid = p_hi - d_hi * (p_hi - p_lo) / (d_hi - d_lo) if mid is None else mid
            # from the cubic in p through the bracket's ends and their tangents
            new = yield (_cubic(p_lo, w_lo, dw_lo, p_hi, w_hi, dw_hi, mid), e, mid, True)
            if not new.ok:  # cannot happen in a regular family; the better end is an equilibrium
                return float(best)
            best = new.ay if abs(new.ay) > abs(best) else best
            d = sign * new.dw[-1]
            # ay lies below its maximum by about d |p* - p| / 2: stop when that is round-off
            if d == 0.0 or abs(mid - prev) <= FOLD_TOL or abs(d * (mid - prev)) <= 1e-14 * abs(new.ay):
                return float(new.ay)
            w_new = np.append(new.z, new.ay)
            if d > 0:
                p_lo, w_lo, dw_lo, d_lo = mid, w_new, new.dw, d
                d_hi = d_hi / 2 if side == -1 else d_hi
                side = -1
            else:
                p_hi, w_hi, dw_hi, d_hi = mid, w_new, new.dw, d
                d_lo = d_lo / 2 if side == 1 else d_lo
                side = 1
            prev, mid = mid, None
        return float(best)

    def performance(self, hp, z0) -> dict:
        """The on-centre gradients from the tangent at ay = 0 (IFT: exact derivatives) of the
        solution ``z0`` there."""
        return self.run(self.performance_steps(hp, z0), hp)

    def performance_steps(self, hp, z0):
        """:meth:`performance` as a continuation (see :meth:`run`)."""
        hp = np.asarray(hp, dtype=float).ravel()
        pt = yield from self._at_steps(np.asarray(z0, dtype=float).ravel(), 0.0)
        return self._performance(hp, pt.dout)

    def _performance(self, hp, dout) -> dict:
        rates = [m.to_float(v) for v in self.design_rates(hp)]
        return self.performance_of(RATES.unpack(dout), rates, abs)

    def performance_of(self, d, rates, fabs) -> dict:
        """The on-centre performance from dOUT/day at ay = 0 (``d``, by name) and the
        :attr:`design_rates`: numbers (``fabs`` = abs) or symbols (``fabs`` = m.fabs)."""
        rate, k_front, k_rear = rates
        rate = fabs(rate)
        ratio = (360.0 / self.steering.rack_travel_per_rev_mm) / (rate * _DEG * 1e-3)  # sw deg per wheel deg
        ackermann = self.wheelbase * G / self.speed**2 * _DEG  # deg per g
        return {
            "overall_steering_ratio": ratio,
            "understeer_gradient_deg_per_g": G * d["sw_angle_deg"] / ratio - ackermann,
            "road_wheel_understeer_gradient_deg_per_g": G * d["mean_front_steer_deg"] - ackermann,
            "steering_sensitivity_g_per_100deg": 100.0 / (G * d["sw_angle_deg"]),
            "roll_gradient_deg_per_g": G * d["roll_deg"],
            "front_roll_stiffness_share": k_front / (k_front + k_rear),
        }

    # -- the thesis' SPPs of the rack-force curve ---------------------------------------------

    def _near_steps(self, curve, ay):
        """The solution at ay, continued from the curve's nearest converged point at or below it
        (continuing down from near the grip limit would start where dz/day diverges)."""
        i = np.nonzero(curve.converged & (curve.ay_mps2 <= ay))[0][-1]
        if curve.ay_mps2[i] == ay:
            return curve.points[i]
        # the guess between it and the next point, but for the last (where dz/day diverges)
        last = np.nonzero(curve.converged)[0][-1]
        above = curve.points[i + 1] if i + 1 < last else None
        return (yield from self._step_steps(curve.points[i], ay, above))

    def _spp_steps(self, curve: VehicleCurve, windows: dict):
        """Add the thesis' SPPs of the rack-force curve to ``curve.performance`` (in place).

        The same names and definitions as the axle's (:mod:`suspopt.model.performance`), with the
        front axle's mean slip angle (fl, fr) as the slip: the maximum where dF/day = 0 (the exact
        tangent), by Illinois regula falsi in the grid interval that brackets it, each trial
        continued from the bracket end nearest to it, or at the curve's last converged ay if the
        force still rises there; the window rates from solutions at the window ends. An SPP that
        cannot be had (a window beyond the last converged ay) is None, its reason in
        ``curve.failures``.
        """
        from suspopt.model.performance import MAX_REFINE, REL_TOL_AY, window_rates

        perf, failures = curve.performance, curve.failures
        last = curve.ay_mps2[np.nonzero(curve.converged)[0][-1]]
        for name, (a0, a1) in windows.items():
            keys = (f"{name}_N_per_deg", f"{name}_N_per_mps2")
            ends = None
            if a1 <= last:
                ends = [(yield from self._near_steps(curve, a0))]
                ends.append((yield from self._near_steps(curve, a1)))
            if ends is None or not (ends[0].ok and ends[1].ok):
                why = (f"its window [{a0:g}, {a1:g}] m/s² reaches beyond the curve's last converged "
                       f"ay = {last:.6g} m/s²" if ends is None else
                       f"no equilibrium at an end of its window [{a0:g}, {a1:g}] m/s²")  # fmt: skip
                perf.update(dict.fromkeys(keys, None))
                failures.update(dict.fromkeys(keys, why))
                continue
            lo, hi = OUT.unpack(ends[0].out), OUT.unpack(ends[1].out)
            rates = window_rates(lo["rack_force_N"], hi["rack_force_N"], float(front_slip_deg(lo)),
                                 float(front_slip_deg(hi)), (a0, a1))  # fmt: skip
            perf.update({f"{name}_{unit}": float(v) for unit, v in rates.items()})
        keys = ("max_rack_force_N", "slip_at_max_deg", "ay_at_max_mps2")
        found = yield from self._maximum_steps(curve, MAX_REFINE, REL_TOL_AY)
        if isinstance(found, str):
            perf.update(dict.fromkeys(keys, None))
            failures.update(dict.fromkeys(keys, found))
            return
        ay, out, curve.maximum_at = found
        out = OUT.unpack(out)
        values = (float(out["rack_force_N"]), float(front_slip_deg(out)), float(ay))
        perf.update(zip(keys, values, strict=True))

    def _maximum_steps(self, curve, max_refine, rel_tol):
        """(ay*, outputs at ay*, "stationary" | "end") of the largest rack force, or why not."""
        ok = curve.converged
        force = np.where(ok, curve.columns["rack_force_N"], -np.inf)
        k, last = int(np.argmax(force)), int(np.nonzero(ok)[0][-1])
        ay = curve.ay_mps2
        slope = curve.points[k].dout[_RACK]
        here = (ay[k], curve.points[k].out)
        if slope == 0.0:
            return (*here, "stationary")
        if slope > 0 and k == last:
            return (*here, "end")  # the force still rises at the curve's end
        j = k + 1 if slope > 0 else k - 1
        if j < 0:
            return "the rack force falls from straight ahead: no maximum above ay = 0"
        d_j = curve.points[j].dout[_RACK]
        i, (d_lo, d_hi) = min(j, k), ((d_j, slope) if j < k else (slope, d_j))
        lo, hi, pt_lo, pt_hi = ay[i], ay[max(j, k)], curve.points[i], curve.points[max(j, k)]
        if not (d_lo > 0 > d_hi):
            return (f"the maximum of the rack force could not be located: dF/day does not change sign "
                    f"in [{lo:.6g}, {hi:.6g}] m/s²")  # fmt: skip
        side, prev, moved = 0, math.inf, math.inf  # moved: the last trial's move
        f_lo, f_hi = pt_lo.out[_FORCE], pt_hi.out[_FORCE]
        guide = pt_hi if max(j, k) < last else None  # the curve's last point: dz/day diverges there
        slopes = (d_lo, d_hi)  # the true ones: Illinois halves d_lo and d_hi
        for _ in range(max_refine):
            # the maximum of the cubic through the bracket's forces and slopes while far from it
            # (near it the cubic's maximum moves with round-off); else, and where the cubic has
            # none in the bracket, Illinois regula falsi on dF/day = 0
            mid = _hermite_stationary(lo, hi, f_lo, f_hi, *slopes) if moved > 1e-6 * hi else None
            mid = hi - d_hi * (hi - lo) / (d_hi - d_lo) if mid is None else mid
            new = yield from self._step_steps(pt_lo, mid, guide)  # between the bracket's ends
            if not new.ok:
                return f"the maximum of the rack force could not be located: no equilibrium at {mid:.6g} m/s²"
            d = new.dout[_RACK]
            if d == 0.0 or abs(mid - prev) <= rel_tol * mid:
                return mid, new.out, "stationary"
            if d > 0:
                lo, pt_lo, f_lo, slopes = mid, new, new.out[_FORCE], (d, slopes[1])
                d_lo, d_hi = d, d_hi / 2 if side == -1 else d_hi
                side = -1
            else:
                hi, guide, f_hi, slopes = mid, new, new.out[_FORCE], (slopes[0], d)
                d_hi, d_lo = d, d_lo / 2 if side == 1 else d_lo
                side = 1
            moved, prev = abs(mid - prev), mid
        return f"the maximum of the rack force could not be located in {max_refine} steps"

    def _axle_roll_stiffness(self, name):
        """Springs and bar of one axle at design, at the wheels: (k MR² / 2 + k_bar) track² [N m/rad],
        symbolic in ``hp``.

        MR = dL/dz of the contact point's vertical travel at fixed rack travel (IFT at design).
        """
        ax = self.axles[name]
        c = ax.corner
        x, ls = m.sym("xk", POSE_SIZE), m.sym("lk")
        cl = c.residual(x, ls, 0)
        x_l = -m.solve(m.jacobian(cl, x), m.jacobian(cl, ls))
        x0 = c.design_pose()
        x_l = m.substitute(m.substitute(x_l, x, x0), ls, c.design_coordinate)
        omega = angular_velocity(pose_quaternion(x0), pose_quaternion(x_l))
        dz = (pose_origin(x_l) + m.cross(omega, ax.design_contact - pose_origin(x0)))[2]
        return (ax.spring_N_per_m / dz**2 / 2 + ax.bar_N_per_m) * ax.track_m**2

    @cached_property
    def design_rates(self):
        """hp -> (the front-left steer rate per unit rack travel on a steering rig [rad/m], the
        front and the rear axle's roll stiffness at design [N m/rad]): what :meth:`performance`
        reads besides the tangent, built once per graph."""
        rates = [self._steer_rate_per_m(), *(self._axle_roll_stiffness(a) for a in ("front", "rear"))]
        return m.Function("design_rates", [self.hp], rates)

    def axle_roll_stiffness_Nm_per_rad(self, hp, name) -> float:
        """One axle's roll stiffness at design, at the wheels [N m/rad] (see :meth:`design_rates`)."""
        return m.to_float(self.design_rates(hp)[1 if name == "front" else 2])

    def front_roll_stiffness_share(self, hp) -> float:
        kf = self.axle_roll_stiffness_Nm_per_rad(hp, "front")
        return kf / (kf + self.axle_roll_stiffness_Nm_per_rad(hp, "rear"))


def _norm(v) -> float:
    """The Euclidean norm of a 1-D array, as numpy's ``linalg.norm`` computes it (sqrt of v.v),
    without its checks: it runs at every step of the grip search."""
    return math.sqrt(float(v @ v))


def _cubic(s0, y0, d0, s1, y1, d1, s):
    """At s, the cubic Hermite curve through y0 at s0 and y1 at s1 with slopes d0 and d1 there:
    between them it interpolates, beyond it extrapolates, to fourth order in s1 - s0."""
    h = s1 - s0
    t = (s - s0) / h
    h00, h10, h01, h11 = 2 * t**3 - 3 * t**2 + 1, t**3 - 2 * t**2 + t, -2 * t**3 + 3 * t**2, t**3 - t**2
    return h00 * y0 + h10 * h * d0 + h01 * y1 + h11 * h * d1


def _hermite(a: _Point, b: _Point, ay: float) -> np.ndarray:
    """The unknowns at ay on the cubic in ay through the points a and b (solved along ay) with
    their tangents dz/day (:func:`_cubic`)."""
    return _cubic(a.ay, a.z, a.dw[:-1], b.ay, b.z, b.dw[:-1], ay)


def _hermite_stationary(lo, hi, f_lo, f_hi, d_lo, d_hi):
    """The maximum in (lo, hi) of the cubic with values f and slopes d > 0 > d at the ends, or None.

    Its slope is a t² + b t + d_lo in t = (ay - lo)/(hi - lo), with the mean slope (f_hi - f_lo)/(hi - lo)."""
    mean = (f_hi - f_lo) / (hi - lo)
    a = 3 * (d_hi + d_lo) - 6 * mean
    b = d_hi - d_lo - a
    disc = b * b - 4 * a * d_lo
    if not (math.isfinite(disc) and disc >= 0):
        return None
    q = -(b + math.copysign(math.sqrt(disc), b)) / 2
    roots = [r for r in ((q / a) if a else math.nan, (d_lo / q) if q else math.nan) if 0 < r < 1]
    return lo + roots[0] * (hi - lo) if len(roots) == 1 else None


def front_slip_deg(values):
    """The front axle's mean slip angle [deg], the slip of its SPPs, of outputs by name: an OUT row
    unpacked, a curve's columns, or symbols."""
    return (values["fl_slip_deg"] + values["fr_slip_deg"]) / 2


# -- a problem's whole car ------------------------------------------------------------------------

# the performance of a whole-car evaluation: the on-centre gradients (exact, from the tangent at
# ay = 0), the front's share of the roll stiffness at design, the grip limit of the curve and the
# thesis' SPPs of its rack-force curve (the axle's names, slip = the front axle's mean slip angle)
VEHICLE_PERFORMANCE = (
    "understeer_gradient_deg_per_g", "road_wheel_understeer_gradient_deg_per_g",
    "steering_sensitivity_g_per_100deg", "roll_gradient_deg_per_g", "front_roll_stiffness_share",
    "overall_steering_ratio", "grip_limit_mps2",
    "max_rack_force_N", "slip_at_max_deg", "ay_at_max_mps2", "on_centre_rate_N_per_deg",
    "on_centre_rate_N_per_mps2", "drop_rate_N_per_deg", "drop_rate_N_per_mps2",
)  # fmt: skip
GRIP_SEARCH_MPS2 = 20.0  # the first curve of an "ay_max = grip" problem runs to 2 g or the limit
_GRAPHS: dict = {}  # (model, pivot orders) -> graph
_FIRST: dict = {}  # model -> its first graph, which takes the orders of other designs
_ORDERS: dict = {}  # (model, design) -> pivot orders
_ARC_LOCK = threading.Lock()


def closure_pivots(corner) -> tuple:
    """The pivot order (:func:`~suspopt.core.maths.pivot_rows`) of a corner's closure Jacobian in
    its pose at its design pose, rack at centre; the corner's points numbers."""
    xs, ls = m.sym("xs", POSE_SIZE), m.sym("ls")
    jac = m.Function("closure_jacobian", [xs, ls], [m.jacobian(corner.residual(xs, ls, 0), xs)])
    return m.pivot_rows(m.to_numpy(jac(corner.design_pose(), corner.design_coordinate)))


def front_pivots(suspension, hp, car, static_camber_deg, static_toe_deg) -> tuple:
    """:func:`closure_pivots` of the front corner of type ``suspension`` at hardpoints ``hp`` [m]."""
    kind = corners.get(suspension).corner
    points = m.DM(np.asarray(hp, dtype=float)[: kind.n_coordinates])
    corner = kind.build(points, car.loaded_radius_mm * 1e-3, math.radians(static_camber_deg),
                        math.radians(static_toe_deg), outboard=-1.0)  # fmt: skip
    return closure_pivots(corner)


def graph_for(problem) -> VehicleGraph:
    """The (cached) whole-car graph of a ``[load_case] type = "vehicle"`` problem, its numeric
    driver compiled (built on first use, then loaded from the cache directory).

    The driver's pivot orders are taken at the problem's design (threshold pivoting, so that a
    moved design keeps them as a rule): problems of one model share a graph where their orders
    agree, and a problem's results never depend on which problem built a graph first."""
    design = problem.design_vector()
    model = problem.model_key()
    at = (model, design.tobytes())
    if at not in _ORDERS:
        first = _FIRST.get(model)
        if first is None:  # the model's first graph: its own orders at this design
            first = _FIRST[model] = _build_graph(problem, design, None)
            _GRAPHS[model, first.orders] = first
        same = first.front_design_hp.tobytes() == design.tobytes()
        _ORDERS[at] = first.orders if same else first.pivot_orders(design)
    key = (model, _ORDERS[at])
    if key not in _GRAPHS:
        _GRAPHS[key] = _build_graph(problem, design, _ORDERS[at])
    return _GRAPHS[key]


def _build_graph(problem, design, orders) -> VehicleGraph:
    case = problem.load_case
    graph = VehicleGraph(
        problem.suspension, problem.tyre, problem.vehicle, case.front, case.rear, case.steering,
        problem.static_camber_deg, problem.static_toe_deg, compiled=True, front_bushings=problem.bushings,
        rate_factors=bool(problem.rate_names()), front_design_hp=design, pivots=orders,
    )  # fmt: skip
    graph._block, graph.design_rates  # noqa: B018  built here, so that threads may share the graph
    return graph


def vehicle_grid(problem, hp) -> tuple:
    """(the ay grid of the curve, the grip limit continued to from straight ahead, the solution at
    ay = 0) for front hardpoints ``hp`` [m]; the last two only with ``ay_max_mps2 = "grip"`` (NaN
    and None otherwise). Its grid ends just below that grip limit (the axle case's share of it), or
    where none is found (no equilibrium at ay = 0, or none lost below 5 g) runs to
    GRIP_SEARCH_MPS2."""
    return graph_for(problem).run(_grid_steps(problem, hp), hp)


def _grid_steps(problem, hp):
    from suspopt.loadcases.steady_turn import GRIP_SHARE

    case = problem.load_case
    if case.ay_max_mps2 is not None:
        return case.grid_mps2(), math.nan, None
    first = yield from graph_for(problem).solve_steps(hp, [0.0], performance=False)
    grip = first.grip_limit_mps2
    if not math.isfinite(grip):
        return np.linspace(0.0, GRIP_SEARCH_MPS2, 21), grip, first.points[0]
    return np.linspace(0.0, GRIP_SHARE * grip, case.ay_points), grip, first.points[0]


def vehicle_curve(problem, hp) -> VehicleCurve:
    """The whole car's curve over the problem's grid (:func:`vehicle_grid`) for front hardpoints
    ``hp`` [m]; with ``ay_max_mps2 = "grip"`` the point at ay = 0 is the grip search's."""
    return graph_for(problem).run(vehicle_curve_steps(problem, hp), hp)


def vehicle_curves(problem, hps, threads: int) -> list:
    """:func:`vehicle_curve` of each row of ``hps`` [m]: the rows in ``threads`` shares, each share
    on a thread of its own solved in lockstep (:meth:`VehicleGraph.run_batch`); the same curves,
    to the last bit. A thread's compiled calls release the GIL, so one share's solves run while
    the other's Python between rounds runs (a CasADi "thread" map of these calls, of 1-2 ms each,
    ran no faster than a serial one, while the axle's, of calls of half a second, gains 1.5x)."""
    from concurrent.futures import ThreadPoolExecutor

    graph, hps = graph_for(problem), np.asarray(hps, dtype=float)

    def share(rows):
        return graph.run_batch([vehicle_curve_steps(problem, hp) for hp in rows], rows, 1)

    parts = max(1, min(threads, len(hps) // 8))
    if parts == 1:
        return share(hps)
    with ThreadPoolExecutor(parts) as pool:
        return [c for part in pool.map(share, np.array_split(hps, parts)) for c in part]


def vehicle_curve_steps(problem, hp):
    """:func:`vehicle_curve` as a continuation (see :meth:`VehicleGraph.run`)."""
    graph = graph_for(problem)
    win = problem.performance
    windows = {"on_centre_rate": win.on_centre_window_mps2, "drop_rate": win.drop_window_mps2}
    grid, grip, start = yield from _grid_steps(problem, hp)
    if problem.load_case.ay_max_mps2 is not None:
        return (yield from graph.solve_steps(hp, grid, windows=windows))
    if not math.isfinite(grip):  # the probe: the caller says so
        probe = yield from graph.solve_steps(hp, grid, grip=False, performance=False, start=start)
        probe.grip_limit_mps2 = grip
        if probe.converged[0]:
            probe.performance = yield from graph.performance_steps(hp, probe.states[0])
        return probe
    curve = yield from graph.solve_steps(hp, grid, grip=False, windows=windows, start=start)
    curve.grip_limit_mps2 = grip
    return curve
