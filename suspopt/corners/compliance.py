"""Elastokinematics: a corner whose body-side joints sit in rubber bushings (docs/model.md §12).

A bushing is a linear translational spring at a body-side joint: a radial rate across its axis and
an axial rate along it [N/mm]. Its deflection moves the joint's point away from the body, and the
corner's own closure ``residual`` is evaluated with the moved points, so the compliant corner is
the rigid one with a few more unknowns. Under loads at the wheel (body held, held suspension
coordinate at its design value, rack held) the pose stationarises the total potential

    Pi(x, q) = 1/2 sum k_i q_i^2 - F_c . (c(x) - c0) - F_w . (w(x) - w0) - M . theta(x)

subject to the closure r(x, q) = 0, with q the bushing deflections along each bushing's own axes,
c and w the knuckle's material points at the design contact point and wheel centre, and
theta = 2 e_v the rotation vector of the pose's quaternion to first order. The stationarity
conditions with Lagrange multipliers lam (the joint forces) are solved by a CasADi rootfinder, so
derivatives with respect to the hardpoints and the loads flow through it.

Supported: McPherson's lower wishbone pivots h1 and h2 (axis: the pivot axis), its strut top
mount h4 (default axis: the strut, h5 -> h4), its inner track-rod joint h7 and the rack housing's
mounting to the body ``rack`` (default axis of both: the rack, +y; the housing's deflection moves
h7 too, in series with h7's own; the other corner's load on the housing is not on this rig); a
double wishbone's four wishbone pivots (axis: each wishbone's pivot axis), its ``inner_track_rod``
and ``rack`` as McPherson's. Each wishbone is rigid: when both its pivots are in bushings they
share one axial deflection (the distance between them kept to first order), resisted by both axial
rates; when one pivot is rigid it holds the wishbone axially. A double wishbone's lower wishbone
carries the damper: its points move with its pivots (the least turn of its axis about the front
pivot), the damper length staying the held coordinate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from suspopt.core import maths as m
from suspopt.core.validate import check_keys, finite
from suspopt.corners.base import quaternion_matrix
from suspopt.errors import ProblemError

# body-side joints a bushing may sit in, per corner type, and what each is
JOINTS = {
    "mcpherson": {
        "h1": "lower wishbone front pivot",
        "h2": "lower wishbone rear pivot",
        "h4": "strut top mount",
        "h7": "inner track-rod joint",
        "rack": "rack housing to body (moves h7 with the rack, in series with h7's own bushing)",
    },
    "double_wishbone": {
        "lower_front_pivot": "lower wishbone front pivot",
        "lower_rear_pivot": "lower wishbone rear pivot",
        "upper_front_pivot": "upper wishbone front pivot",
        "upper_rear_pivot": "upper wishbone rear pivot",
        "inner_track_rod": "inner track-rod joint",
        "rack": "rack housing to body (moves inner_track_rod with the rack, in series with its own bushing)",
    },
}
# each wishbone's pivot pair (front, rear): a pivot's bushing axis is the pair's axis
PIVOTS = {
    "mcpherson": (("h1", "h2"),),
    "double_wishbone": (("lower_front_pivot", "lower_rear_pivot"), ("upper_front_pivot", "upper_rear_pivot")),
}
BUSHING_KEYS = {"radial_N_per_mm", "axial_N_per_mm", "axis", "torsional_Nm_per_deg", "conical_Nm_per_deg"}
ROTATIONAL = ("torsional_Nm_per_deg", "conical_Nm_per_deg")
RATES = ("radial", "axial")  # a bushing's two rates, in the order of the design vector's factors
LOAD_SIZE = 9  # force at the contact point (3) [N], force at the wheel centre (3) [N], moment (3) [N m]
FORCE_SCALE_N = 1e3  # the force equations are written in kN so that every residual is of order 1e-3


@dataclass(frozen=True)
class Bushing:
    """One bushing: the joint it sits in, its radial and axial rates [N/mm], its axis (suspopt frame,
    any length) or None for the joint's default axis."""

    joint: str
    radial_N_per_mm: float
    axial_N_per_mm: float
    axis: tuple | None = None
    torsional_Nm_per_deg: float = 0.0  # about the axis (a wishbone pivot's: the wishbone's swing)
    conical_Nm_per_deg: float = 0.0  # about either radial direction (the link's tilt)

    def __post_init__(self):
        for key in ("radial_N_per_mm", "axial_N_per_mm", *ROTATIONAL):
            value = getattr(self, key)
            number = isinstance(value, int | float) and not isinstance(value, bool)
            rotational = key in ROTATIONAL
            if not number or not math.isfinite(value) or value < 0 or (value == 0 and not rotational):
                what = "a finite rate >= 0 N·m/deg" if rotational else "a finite rate > 0 N/mm"
                raise ProblemError(f"bushings.{self.joint}.{key}: must be {what}, got {value!r}")
        if self.axis is not None:
            if len(self.axis) != 3 or not all(math.isfinite(c) for c in self.axis):
                raise ProblemError(f"bushings.{self.joint}.axis: expected [x, y, z], got {list(self.axis)!r}")
            if math.hypot(*self.axis) < 1e-9:
                raise ProblemError(f"bushings.{self.joint}.axis: must not be the zero vector")

    def scaled(self, factor: float, axial: float | None = None) -> Bushing:
        """The same bushing with its radial rate times ``factor`` and its axial rate times ``axial``
        (default: ``factor`` too). The rotational rates stay: the ideal joint that stiff translational
        rates tend to has none (infinite ones would lock a wishbone's swing)."""
        axial = factor if axial is None else axial
        return replace(self, radial_N_per_mm=self.radial_N_per_mm * factor,
                       axial_N_per_mm=self.axial_N_per_mm * axial)  # fmt: skip

    @property
    def rotational(self) -> bool:
        return self.torsional_Nm_per_deg > 0 or self.conical_Nm_per_deg > 0


def rate_names(bushings) -> tuple:
    """The rate variables of these bushings, ``JOINT_radial_pct`` and ``JOINT_axial_pct`` each, in
    the order of their factors in a design vector."""
    return tuple(f"{b.joint}_{rate}_pct" for b in bushings for rate in RATES)


def check_bushings(bushings, suspension: str, label: str) -> None:
    """Every bushing must sit in a supported joint of this corner type, each joint once."""
    joints = JOINTS.get(suspension)
    if joints is None and bushings:
        raise ProblemError(f"bushings: not supported for a {label} corner yet")
    seen = set()
    for b in bushings:
        if b.joint not in joints:
            known = ", ".join(f"{k} ({v})" for k, v in joints.items())
            raise ProblemError(f"bushings.{b.joint}: not a bushed joint of a {label} corner (known: {known})")
        if b.joint in seen:
            raise ProblemError(f"bushings.{b.joint}: given twice")
        if _pair_of(b.joint, suspension) and b.axis is not None:
            raise ProblemError(
                f"bushings.{b.joint}.axis: a wishbone pivot's axis is the pivot axis; leave it out"
            )
        if not _pair_of(b.joint, suspension):
            if b.joint == "h4" and b.torsional_Nm_per_deg:
                raise ProblemError(
                    "bushings.h4.torsional_Nm_per_deg: the top mount's bearing lets the strut turn as the "
                    "wheel steers; give its conical rate only"
                )
            if b.joint != "h4" and b.rotational:
                key = "torsional_Nm_per_deg" if b.torsional_Nm_per_deg else "conical_Nm_per_deg"
                raise ProblemError(
                    f"bushings.{b.joint}.{key}: rotational rates are taken at the wishbone pivots (torsional "
                    "and conical) and the strut top mount h4 (conical); this joint stays a ball joint"
                )
        seen.add(b.joint)


def bushings_from_toml(table, iso8855: bool, where: str = "bushings") -> tuple:
    """The tables ``[WHERE.JOINT]`` as :class:`Bushing` s (axes in suspopt's frame); every message
    names its key under ``where`` (``bushings``, or ``rear.bushings`` for a whole car's rear)."""
    prefix = where[: -len("bushings")]
    if not isinstance(table, dict):
        raise ProblemError(f"{where}: expected tables [{where}.JOINT]")
    out = []
    for joint, spec in table.items():
        if not isinstance(spec, dict):
            raise ProblemError(f"{where}.{joint}: expected a table [{where}.{joint}]")
        check_keys(spec, BUSHING_KEYS, f"{where}.{joint}")
        for req in ("radial_N_per_mm", "axial_N_per_mm"):
            if req not in spec:
                raise ProblemError(f"{where}.{joint}.{req}: missing")
        axis = spec.get("axis")
        if axis is not None:
            if not isinstance(axis, list) or len(axis) != 3:
                raise ProblemError(f"{where}.{joint}.axis: expected [x, y, z], got {axis!r}")
            axis = tuple(finite(f"{where}.{joint}.axis[{c}]", v) for c, v in zip("xyz", axis, strict=True))
            axis = (-axis[0], -axis[1], axis[2]) if iso8855 else axis
        try:
            turns = {k: spec[k] for k in ROTATIONAL if k in spec}
            out.append(Bushing(str(joint), spec["radial_N_per_mm"], spec["axial_N_per_mm"], axis, **turns))
        except ProblemError as exc:  # Bushing names its keys bushings.JOINT.KEY
            raise ProblemError(f"{prefix}{exc}") from None
    return tuple(out)


def bushings_to_toml(bushings, where: str = "bushings") -> list[str]:
    """The ``[WHERE.JOINT]`` tables of ``bushings`` (suspopt's frame), each after an empty line."""
    lines = []
    for b in bushings:
        lines += ["", f"[{where}.{b.joint}]", f"radial_N_per_mm = {float(b.radial_N_per_mm)!r}",
                  f"axial_N_per_mm = {float(b.axial_N_per_mm)!r}"]  # fmt: skip
        if b.axis is not None:
            lines.append(f"axis = [{', '.join(repr(float(c)) for c in b.axis)}]")
        lines += [f"{k} = {float(getattr(b, k))!r}" for k in ROTATIONAL if getattr(b, k)]
    return lines


def _pair_of(joint: str, kind: str) -> tuple:
    """The pivot pair the joint belongs to, or ()."""
    return next((pair for pair in PIVOTS.get(kind, ()) if joint in pair), ())


def _turn(v, a, b):
    """v turned by the least rotation that takes the unit vector a to the unit vector b (smooth at a = b)."""
    w, c = m.cross(a, b), m.dot(a, b)
    return v * c + m.cross(w, v) + w * m.dot(w, v) / (1 + c)


def _radial_basis(a):
    """Two unit vectors normal to the unit vector a and to each other."""
    helper = m.if_else(m.fabs(a[2]) < 0.9, m.vertcat(0, 0, 1), m.vertcat(1, 0, 0))
    r1 = m.unit(m.cross(a, helper))
    return r1, m.cross(a, r1)


class CompliantCorner:
    """A :class:`~suspopt.corners.base.RigidCorner` with bushings in some of its body-side joints.

    ``coordinates`` lists the bushing deflection coordinates q_i as (name, rate [N/m], ((point,
    unit vector), ...)): a point's displacement is the sum of q_i times its vector over the
    coordinates that move it. ``factors`` (numbers or symbols, two per bushing in the order of
    :func:`rate_names`) multiply each bushing's radial and axial rate; a wishbone's shared axial
    coordinate has the sum of its pivots' axial rates, each times its own factor.
    """

    def __init__(self, corner, bushings, factors=None):
        self.corner = corner
        self.bushings = tuple(bushings)
        self.factors = factors
        self.kind = corner.type_name
        self.coordinates = self._coordinates()

    @property
    def n_q(self) -> int:
        return len(self.coordinates)

    def _axis(self, b):
        p, pair = self.corner.points, _pair_of(b.joint, self.kind)
        if pair:
            return m.unit(p[pair[0]] - p[pair[1]])
        if b.axis is not None:
            return m.unit(m.vertcat(*b.axis))
        if b.joint == "h4":
            return m.unit(p["h4"] - p["h5"])
        return m.vertcat(0, 1, 0)  # the inner track-rod joint's and the rack housing's: the rack

    def _coordinates(self):
        out, axial = [], {pair: [] for pair in PIVOTS[self.kind]}
        for i, b in enumerate(self.bushings):
            a = self._axis(b)
            point = self.corner.INNER_TRACK_ROD if b.joint == "rack" else b.joint
            r1, r2 = _radial_basis(a)
            k_rad, k_ax = 1e3 * b.radial_N_per_mm, 1e3 * b.axial_N_per_mm
            if self.factors is not None:
                k_rad, k_ax = k_rad * self.factors[2 * i], k_ax * self.factors[2 * i + 1]
            out += [(f"{b.joint}_radial{n}", k_rad, ((point, r),)) for n, r in ((1, r1), (2, r2))]
            pair = _pair_of(b.joint, self.kind)
            if pair:
                axial[pair].append((b.joint, k_ax, a))
            else:
                out.append((f"{b.joint}_axial", k_ax, ((point, a),)))
        for pair, shared in axial.items():
            if len(shared) == len(pair):  # both pivots compliant: one axial motion of the wishbone
                name = "_".join(pair) + "_axial"
                out.append((name, sum(k for _, k, _ in shared), tuple((j, a) for j, _, a in shared)))
        return out

    def displacements(self, q) -> dict:
        """The body-side joints' displacements [m] for bushing deflections q."""
        out = {}
        for i, (_, _, moves) in enumerate(self.coordinates):
            for joint, u in moves:
                out[joint] = out.get(joint, 0) + q[i] * u
        return out

    def displaced(self, q):
        """The rigid corner with its bushed joints moved by the deflections q (link dimensions kept)."""
        c, moved = self.corner, self.displacements(q)
        points = {**c.points, **{j: c.points[j] + d for j, d in moved.items()}}
        if self.kind == "mcpherson":
            (first, second), = PIVOTS[self.kind]
            axis = m.unit(points[first] - points[second])
            along = m.dot(c.arm_centre - c.points[first], c.arm_axis)  # the foot of h3 on the rigid wishbone
            return replace(c, points=points, arm_axis=axis, arm_centre=points[first] + along * axis)
        # double wishbone: the lower wishbone's own points (its ball joint's design position, the
        # damper's lower end) move with its pivots, by the least rotation of its axis about the front one
        front, rear = PIVOTS[self.kind][0]
        a0, a1 = m.unit(c.points[front] - c.points[rear]), m.unit(points[front] - points[rear])
        for h in ("lower_ball_joint", "damper_lower"):
            points[h] = points[front] + _turn(c.points[h] - c.points[front], a0, a1)
        return replace(c, points=points)

    def residual(self, x, q, coordinate, rack_travel):
        """The corner's own closure with the bushed joints displaced [m]."""
        return self.displaced(q).residual(x, coordinate, rack_travel)

    def elastic_energy(self, q, x=None):
        """1/2 sum k_i q_i^2 [J], and with the pose x the rotational bushings' energy too."""
        energy = 0.5 * sum(k * q[i] ** 2 for i, (_, k, _) in enumerate(self.coordinates))
        return energy if x is None else energy + self.rotational_energy(x, q)

    @property
    def has_rotational(self) -> bool:
        return any(b.rotational for b in self.bushings)

    def _link_frames(self, x, q):
        """Each rotationally bushed joint's link: (bushing, its frame now, its frame at design).

        A wishbone's frame is built from its pivots and its ball joint (e1 along the pivot axis,
        e2 toward the ball joint across it); the top mount's link is the strut, whose axis alone
        matters (its conical rate only)."""
        c, d = self.corner, self.displaced(q)
        knuckle, knuckle0 = c.knuckle_points(x), c.knuckle_points(c.design_pose())
        ball = {"h1": "h3", "h2": "h3", "lower_front_pivot": "lower_ball_joint",
                "lower_rear_pivot": "lower_ball_joint", "upper_front_pivot": "upper_ball_joint",
                "upper_rear_pivot": "upper_ball_joint"}  # fmt: skip
        out = []
        for b in self.bushings:
            if not b.rotational:
                continue
            pair = _pair_of(b.joint, self.kind)
            if not pair:  # h4: the strut's axis (h5 -> h4 at design), turned with the knuckle
                strut0 = m.unit(c.points["h4"] - c.points["h5"])
                out.append((b, quaternion_matrix(x[3:7]) @ strut0, strut0))
                continue
            frames = []
            for pts, p_ball in ((d.points, knuckle[ball[b.joint]]), (c.points, knuckle0[ball[b.joint]])):
                e1 = m.unit(pts[pair[0]] - pts[pair[1]])
                arm = p_ball - pts[pair[0]]
                e2 = m.unit(arm - m.dot(arm, e1) * e1)
                frames.append(m.horzcat(e1, e2, m.cross(e1, e2)))
            out.append((b, frames[0], frames[1]))
        return out

    def rotational_energy(self, x, q):
        """1/2 sum (k_t theta_a^2 + k_c (theta_r1^2 + theta_r2^2)) [J] over the rotationally bushed
        joints: theta the rotation vector of the link from its design orientation (sin of the angle
        times the axis: first order), resolved on the bushing's design axes (a and two radial)."""
        energy = 0
        per_rad = 180 / math.pi
        for b, now, design in self._link_frames(x, q):
            a = self._axis(b)
            r1, r2 = _radial_basis(a)
            k_t, k_c = b.torsional_Nm_per_deg * per_rad, b.conical_Nm_per_deg * per_rad
            if now.shape[1] == 1:  # an axis only: its tilt
                theta = m.cross(design, now)
            else:
                rot = now @ design.T
                theta = 0.5 * m.vertcat(rot[2, 1] - rot[1, 2], rot[0, 2] - rot[2, 0], rot[1, 0] - rot[0, 1])
            energy = energy + 0.5 * (k_t * m.dot(theta, a) ** 2
                                     + k_c * (m.dot(theta, r1) ** 2 + m.dot(theta, r2) ** 2))  # fmt: skip
        return energy

    def material_points(self, x):
        """The knuckle's material points at the design contact point and wheel centre, at pose x."""
        c = self.corner
        x0 = c.design_pose()
        contact0 = c.contact_point(x0, m.vertcat(0, 0, 1))
        om0, b0 = c.design_origin, c.design_frame
        om, rot = x[0:3], c.orientation(x)
        contact = om + rot @ (b0.T @ (contact0 - om0))
        return contact, c.wheel_centre(x)

    def load_work(self, x, loads):
        """The work of constant loads (F_c, F_w, M) from the design pose to pose x [J]."""
        contact, centre = self.material_points(x)
        contact0, centre0 = self.material_points(self.corner.design_pose())
        theta = 2 * x[4:7]
        return (m.dot(loads[0:3], contact - contact0) + m.dot(loads[3:6], centre - centre0)
                + m.dot(loads[6:9], theta))  # fmt: skip

    def potential(self, x, q, loads):
        """The total potential Pi(x, q) [J] (module docstring)."""
        return self.elastic_energy(q, x) - self.load_work(x, loads)

    def equilibrium(self, z, loads, coordinate, rack_travel=0.0):
        """The stationarity of Pi + lam . r and the closure, in z = (x, q, lam), scaled to metres.

        The pose equations are in kN (kN m), the bushing equations are divided by their rates
        (q_i + (J_q^T lam)_i / k_i, metres: the rigid limit is q = 0), the closure is in metres.
        """
        x, q, lam = self.unpack(z)
        r = self.residual(x, q, coordinate, rack_travel)
        lagrangian = self.potential(x, q, loads) + m.dot(lam, r)
        rates = m.vertcat(*(k for _, k, _ in self.coordinates))
        grad_q = m.jacobian(lagrangian, q).T / rates if self.n_q else m.vertcat()
        return m.vertcat(m.jacobian(lagrangian, x).T / FORCE_SCALE_N, grad_q, r)

    def loaded_equations(self, x, length, q, lam, rack_travel, power, preload=None) -> dict:
        """The corner's equilibrium under loads that follow the pose, as load cases apply them.

        ``power(xd)`` is the virtual power of the loads on the knuckle for a pose rate xd (linear
        in xd: a tyre's force at the material point now at its contact patch, its moment, a bar's
        force), so its gradient Q_x is the loads' generalised force, taken at the current pose
        rather than from a potential. With the multipliers lam (the KC rig's sign) the rows are:

        - ``closure`` r(x, q, L, s) = 0 [m];
        - ``pose``: (J_x^T lam - Q_x) / 1 kN = 0;
        - ``bushings``: q + (J_q^T lam - f0) / k = 0 [m], f0 = ``preload`` (the joint forces
          along each coordinate at q = 0; none: zero);
        - ``length``: J_L^T lam [N], to be balanced by the held coordinate's own force (the car's
          spring) or left free (the axle, whose wheel is put on the ground instead);
        - ``rack_force``: -J_s^T lam [N], the loads' generalised force on the rack travel s held
          by the rack (the rigid corner's virtual work, which it equals as the rates grow).
        """
        length_s, rack_s, xd = m.sym("length_s"), m.sym("rack_s"), m.sym("xd", 7)
        r_s = self.residual(x, q, length_s, rack_s)
        at = m.vertcat(length, rack_travel)
        j_l = m.substitute(m.jacobian(r_s, length_s), m.vertcat(length_s, rack_s), at)
        j_s = m.substitute(m.jacobian(r_s, rack_s), m.vertcat(length_s, rack_s), at)
        r = self.residual(x, q, length, rack_travel)
        q_x = m.jacobian(power(xd), xd).T
        rates = m.vertcat(*(k for _, k, _ in self.coordinates))
        bushing = m.vertcat()
        turn_x, turn_q = 0, 0  # the rotational bushings' generalised forces (zero at design)
        if self.has_rotational:
            energy = self.rotational_energy(x, q)
            turn_x, turn_q = m.jacobian(energy, x).T, m.jacobian(energy, q).T
        if self.n_q:
            f0 = 0 if preload is None else preload
            bushing = q + (m.jacobian(r, q).T @ lam + turn_q - f0) / rates
        return {"closure": r, "pose": (m.jacobian(r, x).T @ lam + turn_x - q_x) / FORCE_SCALE_N,
                "bushings": bushing, "length": m.dot(j_l, lam), "rack_force": -m.dot(j_s, lam)}  # fmt: skip

    def static_forces(self, x0, length0, rack_travel, power):
        """(lam0, f0) of the rigid corner at pose x0 under the loads of ``power``: the joint forces
        and the bushing forces along each coordinate there (no deflection). A load case measures
        the deflections from its static state, with f0 as the bushings' preload, so that the
        static state of the compliant corner is the rigid one's."""
        q0 = m.DM.zeros(self.n_q)
        xd = m.sym("xd", 7)
        xs, qs = m.sym("xs", 7), m.sym("qs", self.n_q)
        r_sym = self.residual(xs, qs, length0, rack_travel)
        j_x = m.substitute(m.jacobian(r_sym, xs), m.vertcat(xs, qs), m.vertcat(x0, q0))
        j_q = m.substitute(m.jacobian(r_sym, qs), m.vertcat(xs, qs), m.vertcat(x0, q0))
        lam0 = m.solve(j_x.T, m.jacobian(power(xd), xd).T)
        return lam0, j_q.T @ lam0

    def unpack(self, z):
        """(pose x, deflections q, multipliers lam) of a solution vector z."""
        return z[0:7], z[7 : 7 + self.n_q], z[7 + self.n_q :]

    def start(self):
        """The design pose, no deflection, no joint force: the starting point of the rootfinder."""
        return m.vertcat(self.corner.design_pose(), m.DM.zeros(self.n_q + 7))
