"""Suspension design factors: pure functions of the steering axis, the wheel and the ground.

Conventions (suspopt frame: x rearward, y right, z up; "inboard" is toward y = 0):

``iso`` (default, the Lotus/ISO static-value definitions)
    G is the steering-axis point at ground height (z = z_wc - Re), W the axis point at
    wheel-centre height, P the contact point directly below the wheel centre.

    - ``castor_deg``: side-view inclination of the axis, positive with its top rearward.
    - ``kpi_deg``: front-view inclination, positive with its top inboard.
    - ``castor_trail_mm`` = x_P - x_G: positive when the axis meets the ground ahead of P.
    - ``scrub_radius_mm``: lateral G - P, positive when G is inboard of P.
    - ``kingpin_offset_wc_mm``: lateral W - wheel centre, positive when W is inboard.
    - ``castor_offset_wc_mm`` = x_W - x_wc: positive when the axis passes behind the centre.
    - ``camber_deg``: negative with the wheel top leaning inboard; ``toe_deg``: positive toe-in.
    - ``steering_arm_mm``: perpendicular distance from the outer track-rod joint to the axis.

``thesis``
    The six steering-axis factors as the thesis' appendix C.3 computes them, its errors kept
    (the castor-trail formula; 3-D distances for the two wheel-centre offsets; its scrub formula
    equals the iso one on a left corner, docs/model.md §3.2 and §8.1), so that its study can be
    reproduced. Computed on the left corner (a right corner is mirrored first).

Expressions here take metres and radians and work on numbers and CasADi symbols alike;
:func:`design_factors` is the public numeric wrapper in millimetres and degrees.
"""

from __future__ import annotations

import math

import numpy as np

from suspopt.core import maths as m

CONVENTIONS = ("iso", "thesis")
STEERING_AXIS_FACTORS = (
    "castor_deg", "kpi_deg", "castor_trail_mm", "scrub_radius_mm",
    "kingpin_offset_wc_mm", "castor_offset_wc_mm",
)  # fmt: skip
DESIGN_FACTORS = STEERING_AXIS_FACTORS + (
    "camber_deg", "toe_deg", "roll_centre_height_mm", "steering_arm_mm",
)  # fmt: skip


def point_at_height(a, b, z):
    """The point of line a-b at height z."""
    t = (z - a[2]) / (b[2] - a[2])
    return a + t * (b - a)


def foot_on_line(p, a, b):
    """Foot of the perpendicular from p on the line through a and b."""
    u = m.unit(b - a)
    return a + m.dot(p - a, u) * u


def distance_to_line(p, a, b):
    return m.norm(p - foot_on_line(p, a, b))


def steering_axis_iso(lower, upper, wc, re, inboard):
    """The six steering-axis factors, ISO definitions [rad, m]; ``inboard`` = +1 left, -1 right."""
    d = upper - lower
    castor = m.atan2(d[0], d[2])
    kpi = m.atan2(inboard * d[1], d[2])
    g = point_at_height(lower, upper, wc[2] - re)
    w = point_at_height(lower, upper, wc[2])
    return {
        "castor": castor,
        "kpi": kpi,
        "castor_trail": wc[0] - g[0],
        "scrub_radius": inboard * (g[1] - wc[1]),
        "kingpin_offset_wc": inboard * (w[1] - wc[1]),
        "castor_offset_wc": w[0] - wc[0],
    }


def steering_axis_thesis(lower, upper, wc, re):
    """The thesis' appendix C.3 formulas, for a left corner [rad, m]."""
    h3, h4, h8 = lower, upper, wc
    kpi = m.atan((h4[1] - h3[1]) / (h4[2] - h3[2]))
    castor = -m.atan((h3[0] - h4[0]) / (h4[2] - h3[2]))
    r = foot_on_line(h8, h3, h4) - h8
    trail = m.tan(castor) * (re + (h3[0] - h8[0]) / m.tan(castor) + h8[2] - h3[2])
    scrub = m.tan(-kpi) * (re - ((h8[2] - h3[2]) + (h3[1] - h8[1]) / m.tan(kpi)))
    return {
        "castor": castor,
        "kpi": kpi,
        "castor_trail": trail,
        "scrub_radius": scrub,
        "kingpin_offset_wc": m.sqrt(r[1] ** 2 + r[2] ** 2),
        "castor_offset_wc": m.sqrt(r[0] ** 2 + r[2] ** 2),
    }


_DEG = 180.0 / math.pi


def steering_axis_factors(lower, upper, wc, re, convention: str, inboard: float) -> dict:
    """The six steering-axis factors under their data-dictionary names [mm, deg].

    ``inboard`` is +1 for a left corner, -1 for a right one; the thesis' formulas are applied to
    the mirrored (left) corner of a right one. Works on numbers and CasADi symbols.
    """
    if convention == "iso":
        f = steering_axis_iso(lower, upper, wc, re, inboard)
    else:
        if inboard < 0:
            lower, upper, wc = (m.vertcat(p[0], -p[1], p[2]) for p in (lower, upper, wc))
        f = steering_axis_thesis(lower, upper, wc, re)
    return {
        "castor_deg": _DEG * f["castor"],
        "kpi_deg": _DEG * f["kpi"],
        "castor_trail_mm": 1e3 * f["castor_trail"],
        "scrub_radius_mm": 1e3 * f["scrub_radius"],
        "kingpin_offset_wc_mm": 1e3 * f["kingpin_offset_wc"],
        "castor_offset_wc_mm": 1e3 * f["castor_offset_wc"],
    }


def wheel_angles(spin_axis_outboard):
    """Camber and toe [rad] from the wheel's spin axis, pointing outboard (either side)."""
    a = spin_axis_outboard
    camber = -m.asin(a[2] / m.norm(a))
    toe = m.atan2(-a[0], m.fabs(a[1]))
    return camber, toe


def design_spin_axis(camber_rad: float, toe_rad: float, outboard: float) -> np.ndarray:
    """Outboard unit spin axis for a static camber and toe; ``outboard`` = -1 left, +1 right."""
    return np.array(
        [
            -math.sin(toe_rad) * math.cos(camber_rad),
            outboard * math.cos(toe_rad) * math.cos(camber_rad),
            -math.sin(camber_rad),
        ]
    )


def _line_intersection_2d(p1, d1, p2, d2):
    """Intersection of p1 + t d1 and p2 + u d2 in a plane (2-vectors)."""
    det = d1[0] * d2[1] - d1[1] * d2[0]
    t = ((p2[0] - p1[0]) * d2[1] - (p2[1] - p1[1]) * d2[0]) / det
    return p1[0] + t * d1[0], p1[1] + t * d1[1]


def roll_centre_z(h1, h2, h3, h4, h5, contact):
    """Height z of the front-view roll centre of a McPherson axle [m, frame z].

    The instant centre is where the line through h4 perpendicular to the strut (h5 -> h4) meets
    the lower-arm line (from the pivot axis' pierce point in the plane x = x_h3, through h3);
    the roll centre is where the line from the contact point through it crosses y = 0.
    """
    t = (h3[0] - h1[0]) / (h2[0] - h1[0])
    pivot = h1 + t * (h2 - h1)
    strut = h4 - h5
    ic_y, ic_z = _line_intersection_2d(
        (h4[1], h4[2]), (-strut[2], strut[1]), (h3[1], h3[2]), (h3[1] - pivot[1], h3[2] - pivot[2])
    )
    return contact[2] + (ic_z - contact[2]) * (0 - contact[1]) / (ic_y - contact[1])


def design_factors(
    axis_lower,
    axis_upper,
    wheel_centre,
    loaded_radius,
    convention: str = "iso",
    *,
    spin_axis=None,
    steering_point=None,
) -> dict:
    """Design factors of any suspension from its steering axis and wheel [mm, deg].

    Parameters
    ----------
    axis_lower, axis_upper : array_like, shape (3,)
        Two points of the steering axis, lower and upper (McPherson: h3 and h4) [mm].
    wheel_centre : array_like, shape (3,)
        Wheel centre [mm]; the sign of its y gives the side (y < 0 left).
    loaded_radius : float
        Loaded tyre radius Re [mm].
    convention : {"iso", "thesis"}
        See the module docstring.
    spin_axis : array_like, optional
        Outboard spin axis, for camber and toe (default: lateral, both zero).
    steering_point : array_like, optional
        Outer track-rod joint, for ``steering_arm_mm``.

    Returns
    -------
    dict
        ``castor_deg``, ``kpi_deg``, ``castor_trail_mm``, ``scrub_radius_mm``,
        ``kingpin_offset_wc_mm``, ``castor_offset_wc_mm``, ``camber_deg``, ``toe_deg`` and, with
        ``steering_point``, ``steering_arm_mm``.
    """
    from suspopt.errors import ProblemError

    if convention not in CONVENTIONS:
        raise ProblemError(f"convention: {convention!r} is not one of {', '.join(CONVENTIONS)}")
    lower, upper, wc = (np.asarray(p, dtype=float) * 1e-3 for p in (axis_lower, axis_upper, wheel_centre))
    loaded_radius_m = float(loaded_radius) * 1e-3
    if wc[1] == 0:
        raise ProblemError("wheel_centre: y = 0 gives no side; the left wheel has y < 0")
    inboard = -1.0 if wc[1] > 0 else 1.0
    arm = None
    if steering_point is not None:
        h6 = np.asarray(steering_point, dtype=float) * 1e-3
        arm = 1e3 * m.to_float(distance_to_line(h6, lower, upper))
    f = steering_axis_factors(lower, upper, wc, loaded_radius_m, convention, inboard)
    out = {k: m.to_float(v) for k, v in f.items()}
    axis = np.array([0.0, -inboard, 0.0]) if spin_axis is None else np.asarray(spin_axis, float)
    camber, toe = wheel_angles(axis)
    out["camber_deg"] = _DEG * m.to_float(camber) + 0.0  # + 0.0: no "-0.0" in tables
    out["toe_deg"] = _DEG * m.to_float(toe) + 0.0
    if arm is not None:
        out["steering_arm_mm"] = arm
    return out
