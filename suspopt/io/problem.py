"""Problem files: vehicle, hardpoints, tyre, load case and performance windows.

A problem is a TOML file (see ``problems/thesis_mcpherson.toml``; a whole car, ``[load_case]
type = "vehicle"``, adds ``[front]``, ``[rear]`` and ``[steering]``: ``problems/thesis_vehicle.toml``;
the front axle may give ``[steering]`` too, docs/model.md §11). It is read into frozen dataclasses
that validate themselves; every mistake is one :class:`~suspopt.errors.ProblemError` whose message
names the file and the dotted key. Hardpoints
are stored in suspopt's frame (x rearward, y right, z up, mm, left corner); a file in ISO 8855
(x forward, y left, z up) is converted on load.
"""

from __future__ import annotations

import json
import tomllib
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path

import numpy as np

from suspopt import corners, loadcases, tyres
from suspopt.core.validate import check_keys, finite, pair
from suspopt.corners.compliance import bushings_from_toml, bushings_to_toml, check_bushings, rate_names
from suspopt.corners.hardpoints import apply_offsets, flat_m, offset_column, offsets_of, parse_rate_name
from suspopt.corners.mechanism import check_mechanism
from suspopt.errors import ProblemError
from suspopt.io.files import read_toml_file
from suspopt.loadcases.base import LoadCase
from suspopt.loadcases.steady_turn import Vehicle, grip_limit_mps2
from suspopt.loadcases.steering import Steering
from suspopt.tyres.base import TyreModel
from suspopt.tyres.pacejka87 import MagicFormula

__all__ = [
    "DEFAULT_PROBLEM", "FRAMES", "LoadCase", "MagicFormula", "PerformanceWindows", "Problem", "Vehicle",
    "load_problem", "problem_from_dict", "problem_to_toml",
]  # fmt: skip

FRAMES = ("x_rear_y_right_z_up", "iso8855")
DEFAULT_PROBLEM = "thesis_mcpherson.toml"


@dataclass(frozen=True)
class PerformanceWindows:
    """Lateral-acceleration windows of the on-centre rate and the drop rate [m/s²].

    A file may give either window as a fraction of the car's grip limit instead
    (``on_centre_window_of_grip``, ``drop_window_of_grip``), so that windows stay comparable
    between cars; ``of_grip`` keeps those fractions (for writing the file back), the windows
    themselves are always in m/s².
    """

    on_centre_window_mps2: tuple[float, float]
    drop_window_mps2: tuple[float, float]
    of_grip: tuple = ()  # ((key, (low, high)), ...) of the windows given as fractions

    def __post_init__(self):
        for key in ("on_centre_window_mps2", "drop_window_mps2"):
            lo, hi = getattr(self, key)
            if not hi > lo >= 0:
                raise ProblemError(
                    f"performance.{key}: expected [low, high] with 0 <= low < high, got [{lo}, {hi}]"
                )


@dataclass(frozen=True)
class Problem:
    """Everything the model needs for one corner and its axle, or for the whole car.

    ``vehicle`` is the load case's ``vehicle_type``: the front axle's :class:`Vehicle` for
    ``"axle"``, the whole car's :class:`~suspopt.loadcases.whole_car.Car` for ``"vehicle"`` (whose
    load case holds the rear corner, the springs and bars, and the steering ratio).
    ``hardpoints_mm`` maps the points of the suspension type (``h1`` .. ``h8`` for McPherson,
    ``lower_front_pivot`` .. ``damper_upper`` for a double wishbone) to (x, y, z) in suspopt's
    frame (x rearward, y right, z up) for the left corner.
    """

    name: str
    hardpoints_mm: dict
    vehicle: Vehicle  # or a Car: the load case's vehicle_type
    tyre: TyreModel  # a member of the tyre registry (suspopt.tyres)
    load_case: LoadCase  # a member of the load-case registry (suspopt.loadcases)
    performance: PerformanceWindows
    static_camber_deg: float = 0.0
    static_toe_deg: float = 0.0
    suspension: str = corners.DEFAULT  # a name in the corner registry (suspopt.corners)
    description: str = ""
    source: str = "<memory>"
    # [steering] of a front-axle problem (optional); a whole car's is its load case's. Not in the
    # model key: the axle's graph does not see it, the steering chain is applied to its outputs
    steering: Steering | None = None
    # [bushings.JOINT] (optional, docs/model.md §12): the compliant corner of `suspopt kc`. In the
    # model key only when given, so a problem without them keys as before
    bushings: tuple = ()

    def __post_init__(self):
        spec = corners.get(self.suspension)
        points, kind = spec.points, spec.label
        missing = [h for h in points if h not in self.hardpoints_mm]
        if missing:
            raise ProblemError(
                f"hardpoints.{missing[0]}: missing (a {kind} corner needs {', '.join(points)})"
            )
        for h, p in self.hardpoints_mm.items():
            if h not in points:
                raise ProblemError(
                    f"hardpoints.{h}: unknown hardpoint (a {kind} corner has {', '.join(points)})"
                )
            if len(p) != 3:
                raise ProblemError(f"hardpoints.{h}: expected [x, y, z], got {list(p)!r}")
            for c, v in zip("xyz", p, strict=True):
                finite(f"hardpoints.{h}[{c}]", v, low=-1e4, high=1e4)
        centre = spec.wheel_centre
        if self.hardpoints_mm[centre][1] >= 0:
            raise ProblemError(
                f"hardpoints.{centre}: the wheel centre must be on the left (y < 0 in x-rear/y-right "
                f"axes, y > 0 in ISO 8855); got y = {self.hardpoints_mm[centre][1]:g} mm"
            )
        if not spec.static_angles and (self.static_camber_deg or self.static_toe_deg):
            raise ProblemError(
                f"wheel: a {kind}'s static camber and toe come from its hardpoints (its spin axis); "
                "leave static_camber_deg and static_toe_deg out"
            )
        check_mechanism(self.hardpoints_mm)
        check_bushings(self.bushings, self.suspension, kind)
        if not isinstance(self.vehicle, self.load_case.vehicle_type):
            need, got = self.load_case.vehicle_type.__name__, type(self.vehicle).__name__
            raise ProblemError(f"vehicle: a {self.load_case.kind!r} load case needs a {need}, got a {got}")
        check_front = getattr(self.load_case, "check_front", None)  # the whole car: its rear axle
        if check_front is not None:
            check_front(self.vehicle, self.suspension, self.hardpoints_mm)
        if not isinstance(self.tyre, TyreModel):
            raise ProblemError("tyre: give [tyre.lateral] and [tyre.aligning] (Pacejka '87) or a file")
        finite("wheel.static_camber_deg", self.static_camber_deg, low=-10, high=10)
        finite("wheel.static_toe_deg", self.static_toe_deg, low=-10, high=10)
        wc, ws = self.performance.on_centre_window_mps2, self.performance.drop_window_mps2
        for key, (_, hi) in (("on_centre_window_mps2", wc), ("drop_window_mps2", ws)):
            # ay_max_mps2 None: "grip" of a whole car, resolved (and the windows checked) by its graph
            if self.load_case.ay_max_mps2 is not None and hi > self.load_case.ay_max_mps2 + 1e-12:
                raise ProblemError(
                    f"performance.{key}: upper end {hi:g} m/s² is beyond load_case.ay_max_mps2 "
                    f"= {self.load_case.ay_max_mps2:g}"
                )

    @property
    def ay_grid_mps2(self):
        """The lateral-acceleration grid [m/s²]."""
        return self.load_case.grid_mps2()

    def model_key(self) -> tuple:
        """Everything but the hardpoints that the model's graph depends on.

        The hardpoints are an input of the graph, so problems with equal keys share one graph
        (the engine cache); a sweep's fingerprint is this key and the hardpoints.
        """
        return (
            self.suspension, self.vehicle, self.tyre, self.load_case, self.performance,
            self.static_camber_deg, self.static_toe_deg, *((self.bushings,) if self.bushings else ()),
        )  # fmt: skip

    # the tyre's fields under the names of earlier versions, read-only
    @property
    def lateral(self):
        """The Pacejka '87 lateral table, or None for another tyre model."""
        return getattr(self.tyre, "lateral", None)

    @property
    def aligning(self):
        """The Pacejka '87 aligning table, or None for another tyre model."""
        return getattr(self.tyre, "aligning", None)

    @property
    def tyre_file(self):
        """The MF 6.1 property file (:class:`~suspopt.tyres.tir.TyreFile`), or None."""
        return getattr(self.tyre, "file", None)

    @property
    def inflation_pressure_pa(self):
        return getattr(self.tyre, "inflation_pressure_pa", None)

    @property
    def tyre_inclination(self) -> str:
        return getattr(self.tyre, "inclination", "kinematics")

    def with_offsets(self, offsets: dict | None) -> Problem:
        """The same problem with hardpoints moved by ``{"h3_dz_mm": 10, ...}`` and bushing rates
        changed by ``{"h1_radial_pct": 20, ...}`` (:meth:`rate_names`; the bushings scaled)."""
        if not offsets:
            return self
        moves, rates = self.split_offsets(offsets)
        out = replace(self, hardpoints_mm=apply_offsets(self.hardpoints_mm, moves)) if moves else self
        if rates:
            factors = dict(zip(self.rate_names(), self._factors(rates), strict=True))
            scaled = tuple(b.scaled(factors[f"{b.joint}_radial_pct"], factors[f"{b.joint}_axial_pct"])
                           for b in self.bushings)  # fmt: skip
            out = replace(out, bushings=scaled)
        return out

    # -- the design vector: hardpoint coordinates, then the bushing rates' factors -------------

    def rate_names(self) -> tuple:
        """The bushing rates a study may vary, ``JOINT_radial_pct`` and ``JOINT_axial_pct`` per
        bushing (a change in % of the file's rate), in the order of their factors in
        :meth:`design_vector`: the front corner's (of a whole car too; its rear's are no variables,
        as its rear hardpoints are not); none without bushings."""
        return rate_names(self.bushings) if self.bushings else ()

    def variable_names(self) -> tuple:
        """Every variable of the design vector: the offset of each coordinate, then the rates."""
        return offsets_of(self.suspension) + self.rate_names()

    def check_rate_name(self, name: str, where: str) -> None:
        """A rate name (:func:`~suspopt.corners.hardpoints.parse_rate_name`) this problem has, else
        a :class:`ProblemError` that starts with ``where`` and the name (``"design_space."``,
        ``"--offset "``) and lists the ones it has."""
        if name in self.rate_names():
            return
        joint = parse_rate_name(name)[0]
        rear = getattr(getattr(self.load_case, "rear", None), "bushings", ())
        if any(b.joint == joint for b in rear):
            raise ProblemError(
                f"{where}{name}: a rear bushing's rate of {self.source}; a whole car's rear rates are no "
                f"variables, as its rear hardpoints are not (its front rates: "
                f"{', '.join(self.rate_names()) or 'none'})"
            )
        if not self.bushings:
            raise ProblemError(
                f"{where}{name}: {self.source} has no bushings ([bushings.JOINT] tables), so no "
                "bushing rate is a variable"
            )
        raise ProblemError(
            f"{where}{name}: {self.source} has no bushing at {joint!r} (its rates: "
            f"{', '.join(self.rate_names())})"
        )

    def split_offsets(self, offsets: dict | None, where: str = "offsets: ") -> tuple[dict, dict]:
        """(hardpoint offsets [mm], bushing rate changes [%]) of a dict of both, the rates checked."""
        moves, rates = {}, {}
        for name, value in (offsets or {}).items():
            if parse_rate_name(name) is None:
                moves[name] = value
                continue
            self.check_rate_name(name, where)
            value = float(value)
            if not np.isfinite(value) or value <= -100:
                raise ProblemError(
                    f"{where}{name}: a rate change must be finite and > -100 % "
                    f"(a rate stays > 0), got {value:g}"
                )
            rates[name] = value
        return moves, rates

    def _factors(self, rates: dict) -> list:
        """The factor of every rate (1 + its change / 100) in :meth:`rate_names` order."""
        return [1.0 + rates.get(name, 0.0) / 100.0 for name in self.rate_names()]

    def design_vector(self, offsets: dict | None = None) -> np.ndarray:
        """The input ``hp`` of this problem's axle graph at the design ``offsets``: the flat
        hardpoint coordinates [m] (:func:`~suspopt.corners.hardpoints.flat_m`), then, with bushings,
        the factor of each rate of :meth:`rate_names` (1: the file's rate)."""
        moves, rates = self.split_offsets(offsets)
        hp = flat_m(self.with_offsets(moves).hardpoints_mm)  # the moved problem checks its points
        if not self.rate_names():
            return hp
        return np.concatenate([hp, self._factors(rates)])

    def design_column(self, name: str) -> np.ndarray:
        """The change of :meth:`design_vector` per unit of a variable: per mm of an offset (its
        point's followers too: :func:`~suspopt.corners.hardpoints.offset_column`), per % of a rate."""
        n = len(flat_m(self.hardpoints_mm))
        column = np.zeros(n + len(self.rate_names()))
        if parse_rate_name(name) is not None:
            self.check_rate_name(name, "variables: ")
            column[n + self.rate_names().index(name)] = 0.01
        else:
            column[:n] = offset_column(name) * 1e-3
        return column

    def per_variable(self, jac) -> np.ndarray:
        """A Jacobian in :meth:`design_vector` (rows, n_hp) as one per mm of every offset and per %
        of every rate, in :meth:`variable_names` order."""
        jac = np.asarray(jac, dtype=float)
        n = len(flat_m(self.hardpoints_mm))
        per_mm = jac[:, :n] @ corners.get(self.suspension).offset_matrix() * 1e-3
        if not self.rate_names():
            return per_mm
        return np.hstack([per_mm, jac[:, n:] * 0.01])


def rear_corner_problem(problem: Problem) -> Problem:
    """The rear corner of a whole-car problem as a front-axle problem of its own, for its kinematics.

    Its hardpoints, type, tyre, loaded radius and static angles are the rear's; its toe link is the
    rack held at zero. The half-car load data (the rear axle's share of the mass, the car's centre
    of gravity height, the rear track at the wheel centres, no imposed roll) only let the problem
    be a valid one: the kinematic sweeps do not read them.
    """
    case, car = problem.load_case, problem.vehicle
    if problem.load_case.kind != "vehicle":
        raise ProblemError(
            f"{problem.source}: the {case.kind!r} load case has one axle; only a whole-car problem "
            '([load_case] type = "vehicle") has a rear corner'
        )
    rear = case.rear
    points = rear.points_mm
    centre = corners.get(rear.suspension).wheel_centre
    vehicle = Vehicle(
        front_axle_mass_kg=car.mass_kg * car.cog_behind_front_axle_mm / car.wheelbase_mm,
        roll_gradient_deg_per_g=0.0, loaded_radius_mm=rear.loaded_radius_mm,
        track_width_m=2e-3 * abs(points[centre][1]), cog_height_m=car.cog_height_mm * 1e-3,
        wheelbase_mm=car.wheelbase_mm,
    )  # fmt: skip
    axle = loadcases.get("axle")
    ay_max = case.ay_max_mps2 if case.ay_max_mps2 is not None else 1.0
    windows = PerformanceWindows(on_centre_window_mps2=(0.0, min(ay_max, 0.5)),
                                 drop_window_mps2=(0.0, min(ay_max, 0.5)))  # fmt: skip
    return Problem(
        name=f"{problem.name} (rear)", hardpoints_mm=points, vehicle=vehicle, tyre=rear.tyre,
        load_case=axle(ay_max_mps2=ay_max, ay_points=case.ay_points), performance=windows,
        static_camber_deg=rear.static_camber_deg, static_toe_deg=rear.static_toe_deg,
        suspension=rear.suspension, description=f"the rear corner of {problem.name}",
        source=f"{problem.source} [rear]",
    )  # fmt: skip


# ----------------------------------------------------------------------------------------------
# Reading TOML

_SCHEMA = {
    "problem": {"name", "description", "frame", "length_unit"},
    "suspension": {"type"},
    "vehicle": set(Vehicle.KEYS),
    "wheel": {"static_camber_deg", "static_toe_deg"},
    "performance": {
        "on_centre_window_mps2", "drop_window_mps2", "on_centre_window_of_grip", "drop_window_of_grip",
    },
}  # fmt: skip
_TABLES = ("problem", "suspension", "vehicle", "hardpoints", "wheel", "tyre", "load_case", "performance",
           "bushings")  # fmt: skip
_CAR_TABLES = ("front", "rear")  # read by a whole-car load case only (its TABLES)
# keys of the axle's [vehicle] that a whole car does not take, and why
_NOT_CAR_KEYS = {
    "roll_gradient_deg_per_g": "the roll gradient of a whole car is a result (of its springs, bars and "
    "roll centres), not an input; leave it out",
    "front_axle_mass_kg": "a whole car gives mass_kg and cog_behind_front_axle_mm; the front axle's "
    "share follows",
    "track_width_m": "a whole car's tracks come from its wheel centres (hardpoints, rear.hardpoints)",
    "track_width_mm": "a whole car's tracks come from its wheel centres (hardpoints, rear.hardpoints)",
    "cog_height_m": "a whole car gives cog_height_mm",
}

WINDOWS = ("on_centre_window_mps2", "drop_window_mps2")


def _windows(perf: dict, grip_limit) -> PerformanceWindows:
    """The two windows in m/s², each given in m/s² or as a fraction of the grip limit."""
    values, of_grip = {}, []
    for key in WINDOWS:
        share = key.replace("_mps2", "_of_grip")
        given = [k for k in (key, share) if k in perf]
        if len(given) != 1:
            what = "missing" if not given else f"give it or performance.{share}, not both"
            raise ProblemError(
                f"performance.{key}: {what} (performance.{share} is the window as a fraction [low, high] "
                "of the car's grip limit)"
            )
        pair_ = pair(f"performance.{given[0]}", perf[given[0]])
        if given[0] == share:
            if not 0 <= pair_[0] < pair_[1] <= 1:
                raise ProblemError(
                    f"performance.{share}: expected fractions 0 <= low < high <= 1, got {list(pair_)}"
                )
            of_grip.append((key, pair_))
            pair_ = (pair_[0] * grip_limit, pair_[1] * grip_limit)
        values[key] = pair_
    return PerformanceWindows(**values, of_grip=tuple(of_grip))


def _table(doc: dict, key: str, allowed=None, required=()) -> dict:
    """The table ``key`` of the document, unknown keys named before missing ones."""
    value = doc.get(key, {})
    if not isinstance(value, dict):
        raise ProblemError(f"{key}: expected a table [{key}]")
    allowed = _SCHEMA.get(key) if allowed is None else allowed
    if allowed is not None:
        check_keys(value, allowed, key)
    for req in sorted(required):
        if req not in value:
            raise ProblemError(f"{key}.{req}: missing")
    return value


def _bushings(doc: dict, iso8855: bool) -> tuple:
    """The optional [bushings.JOINT] tables as :class:`Bushing` s (axes in suspopt's frame)."""
    return bushings_from_toml(doc.get("bushings", {}), iso8855)


def _check_type_of_points(hardpoints, suspension: str, named: bool) -> None:
    """Hardpoints that are another corner type's points: say which type they are and how to name
    it, rather than calling each point an unknown key."""
    if not isinstance(hardpoints, dict) or not hardpoints:
        return
    given = set(hardpoints)
    own = set(corners.get(suspension).points)
    if given & own:
        return
    for name in corners.names():
        if name == suspension:
            continue
        spec = corners.get(name)
        if 2 * len(given & set(spec.points)) >= len(given):  # mostly its points, perhaps a typo
            ours = corners.get(suspension).label
            said = f"names a {ours} corner" if named else f"names no [suspension] type, read as {ours}"
            how = "set" if named else "add"
            raise ProblemError(
                f"hardpoints: these are the points of a {spec.label}, but the file {said}; "
                f'{how} [suspension] type = "{name}"'
            )


def problem_from_dict(doc: dict, source: str = "<memory>") -> Problem:
    """Build a :class:`Problem` from a parsed TOML document; errors name ``source``."""
    try:
        case_table = doc.get("load_case", {})
        kind = loadcases.DEFAULT
        if isinstance(case_table, dict):  # a load_case that is no table is reported below
            kind = case_table.get("type", kind)
        case = loadcases.get(kind)
        extra = getattr(case, "TABLES", ())  # the tables a load case reads beside [load_case]
        for name in _CAR_TABLES:
            if name in doc and name not in extra:
                raise ProblemError(
                    f'{name}: only a whole-car problem ([load_case] type = "vehicle") reads [{name}]; '
                    f'this one is "{kind}", which would ignore it'
                )
        check_keys(doc, {*_TABLES, *extra, "steering"}, "")
        meta = _table(doc, "problem")
        frame = meta.get("frame", FRAMES[0])
        if frame not in FRAMES:
            raise ProblemError(f"problem.frame: {frame!r} is not one of {', '.join(FRAMES)}")
        if meta.get("length_unit", "mm") != "mm":
            raise ProblemError(f"problem.length_unit: only 'mm' is supported, got {meta['length_unit']!r}")
        suspension = _table(doc, "suspension").get("type", corners.DEFAULT)
        points = corners.get(suspension).points
        veh_doc = doc.get("vehicle", {})
        if extra and isinstance(veh_doc, dict):
            for key in veh_doc:
                if key in _NOT_CAR_KEYS:
                    raise ProblemError(f"vehicle.{key}: {_NOT_CAR_KEYS[key]}")
        veh = _table(doc, "vehicle", case.vehicle_type.table_keys())  # its own check of what is missing
        _table(doc, "wheel")
        tyre_doc = doc.get("tyre", {})
        tyre_table = _table(doc, "tyre", tyres.table_keys(tyre_doc if isinstance(tyre_doc, dict) else None))
        lc = _table(doc, "load_case", {"type", *case.KEYS}, case.KEYS)
        perf = _table(doc, "performance")
        _check_type_of_points(doc.get("hardpoints"), suspension, "type" in _table(doc, "suspension"))
        hp_doc = _table(doc, "hardpoints", set(points), set(points))
        hardpoints = {}
        for h in points:
            xyz = hp_doc[h]
            if not isinstance(xyz, list) or len(xyz) != 3:
                raise ProblemError(f"hardpoints.{h}: expected [x, y, z] in mm, got {xyz!r}")
            x, y, z = (finite(f"hardpoints.{h}[{c}]", v) for c, v in zip("xyz", xyz, strict=True))
            hardpoints[h] = (-x, -y, z) if frame == "iso8855" else (x, y, z)
        wheel = doc.get("wheel", {})
        vehicle, tyre = case.vehicle_type.from_toml(veh), tyres.from_toml(tyre_table, source)
        if extra:
            tables = {name: doc[name] for name in extra if name in doc}
            load_case = case.from_toml(lc, tables, source, iso8855=frame == "iso8855")
        else:
            load_case = case.from_toml(lc)
        grip = None  # the grip limit, computed only for a file that refers to it
        of_grip = [k for k in perf if k.endswith("_of_grip")]
        if not isinstance(vehicle, Vehicle) and of_grip:
            raise ProblemError(
                f"performance.{of_grip[0]}: give the windows of a whole car in m/s² (its grip limit is "
                "found by the vehicle graph, not when the file is read)"
            )
        if isinstance(vehicle, Vehicle) and (getattr(load_case, "at_grip_limit", False) or of_grip):
            grip = grip_limit_mps2(vehicle, tyre, source)
            load_case = load_case.at_grip(grip)
        steering = None  # the front axle's optional [steering]; a whole car's is in its load case
        if "steering" in doc and "steering" not in extra:
            steering = Steering.from_toml(doc["steering"])
        return Problem(
            steering=steering,
            name=str(meta.get("name", Path(source).stem)),
            description=str(meta.get("description", "")),
            source=source,
            hardpoints_mm=hardpoints,
            vehicle=vehicle,
            tyre=tyre,
            load_case=load_case,
            performance=_windows(perf, grip),
            static_camber_deg=finite("wheel.static_camber_deg", wheel.get("static_camber_deg", 0.0)),
            static_toe_deg=finite("wheel.static_toe_deg", wheel.get("static_toe_deg", 0.0)),
            suspension=suspension,
            bushings=_bushings(doc, frame == "iso8855"),
        )
    except ProblemError as exc:
        raise ProblemError(f"{source}: {exc}") from None


def load_problem(path: str | Path | None = None) -> Problem:
    """Read a problem file; with no path, the embedded thesis problem.

    Raises
    ------
    ProblemError
        The file is missing, is not valid TOML, or a key is unknown, missing or out of range.
    """
    if path is None:
        text = resources.files("suspopt").joinpath("data", DEFAULT_PROBLEM).read_text("utf-8")
        return problem_from_dict(tomllib.loads(text), f"<embedded>/{DEFAULT_PROBLEM}")
    return problem_from_dict(read_toml_file(path, "problem file"), str(path))


def problem_to_toml(problem: Problem, comment: str = "") -> str:
    """The problem as a TOML file in suspopt's frame, readable by :func:`load_problem`."""

    def num(v) -> str:
        return repr(float(v))

    spec = corners.get(problem.suspension)
    v = problem.vehicle
    lines = [f"# {line}" for line in comment.splitlines()] + [
        "[problem]",
        f"name = {json.dumps(problem.name)}",  # JSON strings are TOML basic strings
        f"description = {json.dumps(problem.description)}",
        'frame = "x_rear_y_right_z_up"',
        'length_unit = "mm"',
        "",
        "[vehicle]",
        *(f"{k} = {num(getattr(v, k))}" for k in sorted(v.KEYS) if getattr(v, k) is not None),
        "",
        "[hardpoints]",
        *(
            f"{h} = [{', '.join(num(c) for c in problem.hardpoints_mm[h])}]"
            for h in spec.points
        ),
    ]
    if spec.static_angles:
        lines += [
            "",
            "[wheel]",
            f"static_camber_deg = {num(problem.static_camber_deg)}",
            f"static_toe_deg = {num(problem.static_toe_deg)}",
        ]
    if problem.suspension != corners.DEFAULT:
        lines[lines.index("[vehicle]") : lines.index("[vehicle]")] = [
            "[suspension]",
            f"type = {json.dumps(problem.suspension)}",
            "",
        ]
    lines += problem.tyre.to_toml()
    if problem.steering is not None:
        lines += ["", *problem.steering.to_toml()]
    lines += bushings_to_toml(problem.bushings)
    perf = problem.performance
    lines += [
        "",
        *problem.load_case.to_toml(),
        "",
        "[performance]",
        *(
            f"{k} = [{num(getattr(perf, k)[0])}, {num(getattr(perf, k)[1])}]"
            for k in WINDOWS
            if k not in dict(perf.of_grip)
        ),
        *(
            f"{k.replace('_mps2', '_of_grip')} = [{num(lo)}, {num(hi)}]  # of the grip limit"
            for k, (lo, hi) in perf.of_grip
        ),
        "",
    ]
    return "\n".join(lines)
