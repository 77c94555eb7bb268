"""The poses a 3-D view shows: every point of every corner through a bump, a rack and a roll sweep.

The poses are solved as the kinematic sweeps solve them (:mod:`suspopt.model.kinematic_sweeps`: the
same rootfinders, the same continuation outward from design), so the view shows the positions the
tables report, not an interpolation:

- **bump**: both front wheels (and, for a whole car, both rear wheels) rise by the same contact-point
  travel;
- **rack**: the rack moves by s (toward +y), both front contact points at their static height; the
  rear corners stay at design (they are not steered);
- **roll**: the body rolls by phi on flat ground, each axle about its own static kinematic roll
  centre; the body stays fixed in the picture and the ground tilts (positive phi raises the body's
  right side: seen from the body, the ground falls away on the right).

Frame: suspopt's body frame (x rearward, y right, z up), millimetres. The right corners are the left
ones mirrored (y -> -y), with rack -s and roll -phi as in the sweeps. The tables returned carry
numbers only, for :mod:`suspopt.figures.view3d`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np
import pandas as pd

from suspopt import corners
from suspopt.core import maths as m
from suspopt.corners.base import ground_normal, state_pose
from suspopt.corners.hardpoints import flat_m
from suspopt.model.axle import AxleGraph
from suspopt.model.kinematic_sweeps import (
    MAX_SUBSTEP,
    bump_ok,
    continuation,
    corner_graph,
    line_meet,
    mirror,
    roll_ok,
    solvers_for,
    static_roll_centre_z,
    symmetric_grid,
)  # fmt: skip

DEFAULT_BUMP_MM, DEFAULT_BUMP_STEP_MM = 80.0, 10.0
DEFAULT_RACK_MM, DEFAULT_RACK_STEP_MM = 40.0, 5.0
DEFAULT_ROLL_DEG, DEFAULT_ROLL_STEP_DEG = 3.0, 0.5

# the links drawn, as chains of points (a chain of k points is k - 1 links): (name, points)
LINKS = {
    "mcpherson": (
        ("lower wishbone", ("h1", "h3", "h2")), ("strut", ("h5", "h4")), ("track rod", ("h7", "h6")),
        ("knuckle", ("h8", "h3", "h6", "h5", "h8", "h6")), ("knuckle", ("h3", "h5")),
    ),
    "double_wishbone": (
        ("lower wishbone", ("lower_front_pivot", "lower_ball_joint", "lower_rear_pivot")),
        ("upper wishbone", ("upper_front_pivot", "upper_ball_joint", "upper_rear_pivot")),
        ("track rod", ("inner_track_rod", "outer_track_rod")),
        ("damper", ("damper_lower", "damper_upper")),
        ("upright", ("lower_ball_joint", "upper_ball_joint", "outer_track_rod", "lower_ball_joint",
                     "spindle", "upper_ball_joint")),
        ("spindle", ("spindle", "wheel_centre")),
    ),
}  # fmt: skip
CORNERS = ("front left", "front right", "rear left", "rear right")
POINT_COLUMNS = ("frame", "corner", "point", "x_mm", "y_mm", "z_mm")
WHEEL_COLUMNS = (
    "frame", "corner", "centre_x_mm", "centre_y_mm", "centre_z_mm", "axis_x", "axis_y", "axis_z",
    "contact_x_mm", "contact_y_mm", "contact_z_mm", "ground_x_mm", "ground_y_mm", "ground_z_mm",
    "axis_top_x_mm", "axis_top_y_mm", "axis_top_z_mm", "radius_mm",
)  # fmt: skip
FRAME_COLUMNS = (
    "frame", "sweep", "value", "label", "normal_y", "normal_z", "roll_centre_x_mm", "roll_centre_y_mm",
    "roll_centre_z_mm",
)  # fmt: skip


@dataclass
class Poses:
    """The poses of a view, as tables of numbers (suspopt frame, mm).

    - ``frames``: one row per pose (FRAME_COLUMNS): its sweep (``bump``, ``rack``, ``roll``), the
      swept value (mm, mm, deg), a label, the ground normal (0, normal_y, normal_z) and the front
      axle's roll centre (where the two wheels' front-view lines meet);
    - ``points``: every hardpoint of every corner per frame (POINT_COLUMNS);
    - ``wheels``: per frame and corner the wheel centre, outboard spin axis, contact point, the
      steering axis' ground point (the axis extended to the ground) and its upper point, and the
      wheel radius (the loaded radius: the disc drawn is the loaded wheel's);
    - ``links``: ``{corner: ((name, (point, point, ...)), ...)}``, chains of points; ``failed``: the
      poses that did not close, as ``"bump 80 mm"`` texts (left out of the tables).
    """

    frames: pd.DataFrame
    points: pd.DataFrame
    wheels: pd.DataFrame
    links: dict
    failed: list


class _Corner:
    """One axle's corner: its graph, sweep solvers, numeric hardpoints and design state."""

    def __init__(self, graph, hp, suspension: str, radius_mm: float):
        self.graph, self.suspension, self.radius_mm = graph, suspension, radius_mm
        self.hp = hp  # the graph's design vector (Problem.design_vector)
        self.sv = solvers_for(graph)
        self.y0 = m.to_numpy(self.sv.design_guess(self.hp)).ravel()
        self.rc_z = static_roll_centre_z(self.sv, self.hp, self.y0)
        self._points = None

    def points_of(self, y, rack_m: float) -> dict:
        """Every hardpoint at state y [mm], the inner track rod moved by the rack."""
        c = self.graph.corner
        if self._points is None:
            ys, s = m.sym("y_view", len(self.y0)), m.sym("s_view")
            x = state_pose(ys)
            moved = c.knuckle_points(x)
            values = {}
            for name in corners.get(self.suspension).points:
                if name in moved:
                    values[name] = moved[name]
                elif name == c.INNER_TRACK_ROD:
                    values[name] = c.inner_track_rod(s)
                elif name == "damper_lower":
                    values[name] = c.damper_lower(x)
                else:
                    values[name] = c.points[name]
            names = list(values)
            f = m.Function("view_points", [self.graph.hp, ys, s], [values[k] for k in names])
            self._points = (f, names)
        f, names = self._points
        out = f(self.hp, y, rack_m)
        return {k: 1e3 * m.to_numpy(v).ravel() for k, v in zip(names, out, strict=True)}


def _rear_graph(rear) -> AxleGraph:
    """An AxleGraph of a whole car's rear corner: the graph reads only its corner data here."""
    shape = SimpleNamespace(
        vehicle=SimpleNamespace(loaded_radius_mm=rear.loaded_radius_mm), tyre=rear.tyre, load_case=None,
        suspension=rear.suspension, static_camber_deg=rear.static_camber_deg,
        static_toe_deg=rear.static_toe_deg,
    )  # fmt: skip
    return AxleGraph(shape)


def _axis_ground(lower, upper, contact, normal):
    """Where the steering axis lower-upper meets the ground (normal n through the contact point)."""
    d = upper - lower
    return lower + d * (normal @ (contact - lower)) / (normal @ d)


def compute_poses(problem, offsets=None, bump_mm=None, rack_mm=None, roll_deg=None) -> Poses:
    """The poses of the problem's axle (both axles of a whole car) through the three sweeps.

    ``bump_mm``, ``rack_mm`` and ``roll_deg`` are the swept values (default: +-80 mm in 10 mm steps,
    +-40 mm in 5 mm, +-3 deg in 0.5 deg; design included); a pose that does not close is left out
    and named in ``failed``.
    """
    axles = {"front": _Corner(corner_graph(problem), problem.design_vector(offsets), problem.suspension,
                              problem.vehicle.loaded_radius_mm)}  # fmt: skip
    rear = getattr(problem.load_case, "rear", None)
    if rear is not None:
        axles["rear"] = _Corner(_rear_graph(rear), flat_m(rear.points_mm), rear.suspension,
                                rear.loaded_radius_mm)  # fmt: skip
    sweeps = {
        "bump": symmetric_grid(DEFAULT_BUMP_MM, DEFAULT_BUMP_STEP_MM) if bump_mm is None else bump_mm,
        "rack": symmetric_grid(DEFAULT_RACK_MM, DEFAULT_RACK_STEP_MM) if rack_mm is None else rack_mm,
        "roll": symmetric_grid(DEFAULT_ROLL_DEG, DEFAULT_ROLL_STEP_DEG) if roll_deg is None else roll_deg,
    }
    solved = {axle: _solve(corner, sweeps, steered=axle == "front") for axle, corner in axles.items()}
    frames, points, wheels, failed = [], [], [], []
    for sweep, values in sweeps.items():
        for value in np.asarray(values, dtype=float):
            states = {axle: solved[axle][sweep].get(float(value)) for axle in axles}
            unit = "deg" if sweep == "roll" else "mm"
            label = f"{sweep} {value:g} {unit}"
            if any(s is None for s in states.values()):
                failed.append(label)
                continue
            frame = len(frames)
            phi = math.radians(value) if sweep == "roll" else 0.0
            normal = m.to_numpy(ground_normal(-phi)).ravel()  # the left wheel's ground (the sweeps' sign)
            rc = None
            for axle, corner in axles.items():
                (y_left, s_left, phi_left), (y_right, s_right, phi_right) = states[axle]
                left = corner.sv.values(corner.hp, y_left, s_left, phi_left)
                right = corner.sv.values(corner.hp, y_right, s_right, phi_right)
                for side, y, s, v, sign in (("left", y_left, s_left, left, 1.0),
                                            ("right", y_right, s_right, right, -1.0)):  # fmt: skip
                    name = f"{axle} {side}"
                    flip = np.array([1.0, sign, 1.0])
                    for point, xyz in corner.points_of(y, s).items():
                        points.append((frame, name, point, *(xyz * flip)))
                    n = normal if side == "left" else mirror(normal)  # in the corner's own (left) frame
                    ground = _axis_ground(v["axis_lower"], v["axis_upper"], v["contact"], n)
                    wheels.append((
                        frame, name, *(1e3 * v["wheel_centre"] * flip), *(v["spin_axis"] * flip),
                        *(1e3 * v["contact"] * flip), *(1e3 * ground * flip), *(1e3 * v["axis_upper"] * flip),
                        corner.radius_mm,
                    ))  # fmt: skip
                if axle == "front":
                    yz = line_meet(left["contact"], left["material_velocity"], mirror(right["contact"]),
                                    mirror(right["material_velocity"]))  # fmt: skip
                    x = 0.5 * (left["contact"][0] + right["contact"][0])
                    rc = 1e3 * np.array([x, yz[0], yz[1]])
            frames.append((frame, sweep, float(value), label, normal[1], normal[2], *rc))
    return Poses(
        frames=pd.DataFrame(frames, columns=list(FRAME_COLUMNS)),
        points=pd.DataFrame(points, columns=list(POINT_COLUMNS)),
        wheels=pd.DataFrame(wheels, columns=list(WHEEL_COLUMNS)),
        links={f"{axle} {side}": LINKS[corner.suspension] for axle, corner in axles.items()
               for side in ("left", "right")},  # fmt: skip
        failed=failed,
    )


def _solve(corner: _Corner, sweeps: dict, steered: bool) -> dict:
    """{sweep: {value: ((y, rack, phi) of the left corner, of the mirrored right one)}}."""
    sv, hp, y0 = corner.sv, corner.hp, corner.y0
    design = ((y0, 0.0, 0.0), (y0, 0.0, 0.0))
    out = {}
    bump = np.asarray(sweeps["bump"], dtype=float)
    found = continuation(lambda y, z: sv.bump(y, m.vertcat(z, 0.0), hp), bump_ok(sv, hp, 0.0),
                          bump * 1e-3, y0, MAX_SUBSTEP["bump"])  # fmt: skip
    out["bump"] = {float(t): None if found[t * 1e-3] is None else
                   ((found[t * 1e-3], 0.0, 0.0), (found[t * 1e-3], 0.0, 0.0)) for t in bump}  # fmt: skip
    rack = np.asarray(sweeps["rack"], dtype=float)
    if steered:
        targets = np.concatenate([rack, -rack]) * 1e-3

        def rack_ok(y, s):
            return bump_ok(sv, hp, s)(y, 0.0)

        found = continuation(lambda y, s: sv.bump(y, m.vertcat(0.0, s), hp), rack_ok, targets, y0,
                              MAX_SUBSTEP["rack"])  # fmt: skip
        out["rack"] = {}
        for s in rack:
            left, right = found[s * 1e-3], found[-s * 1e-3]
            out["rack"][float(s)] = None if left is None or right is None else (
                (left, s * 1e-3, 0.0), (right, -s * 1e-3, 0.0))  # fmt: skip
    else:
        out["rack"] = {float(s): design for s in rack}
    roll = np.asarray(sweeps["roll"], dtype=float)
    targets = np.concatenate([-roll, roll]) * (math.pi / 180.0)

    found = continuation(lambda y, phi: sv.roll(y, m.vertcat(phi, corner.rc_z), hp),
                          roll_ok(sv, hp, corner.rc_z), targets, y0, MAX_SUBSTEP["roll"])  # fmt: skip
    out["roll"] = {}
    for r in roll:
        phi = math.radians(r)
        left, right = found[-phi], found[phi]
        both = left is not None and right is not None
        out["roll"][float(r)] = ((left, 0.0, -phi), (right, 0.0, phi)) if both else None
    return out
