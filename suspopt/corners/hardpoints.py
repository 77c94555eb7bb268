"""Hardpoint names and hardpoint offsets.

Points (left corner, suspopt frame: x rearward, y right, z up, mm):

==== ================================================= ========
h1   lower wishbone front pivot                        body
h2   lower wishbone rear pivot                         body
h3   lower wishbone outer ball joint                   knuckle
h4   strut top mount                                   body
h5   strut slider upper axis point                     knuckle
h6   outer track-rod ball joint                        knuckle
h7   inner track-rod ball joint                        rack
h8   wheel centre                                      knuckle
==== ================================================= ========

Another corner type names its own points (a double wishbone's are described in
:mod:`suspopt.corners.double_wishbone`); the registry :mod:`suspopt.corners` knows them all.

An offset is named ``POINT_dC_mm`` (C in x, y, z; ``h3_dz_mm``, ``lower_ball_joint_dx_mm``) and
moves coordinate C of that point by that many millimetres in suspopt's frame, and with it the
points that follow it (a double wishbone's ``wheel_centre`` carries its ``spindle``:
``CornerType.moves_with``). The thesis' study
moves h3 x,y,z, h4 x,y,z and h8 x,y; a double wishbone's default study moves both ball joints in
x, y, z and the wheel centre in x, y.
"""

from __future__ import annotations

import re

import numpy as np

from suspopt import corners
from suspopt.errors import ProblemError

# the McPherson names, for the callers that name the thesis' points
HARDPOINTS = ("h1", "h2", "h3", "h4", "h5", "h6", "h7", "h8")
THESIS_FACTORS = (
    "h3_dx_mm", "h3_dy_mm", "h3_dz_mm", "h4_dx_mm", "h4_dy_mm", "h4_dz_mm", "h8_dx_mm", "h8_dy_mm",
)  # fmt: skip
ALL_OFFSETS = tuple(f"{h}_d{c}_mm" for h in HARDPOINTS for c in "xyz")
_OFFSET = re.compile(r"^([a-z0-9_]+?)_d([xyz])_mm$")
_RATE = re.compile(r"^([a-z0-9_]+?)_(radial|axial)_pct$")  # a bushing rate's change (corners.compliance)


def parse_rate_name(name: str) -> tuple | None:
    """``"h1_radial_pct"`` -> ``("h1", "radial")``: a bushing rate's change in % of its file value;
    None for a name that is no rate name (whether the problem has that bushing is its own check)."""
    match = _RATE.match(name)
    return None if match is None else (match.group(1), match.group(2))


def type_of_point(point: str) -> str | None:
    """The corner type that has a point of this name (None if none has)."""
    spec = corners.find(lambda s: point in s.points)
    return None if spec is None else spec.name


def offsets_of(suspension: str) -> tuple[str, ...]:
    """Every offset name of a suspension type, in the order of its flat coordinate vector."""
    return corners.get(suspension).offsets


def default_factors(suspension: str) -> tuple[str, ...]:
    """The offsets a study of this suspension type moves by default."""
    return corners.get(suspension).default_factors


def suspension_of(hardpoints_mm) -> str:
    """The suspension type whose point names these are (by the first name)."""
    return corners.type_of_points(hardpoints_mm)


def parse_offset_name(name: str) -> tuple[str, int]:
    """``"h3_dz_mm"`` -> ``("h3", 2)``; anything else raises :class:`ProblemError`."""
    match = _OFFSET.match(name)
    if parse_rate_name(name) is not None:
        raise ProblemError(
            f"{name}: a bushing rate, not a hardpoint offset; the inverse design's [design_space], "
            "--offset and a tolerances file take rates, this does not"
        )
    if not match or type_of_point(match.group(1)) is None:
        examples = "; ".join(f"{', '.join(s.points[:3])}, ... of a {s.label}" for s in corners.every())
        raise ProblemError(
            f"{name}: not an offset name (expected POINT_dx_mm, POINT_dy_mm or POINT_dz_mm, POINT a "
            f"hardpoint: {examples})"
        )
    return match.group(1), "xyz".index(match.group(2))


def offset_index(name: str) -> int:
    """Position of an offset in the flat coordinate vector of its suspension type."""
    h, c = parse_offset_name(name)
    return 3 * corners.get(type_of_point(h)).points.index(h) + c


def offset_column(name: str) -> np.ndarray:
    """The coordinate displacement [per unit] of one offset in the flat vector of its type: a 1 at
    its own coordinate and at its point's followers' (``CornerType.moves_with``)."""
    h, _ = parse_offset_name(name)
    return corners.get(type_of_point(h)).offset_matrix()[:, offset_index(name)]


def check_offsets_fit(names, suspension: str, where: str = "offsets") -> None:
    """Every offset must name a point of this suspension type."""
    for name in names:
        h, _ = parse_offset_name(name)
        if h not in corners.get(suspension).points:
            raise ProblemError(
                f"{where}: {name} moves {h}, a point of a {corners.get(type_of_point(h)).label} "
                f"corner; this problem's corner is {corners.get(suspension).label}"
            )


def apply_offsets(hardpoints_mm: dict, offsets: dict) -> dict:
    """Hardpoints moved by the named offsets [mm]."""
    moved = {h: list(p) for h, p in hardpoints_mm.items()}
    for name, value in offsets.items():
        h, c = parse_offset_name(name)
        if h not in moved:
            check_offsets_fit([name], suspension_of(hardpoints_mm))
        value = float(value)
        if not np.isfinite(value):
            raise ProblemError(f"{name}: offset must be finite, got {value}")
        for point in corners.get(type_of_point(h)).moved_points(h):
            if point in moved:
                moved[point][c] += value
    return {h: tuple(p) for h, p in moved.items()}


def flat_m(hardpoints_mm: dict) -> np.ndarray:
    """The flat vector of hardpoint coordinates in metres, in the type's point order (h1x .. h8z)."""
    points = corners.get(suspension_of(hardpoints_mm)).points
    return np.array([hardpoints_mm[h] for h in points], dtype=float).ravel() * 1e-3
