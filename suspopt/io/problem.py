"""Problem files: vehicle, hardpoints, tyre, load case and performance windows.

A problem is a TOML file (see ``problems/thesis_mcpherson.toml``). It is read into frozen
dataclasses that validate themselves; every mistake is one :class:`~suspopt.errors.ProblemError`
whose message names the file and the dotted key. Hardpoints are stored in suspopt's frame
(x rearward, y right, z up, mm, left corner); a file in ISO 8855 (x forward, y left, z up) is
converted on load.
"""

from __future__ import annotations

import json
import math
import tomllib
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path

from suspopt import corners
from suspopt.corners.hardpoints import HARDPOINTS, apply_offsets
from suspopt.corners.mechanism import check_mechanism
from suspopt.errors import ProblemError

FRAMES = ("x_rear_y_right_z_up", "iso8855")
TYRE_MODELS = ("pacejka87", "mf61")
TYRE_INCLINATIONS = ("kinematics", "zero")
DEFAULT_PROBLEM = "thesis_mcpherson.toml"


def _finite(key: str, value, *, low=None, high=None, low_open=False) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ProblemError(f"{key}: expected a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ProblemError(f"{key}: must be a finite number, got {value}")
    if low is not None and (value <= low if low_open else value < low):
        bound = f"> {low:g}" if low_open else f">= {low:g}"
        raise ProblemError(f"{key}: must be {bound}, got {value:g}")
    if high is not None and value > high:
        raise ProblemError(f"{key}: must be <= {high:g}, got {value:g}")
    return value


@dataclass(frozen=True)
class Vehicle:
    """Front-axle data of a steady-turn half-car model."""

    front_axle_mass_kg: float
    roll_gradient_deg_per_g: float
    loaded_radius_mm: float
    track_width_m: float
    cog_height_m: float
    wheelbase_mm: float | None = None  # optional: only the turning radius of a rack sweep needs it

    def __post_init__(self):
        _finite("vehicle.front_axle_mass_kg", self.front_axle_mass_kg, low=0, low_open=True)
        _finite("vehicle.roll_gradient_deg_per_g", self.roll_gradient_deg_per_g, low=0, high=30)
        _finite("vehicle.loaded_radius_mm", self.loaded_radius_mm, low=50, high=1000)
        _finite("vehicle.track_width_m", self.track_width_m, low=0.3, high=4)
        _finite("vehicle.cog_height_m", self.cog_height_m, low=0, low_open=True, high=5)
        if self.wheelbase_mm is not None:
            _finite("vehicle.wheelbase_mm", self.wheelbase_mm, low=500, high=10000)


@dataclass(frozen=True)
class MagicFormula:
    """Pacejka '87 pure-slip coefficients a1..a8 and the shape factor C."""

    shape_factor: float
    coefficients: tuple[float, ...]

    def __post_init__(self):
        if len(self.coefficients) != 8:
            raise ProblemError(f"coefficients: expected 8 numbers a1..a8, got {len(self.coefficients)}")


@dataclass(frozen=True)
class LoadCase:
    """Steady left turn: lateral-acceleration grid from 0 to ``ay_max_mps2``."""

    ay_max_mps2: float
    ay_points: int

    def __post_init__(self):
        _finite("load_case.ay_max_mps2", self.ay_max_mps2, low=0, low_open=True, high=30)
        if isinstance(self.ay_points, bool) or not isinstance(self.ay_points, int):
            raise ProblemError(f"load_case.ay_points: expected an integer, got {self.ay_points!r}")
        if not 3 <= self.ay_points <= 1000:
            raise ProblemError(f"load_case.ay_points: must be in 3..1000, got {self.ay_points}")


@dataclass(frozen=True)
class PerformanceWindows:
    """Lateral-acceleration windows of the on-centre rate and the drop rate [m/s²]."""

    on_centre_window_mps2: tuple[float, float]
    drop_window_mps2: tuple[float, float]

    def __post_init__(self):
        for key in ("on_centre_window_mps2", "drop_window_mps2"):
            lo, hi = getattr(self, key)
            if not hi > lo >= 0:
                raise ProblemError(
                    f"performance.{key}: expected [low, high] with 0 <= low < high, got [{lo}, {hi}]"
                )


@dataclass(frozen=True)
class Problem:
    """Everything the model needs for one corner and its axle.

    ``hardpoints_mm`` maps the points of the suspension type (``h1`` .. ``h8`` for McPherson,
    ``lower_front_pivot`` .. ``damper_upper`` for a double wishbone) to (x, y, z) in suspopt's
    frame (x rearward, y right, z up) for the left corner.
    """

    name: str
    hardpoints_mm: dict
    vehicle: Vehicle
    lateral: MagicFormula | None
    aligning: MagicFormula | None
    load_case: LoadCase
    performance: PerformanceWindows
    static_camber_deg: float = 0.0
    static_toe_deg: float = 0.0
    suspension: str = corners.DEFAULT
    tyre_file: object = None  # a suspopt.tir.TyreFile (MF 6.1) instead of lateral/aligning
    inflation_pressure_pa: float | None = None  # MF 6.1 only; default the file's INFLPRES
    tyre_inclination: str = "kinematics"  # MF 6.1: camber from the wheel's pose, or "zero"
    description: str = ""
    source: str = "<memory>"
    extra: dict = field(default_factory=dict, compare=False, repr=False)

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
                _finite(f"hardpoints.{h}[{c}]", v, low=-1e4, high=1e4)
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
        if self.tyre_file is None and (self.lateral is None or self.aligning is None):
            raise ProblemError("tyre: give [tyre.lateral] and [tyre.aligning] (Pacejka '87) or a file")
        if not isinstance(self.tyre_inclination, str) or self.tyre_inclination not in TYRE_INCLINATIONS:
            raise ProblemError(
                f"tyre.inclination: {self.tyre_inclination!r} is not one of {', '.join(TYRE_INCLINATIONS)}"
            )
        if self.inflation_pressure_pa is not None:
            _finite("tyre.inflation_pressure_pa", self.inflation_pressure_pa, low=1e4, high=1e7)
        _finite("wheel.static_camber_deg", self.static_camber_deg, low=-10, high=10)
        _finite("wheel.static_toe_deg", self.static_toe_deg, low=-10, high=10)
        wc, ws = self.performance.on_centre_window_mps2, self.performance.drop_window_mps2
        for key, (_, hi) in (("on_centre_window_mps2", wc), ("drop_window_mps2", ws)):
            if hi > self.load_case.ay_max_mps2 + 1e-12:
                raise ProblemError(
                    f"performance.{key}: upper end {hi:g} m/s² is beyond load_case.ay_max_mps2 "
                    f"= {self.load_case.ay_max_mps2:g}"
                )

    @property
    def ay_grid_mps2(self):
        """The lateral-acceleration grid [m/s²]."""
        import numpy as np

        return np.linspace(0.0, self.load_case.ay_max_mps2, self.load_case.ay_points)

    def model_key(self) -> tuple:
        """Everything but the hardpoints that the model's graph depends on.

        The hardpoints are an input of the graph, so problems with equal keys share one graph
        (the engine cache); a sweep's fingerprint is this key and the hardpoints.
        """
        return (
            self.suspension, self.vehicle, self.lateral, self.aligning, self.load_case,
            self.performance, self.static_camber_deg, self.static_toe_deg, self.tyre_file,
            self.inflation_pressure_pa, self.tyre_inclination,
        )  # fmt: skip

    @property
    def tyre_model(self) -> str:
        """``"pacejka87"`` (the thesis' tables) or ``"mf61"`` (a .tir property file)."""
        return "pacejka87" if self.tyre_file is None else "mf61"

    def with_offsets(self, offsets: dict | None) -> Problem:
        """The same problem with hardpoints moved by ``{"h3_dz_mm": 10, ...}``."""
        if not offsets:
            return self
        return replace(self, hardpoints_mm=apply_offsets(self.hardpoints_mm, offsets))


# ----------------------------------------------------------------------------------------------
# Reading TOML

_SCHEMA = {
    "problem": {"name", "description", "frame", "length_unit"},
    "suspension": {"type"},
    "vehicle": {
        "front_axle_mass_kg",
        "roll_gradient_deg_per_g",
        "loaded_radius_mm",
        "track_width_m",
        "cog_height_m",
        "wheelbase_mm",
    },
    "hardpoints": set(HARDPOINTS),  # McPherson's; a double wishbone's are checked by type
    "wheel": {"static_camber_deg", "static_toe_deg"},
    "tyre": {"lateral", "aligning", "model", "file", "inflation_pressure_pa", "inclination"},
    "load_case": {"ay_max_mps2", "ay_points"},
    "performance": {"on_centre_window_mps2", "drop_window_mps2"},
}
_REQUIRED = {
    "vehicle": _SCHEMA["vehicle"] - {"wheelbase_mm"},
    "hardpoints": _SCHEMA["hardpoints"],
    "load_case": {"ay_max_mps2", "ay_points"},
    "performance": _SCHEMA["performance"],
}


def _check_keys(table: dict, allowed: set, where: str):
    import difflib

    for key in table:
        if key not in allowed:
            name = f"{where}.{key}" if where else key
            close = difflib.get_close_matches(str(key), sorted(allowed), n=1)
            hint = f"did you mean {close[0]!r}? " if close else ""
            raise ProblemError(f"{name}: unknown key ({hint}expected one of: {', '.join(sorted(allowed))})")


def _table(doc: dict, key: str, allowed=None, required=None) -> dict:
    """The table ``key`` of the document, unknown keys named before missing ones."""
    value = doc.get(key, {})
    if not isinstance(value, dict):
        raise ProblemError(f"{key}: expected a table [{key}]")
    allowed = _SCHEMA.get(key) if allowed is None else allowed
    if allowed is not None:
        _check_keys(value, allowed, key)
    required = _REQUIRED.get(key, ()) if required is None else required
    for req in sorted(required):
        if req not in value:
            raise ProblemError(f"{key}.{req}: missing")
    return value


def _pair(key: str, value) -> tuple[float, float]:
    if not isinstance(value, list) or len(value) != 2:
        raise ProblemError(f"{key}: expected [low, high], got {value!r}")
    return (_finite(f"{key}[0]", value[0]), _finite(f"{key}[1]", value[1]))


def _magic_formula(tyre: dict, key: str) -> MagicFormula:
    t = tyre[key]
    where = f"tyre.{key}"
    if not isinstance(t, dict):
        raise ProblemError(f"{where}: expected a table [{where}]")
    _check_keys(t, {"shape_factor", "coefficients"}, where)
    for req in ("shape_factor", "coefficients"):
        if req not in t:
            raise ProblemError(f"{where}.{req}: missing")
    coeffs = t["coefficients"]
    if not isinstance(coeffs, list) or len(coeffs) != 8:
        raise ProblemError(f"{where}.coefficients: expected a list of 8 numbers a1..a8")
    return MagicFormula(
        shape_factor=_finite(f"{where}.shape_factor", t["shape_factor"], low=0, low_open=True, high=5),
        coefficients=tuple(_finite(f"{where}.coefficients[{i}]", c) for i, c in enumerate(coeffs)),
    )


def _tyre(tyre: dict, source: str) -> dict:
    """The Problem fields of the [tyre] table: Pacejka '87 tables, or an MF 6.1 .tir file.

    A file path is relative to the problem file; a name not found there is looked up among the
    tyre files shipped with suspopt (``suspopt/data/tyres``).
    """
    model = tyre.get("model", "mf61" if "file" in tyre else "pacejka87")
    if model not in TYRE_MODELS:
        raise ProblemError(f"tyre.model: {model!r} is not one of {', '.join(TYRE_MODELS)}")
    inclination = tyre.get("inclination", "kinematics")
    if model == "pacejka87":
        for key in ("file", "inflation_pressure_pa"):
            if key in tyre:
                raise ProblemError(f'tyre.{key}: only an MF 6.1 tyre (model = "mf61") takes {key}')
        if "inclination" in tyre:
            raise ProblemError("tyre.inclination: the Pacejka '87 tables have no camber input")
        for req in ("lateral", "aligning"):
            if req not in tyre:
                raise ProblemError(f'tyre.{req}: missing (or give file = "NAME.tir" for an MF 6.1 tyre)')
        return {"lateral": _magic_formula(tyre, "lateral"), "aligning": _magic_formula(tyre, "aligning")}
    for key in ("lateral", "aligning"):
        if key in tyre:
            raise ProblemError(f"tyre.{key}: an MF 6.1 tyre takes its coefficients from its file")
    if "file" not in tyre:
        raise ProblemError('tyre.file: missing (model = "mf61" needs a .tir property file)')
    if not isinstance(tyre["file"], str) or not tyre["file"]:
        raise ProblemError(f"tyre.file: expected a file name, got {tyre['file']!r}")
    from suspopt.tyres.tir import read_tir

    pressure = tyre.get("inflation_pressure_pa")
    if pressure is not None:
        pressure = _finite("tyre.inflation_pressure_pa", pressure)
    return {
        "lateral": None, "aligning": None, "tyre_file": read_tir(_tyre_path(tyre["file"], source)),
        "inflation_pressure_pa": pressure,
        "tyre_inclination": inclination,
    }  # fmt: skip


def _tyre_path(name: str, source: str) -> Path:
    here = Path(source).parent if not source.startswith("<") else Path(".")
    path = Path(name) if Path(name).is_absolute() else here / name
    if path.exists():
        return path
    shipped = resources.files("suspopt").joinpath("data", "tyres", Path(name).name)
    if shipped.is_file():
        return Path(str(shipped))
    raise ProblemError(f"tyre.file: {name}: no such file (looked in {here} and among suspopt's tyres)")


def problem_from_dict(doc: dict, source: str = "<memory>") -> Problem:
    """Build a :class:`Problem` from a parsed TOML document; errors name ``source``."""
    try:
        _check_keys(doc, set(_SCHEMA), "")
        meta = _table(doc, "problem")
        _check_keys(meta, _SCHEMA["problem"], "problem")
        frame = meta.get("frame", FRAMES[0])
        if frame not in FRAMES:
            raise ProblemError(f"problem.frame: {frame!r} is not one of {', '.join(FRAMES)}")
        if meta.get("length_unit", "mm") != "mm":
            raise ProblemError(f"problem.length_unit: only 'mm' is supported, got {meta['length_unit']!r}")
        suspension = _table(doc, "suspension").get("type", corners.DEFAULT)
        points = corners.get(suspension).points
        for key in ("vehicle", "wheel", "tyre", "load_case", "performance"):
            _table(doc, key)
        hp_doc = _table(doc, "hardpoints", set(points), set(points))
        veh = doc["vehicle"]
        hardpoints = {}
        for h in points:
            p = hp_doc[h]
            if not isinstance(p, list) or len(p) != 3:
                raise ProblemError(f"hardpoints.{h}: expected [x, y, z] in mm, got {p!r}")
            x, y, z = (_finite(f"hardpoints.{h}[{c}]", v) for c, v in zip("xyz", p, strict=True))
            hardpoints[h] = (-x, -y, z) if frame == "iso8855" else (x, y, z)
        wheel = doc.get("wheel", {})
        lc = doc["load_case"]
        perf = doc["performance"]
        return Problem(
            name=str(meta.get("name", Path(source).stem)),
            description=str(meta.get("description", "")),
            source=source,
            hardpoints_mm=hardpoints,
            vehicle=Vehicle(**{k: _finite(f"vehicle.{k}", veh[k]) for k in _SCHEMA["vehicle"] if k in veh}),
            **_tyre(_table(doc, "tyre"), source),
            load_case=LoadCase(
                ay_max_mps2=_finite("load_case.ay_max_mps2", lc["ay_max_mps2"]),
                ay_points=lc["ay_points"],
            ),
            performance=PerformanceWindows(
                **{k: _pair(f"performance.{k}", perf[k]) for k in _SCHEMA["performance"]}
            ),
            static_camber_deg=_finite("wheel.static_camber_deg", wheel.get("static_camber_deg", 0.0)),
            static_toe_deg=_finite("wheel.static_toe_deg", wheel.get("static_toe_deg", 0.0)),
            suspension=suspension,
        )
    except ProblemError as exc:
        raise ProblemError(f"{source}: {exc}") from None


def read_text_file(path, what: str) -> str:
    """The UTF-8 text of an input file; every way it can fail is a :class:`ProblemError`."""
    source = str(path)
    path = Path(path)
    if path.is_dir():
        raise ProblemError(f"{source}: is a folder, not a {what}")
    try:
        return path.read_bytes().decode("utf-8")
    except FileNotFoundError:
        raise ProblemError(f"{source}: no such file") from None
    except UnicodeDecodeError as exc:
        raise ProblemError(f"{source}: not a UTF-8 text file (byte {exc.start})") from None
    except OSError as exc:
        raise ProblemError(f"{source}: cannot be read ({exc.strerror or exc})") from None


def read_toml_file(path, what: str) -> dict:
    """The parsed TOML of an input file (problem, targets, tolerances); errors name the file."""
    try:
        return tomllib.loads(read_text_file(path, what))
    except tomllib.TOMLDecodeError as exc:
        raise ProblemError(f"{path}: not valid TOML ({exc})") from None


def output_dir(path, key: str = "out") -> Path:
    """``path`` made a directory and shown to be writable, before any computation starts.

    A file in the way, a place that cannot be created or a directory that cannot be written is a
    :class:`ProblemError` starting with ``key`` (the keyword argument, or the command-line option).
    """
    import os
    import tempfile

    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ProblemError(f"{key}: {path} is a file, not a directory")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ProblemError(f"{key}: cannot create the directory {path} ({exc.strerror or exc})") from None
    try:
        fd, probe = tempfile.mkstemp(dir=path, prefix=".suspopt-write-test-")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise ProblemError(f"{key}: cannot write into {path} ({exc.strerror or exc})") from None
    return path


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

    v = problem.vehicle
    lines = [f"# {line}" for line in comment.splitlines()] + [
        "[problem]",
        f"name = {json.dumps(problem.name)}",  # JSON strings are TOML basic strings
        f"description = {json.dumps(problem.description)}",
        'frame = "x_rear_y_right_z_up"',
        'length_unit = "mm"',
        "",
        "[vehicle]",
        *(f"{k} = {num(getattr(v, k))}" for k in sorted(_SCHEMA["vehicle"]) if getattr(v, k) is not None),
        "",
        "[hardpoints]",
        *(
            f"{h} = [{', '.join(num(c) for c in problem.hardpoints_mm[h])}]"
            for h in corners.get(problem.suspension).points
        ),
    ]
    if corners.get(problem.suspension).static_angles:
        lines += [
            "",
            "[wheel]",
            f"static_camber_deg = {num(problem.static_camber_deg)}",
            f"static_toe_deg = {num(problem.static_toe_deg)}",
        ]
    else:
        lines[lines.index("[vehicle]") : lines.index("[vehicle]")] = [
            "[suspension]",
            f'type = "{problem.suspension}"',
            "",
        ]
    if problem.tyre_file is not None:
        lines += [
            "",
            "[tyre]",
            'model = "mf61"',
            f"file = {json.dumps(str(Path(problem.tyre_file.source).resolve()))}",
        ]
        if problem.inflation_pressure_pa is not None:
            lines.append(f"inflation_pressure_pa = {num(problem.inflation_pressure_pa)}")
        if problem.tyre_inclination != "kinematics":
            lines.append(f'inclination = "{problem.tyre_inclination}"')
    for key, mf in (
        (("lateral", problem.lateral), ("aligning", problem.aligning)) if problem.tyre_file is None else ()
    ):
        lines += [
            "",
            f"[tyre.{key}]",
            f"shape_factor = {num(mf.shape_factor)}",
            f"coefficients = [{', '.join(num(c) for c in mf.coefficients)}]",
        ]
    perf = problem.performance
    lines += [
        "",
        "[load_case]",
        f"ay_max_mps2 = {num(problem.load_case.ay_max_mps2)}",
        f"ay_points = {problem.load_case.ay_points}",
        "",
        "[performance]",
        *(
            f"{k} = [{num(getattr(perf, k)[0])}, {num(getattr(perf, k)[1])}]"
            for k in ("on_centre_window_mps2", "drop_window_mps2")
        ),
        "",
    ]
    return "\n".join(lines)
