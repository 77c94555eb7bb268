"""The K&C rig: the compliant corner under loads at the wheel, body held (docs/model.md §12).

:class:`KCRig` builds one CasADi function of the hardpoints and the loads that solves the
compliant corner's equilibrium (:class:`~suspopt.corners.compliance.CompliantCorner`) with the held
suspension coordinate at its design value and the rack held, and returns the wheel's toe and
camber, the displacements of its material points at the design contact point and wheel centre, its
rotation vector and the bushing deflections. :func:`kc_tests` runs the rig's tests and reports
them as a rig does.

Signs (left corner, suspopt's frame x rearward, y right, z up): a lateral force is positive
inboard (+y, the outer wheel's cornering force); an aligning moment is positive about +z (the sense
of the tyre's moment that comes with an inboard lateral force: it turns the wheel toward toe-out);
a longitudinal force is positive rearward (+x, braking). Steer is the toe change, positive toe-in;
camber positive with the wheel top leaning outboard; a compliance [mm/kN] is the load point's
displacement along the load per kN.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from suspopt import corners
from suspopt.core import maths as m
from suspopt.core.geometry import wheel_angles
from suspopt.corners.compliance import LOAD_SIZE, CompliantCorner

_DEG = 180 / math.pi
OUTPUTS = (
    "toe_deg", "camber_deg", "contact_dx_mm", "contact_dy_mm", "contact_dz_mm",
    "centre_dx_mm", "centre_dy_mm", "centre_dz_mm", "rot_x_deg", "rot_y_deg", "rot_z_deg",
)  # fmt: skip
TOL = 1e-13  # of the scaled equilibrium residual (metres and kN)


class KCRig:
    """The compliant corner of a problem on a K&C rig (body held, held coordinate at design).

    ``solve(hp, loads)`` -> (outputs, residual): ``OUTPUTS`` then the bushing deflections [mm],
    and the largest scaled residual of the solution; ``loads`` = (F at the contact point [N],
    F at the wheel centre [N], moment [N m]) in suspopt's frame. ``bushings`` replaces the problem's.
    """

    def __init__(self, problem, bushings=None):
        kind = corners.get(problem.suspension).corner
        hp = m.sym("hp", kind.n_coordinates)
        radius = problem.vehicle.loaded_radius_mm * 1e-3
        corner = kind.build(hp, radius, math.radians(problem.static_camber_deg),
                            math.radians(problem.static_toe_deg), outboard=-1.0)  # fmt: skip
        self.compliant = cc = CompliantCorner(corner, problem.bushings if bushings is None else bushings)
        self.joints = [f"{name}_mm" for name, _, _ in cc.coordinates]
        z, loads = m.sym("z", 14 + cc.n_q), m.sym("loads", LOAD_SIZE)
        equilibrium = m.Function("kc_equilibrium", [z, m.vertcat(hp, loads)],
                                 [cc.equilibrium(z, loads, corner.design_coordinate)])  # fmt: skip
        x, q, _ = cc.unpack(z)
        camber, toe = wheel_angles(corner.spin_axis(x))
        camber0, toe0 = wheel_angles(corner.spin_axis(corner.design_pose()))
        contact, centre = cc.material_points(x)
        contact0, centre0 = cc.material_points(corner.design_pose())
        out = m.vertcat(_DEG * (toe - toe0), _DEG * (camber - camber0), 1e3 * (contact - contact0),
                        1e3 * (centre - centre0), _DEG * 2 * x[4:7], 1e3 * q)  # fmt: skip
        outputs = m.Function("kc_outputs", [z, hp], [out])
        start = m.Function("kc_start", [hp], [cc.start()])
        rootfinder = m.rootfinder("kc_pose", equilibrium, tol=TOL, max_iter=30)
        hp_mx = m.MX.sym("hp", kind.n_coordinates)
        f_contact, f_centre, moment = (m.MX.sym(name, 3) for name in ("f_contact", "f_centre", "moment"))
        loads_mx = m.vertcat(f_contact, f_centre, moment)
        p = m.vertcat(hp_mx, loads_mx)
        z_sol = rootfinder(start(hp_mx), p)
        disp = outputs(z_sol, hp_mx)
        self.solve = m.Function("kc_solve", [hp_mx, f_contact, f_centre, moment],
                                [disp, m.norm_inf(equilibrium(z_sol, p))])  # fmt: skip
        response = m.vertcat(disp[2:5] / 1e3, disp[8:11] / _DEG)  # contact [m], rotation vector [rad]
        # SI: the displacements conjugate to (F at the contact point, M), so Maxwell-Betti makes it symmetric
        jac = m.horzcat(m.jacobian(response, f_contact), m.jacobian(response, moment))
        self.compliance = m.Function("kc_compliance", [hp_mx, f_contact, f_centre, moment], [jac])

    def compliance_matrix(self, hp, loads) -> np.ndarray:
        """The 6 x 6 compliance at the contact patch: d(contact displacement [m], rotation vector
        [rad]) / d(F at the contact point [N], moment [N m]), at the given loads."""
        loads = np.asarray(loads, dtype=float)
        return m.to_numpy(self.compliance(hp, loads[0:3], loads[3:6], loads[6:9]))

    def pose(self, hp, loads):
        """(outputs as a dict, the bushing deflections [mm], residual; NaN where the pose is not
        finite) at one load vector."""
        loads = np.asarray(loads, dtype=float)
        out, res = self.solve(hp, loads[0:3], loads[3:6], loads[6:9])
        values = m.to_numpy(out).ravel()
        # CasADi's inf-norm skips NaN (a failed Newton's NaN rows give 0), so a NaN pose is no solution
        res = float(res) if np.isfinite(values).all() else math.nan
        return dict(zip(OUTPUTS, values, strict=False)), values[len(OUTPUTS):], res


def load_vector(kind: str, value: float) -> np.ndarray:
    """The rig's load vector of one test: ``lateral``/``longitudinal`` at the contact point,
    ``longitudinal_centre`` at the wheel centre [N], ``aligning`` [N m]."""
    loads = np.zeros(LOAD_SIZE)
    index = {"lateral": 1, "longitudinal": 0, "longitudinal_centre": 3, "aligning": 8}[kind]
    loads[index] = value
    return loads


TESTS = (  # (test, the measured displacement, value name stem, per)
    ("lateral", "contact_dy_mm", "lateral"),
    ("aligning", None, "aligning"),
    ("longitudinal", "contact_dx_mm", "longitudinal"),
    ("longitudinal_centre", "centre_dx_mm", "longitudinal_centre"),
)


def kc_tests(rig: KCRig, hp, lateral_n: float, aligning_nm: float, longitudinal_n: float, points: int = 21):
    """The rig's tests from -load to +load: (the table of every point, the rig's values, converged).

    The values are slopes from the two end points, (v(+P) - v(-P)) / 2P: steer and camber
    [deg/kN] or [deg/(kN m)], compliance [mm/kN].
    """
    amplitude = {"lateral": lateral_n, "aligning": aligning_nm, "longitudinal": longitudinal_n,
                 "longitudinal_centre": longitudinal_n}  # fmt: skip
    rows, worst = [], 0.0
    for test, _, _ in TESTS:
        for value in np.linspace(-amplitude[test], amplitude[test], points):
            out, q, res = rig.pose(hp, load_vector(test, value))
            worst = max(worst, res) if np.isfinite(res) else math.inf
            rows.append({"test": test, "load": value, **out, **dict(zip(rig.joints, q, strict=True)),
                         "residual": res, "converged": bool(np.isfinite(res) and res < 1e-9)})  # fmt: skip
    table = pd.DataFrame(rows)
    values = {}
    for test, disp, stem in TESTS:
        part = table[table.test == test]
        lo, hi = part.iloc[0], part.iloc[-1]
        span_k = (hi.load - lo.load) / 1e3
        per = "kNm" if test == "aligning" else "kN"
        values[f"{stem}_steer_deg_per_{per}"] = (hi.toe_deg - lo.toe_deg) / span_k
        values[f"{stem}_camber_deg_per_{per}"] = (hi.camber_deg - lo.camber_deg) / span_k
        if disp is not None:
            values[f"{stem}_compliance_mm_per_kN"] = (hi[disp] - lo[disp]) / span_k
    return table, values, worst < 1e-9
