"""The whole car in a steady turn, ``[load_case] type = "vehicle"``: its tables, read and written.

The load case holds the ay grid and the rest of the car that the front corner's own tables do not
give (:mod:`suspopt.loadcases.whole_car`): the front axle's springs and bar (``[front]``), the rear
corner with its tyre, springs and bar (``[rear]``, ``[rear.hardpoints]``, ``[rear.tyre]``) and the
steering system (``[steering]``, at least its ratio: :mod:`suspopt.loadcases.steering`). The whole
car is evaluated by the vehicle graph, not by the axle graph: the axle-side methods of
:class:`~suspopt.loadcases.base.LoadCase` refuse it until that graph is plugged in (it comes next,
issue #20).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, replace
from typing import ClassVar

import numpy as np

from suspopt import corners, tyres
from suspopt.core.validate import check_keys, finite
from suspopt.corners.compliance import bushings_from_toml, bushings_to_toml
from suspopt.corners.mechanism import check_mechanism
from suspopt.errors import ProblemError
from suspopt.loadcases.base import LoadCase
from suspopt.loadcases.steady_turn import GRIP_SHARE
from suspopt.loadcases.whole_car import AxleSetup, Car, RearAxle, Steering

SPRING_KEYS = frozenset(
    {"spring_rate_N_per_mm", "spring_free_length_mm", "spring_preload", "anti_roll_bar_Nm_per_deg"}
)
REAR_KEYS = SPRING_KEYS | {
    "type", "hardpoints", "tyre", "loaded_radius_mm", "steered", "static_camber_deg", "static_toe_deg",
    "bushings",
}  # fmt: skip


def _num(v) -> str:
    return repr(float(v))


def _table(value, where: str, allowed) -> dict:
    if not isinstance(value, dict):
        raise ProblemError(f"{where}: expected a table [{where}]")
    check_keys(value, set(allowed), where)
    return value


def axle_setup_from_toml(table: dict, where: str) -> AxleSetup:
    """The springs and bar of ``[front]`` or ``[rear]`` (``where``); the table's other keys are the
    caller's."""
    if "spring_rate_N_per_mm" not in table:
        raise ProblemError(f"{where}.spring_rate_N_per_mm: missing (the coil spring's rate, N/mm)")
    preload = table.get("spring_preload", "design")
    if preload != "design":
        raise ProblemError(
            f'{where}.spring_preload: only "design" (the preload that makes the design pose the static '
            f"equilibrium), got {preload!r}; give spring_free_length_mm for another preload"
        )
    if "spring_free_length_mm" in table and "spring_preload" in table:
        raise ProblemError(
            f"{where}.spring_free_length_mm: give it or {where}.spring_preload = \"design\", not both"
        )
    keys = ("spring_rate_N_per_mm", "spring_free_length_mm", "anti_roll_bar_Nm_per_deg")
    try:
        return AxleSetup(**{k: finite(k, table[k]) for k in keys if k in table})
    except ProblemError as exc:  # AxleSetup names its keys without the axle
        raise ProblemError(f"{where}.{exc}") from None


def axle_setup_to_toml(setup: AxleSetup) -> list[str]:
    preload = (
        'spring_preload = "design"'
        if setup.spring_free_length_mm is None
        else f"spring_free_length_mm = {_num(setup.spring_free_length_mm)}"
    )
    return [
        f"spring_rate_N_per_mm = {_num(setup.spring_rate_N_per_mm)}",
        preload,
        f"anti_roll_bar_Nm_per_deg = {_num(setup.anti_roll_bar_Nm_per_deg)}",
    ]


def rear_points_mm(table, suspension: str, iso8855: bool = False) -> tuple:
    """``[rear.hardpoints]`` as ``((name, (x, y, z)), ...)`` in suspopt's frame, every point of the
    corner type checked as the front's are (complete, finite, left, a mechanism)."""
    spec = corners.get(suspension, "rear.type")
    table = _table(table, "rear.hardpoints", spec.points)
    points = {}
    for h in spec.points:
        if h not in table:
            raise ProblemError(
                f"rear.hardpoints.{h}: missing (a {spec.label} corner needs {', '.join(spec.points)})"
            )
        xyz = table[h]
        if not isinstance(xyz, list) or len(xyz) != 3:
            raise ProblemError(f"rear.hardpoints.{h}: expected [x, y, z] in mm, got {xyz!r}")
        where = f"rear.hardpoints.{h}"
        x, y, z = (finite(f"{where}[{c}]", xyz[i], low=-1e4, high=1e4) for i, c in enumerate("xyz"))
        points[h] = (-x, -y, z) if iso8855 else (x, y, z)
    centre = points[spec.wheel_centre]
    if centre[1] >= 0:
        raise ProblemError(
            f"rear.hardpoints.{spec.wheel_centre}: the wheel centre must be on the left (y < 0 in "
            f"x-rear/y-right axes, y > 0 in ISO 8855); got y = {centre[1]:g} mm"
        )
    check_mechanism(points, "rear.hardpoints")
    return tuple(points.items())


def rear_axle_from_toml(table, source: str = "<memory>", iso8855: bool = False) -> RearAxle:
    """The rear corner of ``[rear]``: its type, points, tyre, loaded radius, springs, bar and
    bushings (``[rear.bushings.JOINT]``, as the front's ``[bushings.JOINT]``)."""
    table = _table(table, "rear", REAR_KEYS)
    for key, what in (
        ("type", 'the corner type, e.g. "double_wishbone"'),
        ("hardpoints", "the table [rear.hardpoints]"),
        ("tyre", "the table [rear.tyre], read as [tyre] is"),
        ("loaded_radius_mm", "the rear wheels' loaded radius"),
    ):
        if key not in table:
            raise ProblemError(f"rear.{key}: missing ({what})")
    steered = table.get("steered", False)
    if not isinstance(steered, bool):
        raise ProblemError(f"rear.steered: expected false, got {steered!r}")
    if steered:
        raise ProblemError(
            "rear.steered: a steered rear axle is not modelled; the rear's inner track-rod point is "
            "fixed to the body (a toe link): set steered = false"
        )
    suspension = table["type"]
    spec = corners.get(suspension, "rear.type")
    points = rear_points_mm(table["hardpoints"], suspension, iso8855)
    angles = {k: table[k] for k in ("static_camber_deg", "static_toe_deg") if k in table}
    if angles and not spec.static_angles:
        raise ProblemError(
            f"rear: a {spec.label}'s static camber and toe come from its hardpoints (its spin axis); "
            "leave rear.static_camber_deg and rear.static_toe_deg out"
        )
    given = table["tyre"]
    tyre_table = _table(given, "rear.tyre", tyres.table_keys(given) if isinstance(given, dict) else ())
    try:
        tyre = tyres.from_toml(tyre_table, source)
    except ProblemError as exc:  # the tyre names its keys tyre.KEY
        text = str(exc)
        raise ProblemError(f"rear.{text}" if text.startswith("tyre") else f"rear.tyre: {text}") from None
    return RearAxle(
        suspension=suspension,
        hardpoints_mm=points,
        tyre=tyre,
        loaded_radius_mm=finite("rear.loaded_radius_mm", table["loaded_radius_mm"]),
        setup=axle_setup_from_toml(table, "rear"),
        **{k: finite(f"rear.{k}", v, low=-10, high=10) for k, v in angles.items()},
        bushings=bushings_from_toml(table.get("bushings", {}), iso8855, "rear.bushings"),
    )


def rear_axle_to_toml(rear: RearAxle) -> list[str]:
    lines = [
        "[rear]",
        f"type = {json.dumps(rear.suspension)}",  # JSON strings are TOML basic strings
        "steered = false",
        f"loaded_radius_mm = {_num(rear.loaded_radius_mm)}",
        *axle_setup_to_toml(rear.setup),
    ]
    if corners.get(rear.suspension).static_angles:
        lines += [
            f"static_camber_deg = {_num(rear.static_camber_deg)}",
            f"static_toe_deg = {_num(rear.static_toe_deg)}",
        ]
    lines += ["", "[rear.hardpoints]"]
    lines += [f"{h} = [{', '.join(_num(c) for c in p)}]" for h, p in rear.hardpoints_mm]
    # the tyre writes its [tyre...] tables; under the rear they are [rear.tyre...]
    lines += [f"[rear.{line[1:]}" if line.startswith("[tyre") else line for line in rear.tyre.to_toml()]
    return lines + bushings_to_toml(rear.bushings, "rear.bushings")


@dataclass(frozen=True)
class VehicleTurn(LoadCase):
    """The whole car in a steady left turn at ``car.speed_kph``: ay from 0 to ``ay_max_mps2``.

    ``ay_max_mps2 = "grip"`` keeps ``ay_max_mps2`` None and ``at_grip_limit`` True: the whole
    car's grip limit is found by the vehicle graph, and :meth:`at_grip` then fixes the grid.
    The axle-side methods (:meth:`start_table`, :meth:`slip_solver`, :meth:`point_expression`)
    raise: the whole car is evaluated by the vehicle graph, not by the axle graph.
    """

    kind: ClassVar[str] = "vehicle"
    vehicle_type: ClassVar[type] = Car
    KEYS: ClassVar[frozenset] = frozenset({"ay_max_mps2", "ay_points"})
    TABLES: ClassVar[tuple] = ("front", "rear", "steering")  # read beside [load_case]

    ay_max_mps2: float | None
    ay_points: int
    front: AxleSetup
    rear: RearAxle
    steering: Steering
    at_grip_limit: bool = False

    def __post_init__(self):
        if not (self.at_grip_limit and self.ay_max_mps2 is None):
            finite("load_case.ay_max_mps2", self.ay_max_mps2, low=0, low_open=True, high=30)
        if isinstance(self.ay_points, bool) or not isinstance(self.ay_points, int):
            raise ProblemError(f"load_case.ay_points: expected an integer, got {self.ay_points!r}")
        if not 3 <= self.ay_points <= 1000:
            raise ProblemError(f"load_case.ay_points: must be in 3..1000, got {self.ay_points}")

    @classmethod
    def from_toml(cls, table: dict, tables: dict | None = None, source: str = "<memory>",
                  iso8855: bool = False) -> VehicleTurn:  # fmt: skip
        """The load case of ``[load_case]`` and of ``tables`` (``[front]``, ``[rear]``,
        ``[steering]`` by name; rear points in ISO 8855 when ``iso8855``)."""
        tables = tables or {}
        for name in cls.TABLES:
            if name not in tables:
                raise ProblemError(f"{name}: missing (a whole-car problem needs [front], [rear], [steering])")
        front = axle_setup_from_toml(_table(tables["front"], "front", SPRING_KEYS), "front")
        rear = rear_axle_from_toml(tables["rear"], source, iso8855)
        steering = Steering.from_toml(tables["steering"])
        if steering.speed_kph is not None:
            raise ProblemError("steering.speed_kph: a whole car reads its boost at vehicle.speed_kph; "
                               "leave steering.speed_kph out")  # fmt: skip
        ay_max, grip = table["ay_max_mps2"], False
        if ay_max == "grip":
            ay_max, grip = None, True
        elif isinstance(ay_max, str):
            raise ProblemError(
                f"load_case.ay_max_mps2: expected a number of m/s² or \"grip\" (just below this car's "
                f"grip limit), got {ay_max!r}"
            )
        else:
            ay_max = finite("load_case.ay_max_mps2", ay_max)
        return cls(ay_max, table["ay_points"], front, rear, steering, at_grip_limit=grip)

    def check_front(self, car: Car, suspension: str, points_mm: dict) -> None:
        """The front corner against the rear: the rear wheel centre behind the front one, their
        x-distance the wheelbase within 1 mm."""
        front_name = corners.get(suspension).wheel_centre
        rear_name = corners.get(self.rear.suspension).wheel_centre
        xf, xr = points_mm[front_name][0], self.rear.points_mm[rear_name][0]
        if not xr > xf:
            raise ProblemError(
                f"rear.hardpoints.{rear_name}: the rear wheel centre must be behind the front one (x "
                f"rearward): x = {xr:g} mm, front hardpoints.{front_name} x = {xf:g} mm"
            )
        if abs((xr - xf) - car.wheelbase_mm) > 1.0:
            raise ProblemError(
                f"vehicle.wheelbase_mm: {car.wheelbase_mm:g} mm, but the wheel centres are "
                f"{xr - xf:g} mm apart in x (hardpoints.{front_name} x = {xf:g}, rear.hardpoints."
                f"{rear_name} x = {xr:g}); they must agree within 1 mm"
            )

    def at_grip(self, limit_mps2: float) -> VehicleTurn:
        """The load case with ``"grip"`` resolved against the car's grip limit (else itself)."""
        if not self.at_grip_limit:
            return self
        return replace(self, ay_max_mps2=GRIP_SHARE * limit_mps2)

    def to_toml(self) -> list[str]:
        if self.at_grip_limit:
            value = "" if self.ay_max_mps2 is None else f"  # {float(self.ay_max_mps2)!r} m/s² for this car"
            ay = f'ay_max_mps2 = "grip"{value}'
        else:
            ay = f"ay_max_mps2 = {_num(self.ay_max_mps2)}"
        return [
            "[load_case]", 'type = "vehicle"', ay, f"ay_points = {self.ay_points}",
            "", "[front]", *axle_setup_to_toml(self.front),
            "", *rear_axle_to_toml(self.rear),
            "", *self.steering.to_toml(),
        ]  # fmt: skip

    def grid_mps2(self) -> np.ndarray:
        if self.ay_max_mps2 is None:
            raise ProblemError(
                'load_case.ay_max_mps2 = "grip": the whole car\'s grip limit is found by the vehicle '
                "graph; the grid is known once it is resolved (VehicleTurn.at_grip)"
            )
        return np.linspace(0.0, self.ay_max_mps2, self.ay_points)

    def _axle_only(self, what: str):
        raise ProblemError(
            f'load_case.type = "vehicle": {what} belongs to the front axle\'s load case. A whole-car '
            "problem is evaluated, swept, analysed, designed inversely, toleranced and traded on a "
            "Pareto front by its own graph (suspopt.model.vehicle), and its corners swept by `suspopt "
            'kinematics`'
        )

    def start_table(self, vehicle, tyre, source: str = "<memory>"):
        self._axle_only("the slip-angle start table")

    def slip_solver(self, axle):
        self._axle_only("the common slip-angle solver")

    def point_expression(self, axle, hp, ay, alpha0) -> dict:
        self._axle_only("the axle's point expression")
