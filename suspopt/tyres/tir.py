"""Reader of TNO/TYDEX tyre property files (``.tir``), Magic Formula 6.1 and 6.2.

Format
------
A property file is a list of ``[SECTION]`` headers and ``KEY = value`` lines. ``$`` starts a
comment (to the end of the line, also after a value); a line whose first character is ``!`` is a
comment (MF-Tool writes its header notes that way), and ``!`` after a value ends it too. A value
is a number (``1.3``, ``-4e-05``, Fortran's ``1.0D-3``) or a quoted string (``'Left'``); the
string may hold ``$`` or ``!``.
LF, CRLF and CR line ends are all accepted, and keys and section names are read upper-case.
Lines of a table section such as ``[SHAPE]`` (a ``{header}`` line, then rows of numbers) are
kept as rows of floats in :attr:`TyreFile.tables`.

Anything else is a :class:`~suspopt.errors.ProblemError` whose message names the file, the line
number and the key: a line that is neither a header, a comment, an assignment nor a table row; a
key given twice (in one section, or as a number in two sections); an unquoted value that is not a
finite number (outside ``[MDI_HEADER]``, ``[UNITS]`` and ``[MODEL]``, where names such as
``PROPERTY_FILE_FORMAT`` live); a coefficient in quotes (named as a string, not as missing); an
unknown unit; a FITTYP other than 61 or 62; a TYRESIDE that is not LEFT or RIGHT; a coefficient
of the lateral model missing; a value no tyre has (:data:`PLAUSIBLE`, the scaling factors'
SCALING_RANGE, COEFFICIENT_LIMIT).

Units
-----
``[UNITS]`` names the units of LENGTH, FORCE, ANGLE, MASS and TIME (SI when absent), and may name
PRESSURE; without it pressure is FORCE/LENGTH². The reader converts to SI (m, N, rad, kg, s, Pa)
exactly the dimensional keys of :data:`DIMENSIONAL_KEYS` (radii and widths, nominal and range
loads, pressures, speeds, slip and inclination ranges, stiffnesses, damping, masses and inertias).
The Magic Formula coefficients themselves (PCY1, PKY1, QDZ1, the scaling factors, ...) are never
converted: the formula makes them dimensionless (loads enter as Fz/FNOMIN, lengths as multiples
of UNLOADED_RADIUS, pressures as (p - NOMPRES)/NOMPRES, slip and inclination in radians), so a
file written in mm, kN and degrees gives the same model as the same tyre written in SI.

Required and optional coefficients
----------------------------------
:data:`LATERAL_MODEL_KEYS` lists every coefficient that :mod:`suspopt.tyres.mf61` evaluates for Fy and
Mz at zero longitudinal slip (the longitudinal ones because Mz carries s·Fx). All are required
except the scaling factors, which take their neutral value when absent: 1 ("no scaling"), and
0 for the friction decay with slip speed LMUV (the book's default; the standard 6.1 file has no
such key). No other coefficient
defaults to zero: MF-Tyre estimates missing ones from its own rules (its "reduced input"
procedure), which zero is not, so a file that lacks one would not give the numbers the
engineer's tool gives; the reader says which ones are missing and where they belong.

FITTYP 62
---------
Accepted, and read as 6.1 for Fy and Mz. The reasons: MFeval (validated against TNO MF-Tyre and
extended to 6.2 in its release 3.0, "in 6.2 the loaded radius model is improved with camber
dependencies") evaluates Fx0, Fy0, Mz0, Fx, Fy and Mz with one and the same code for FITTYP 61 and
62; its only FITTYP 62 branch is the loaded radius/vertical force (``calculateRhoRl62`` with the
new Q_CAM1-3, Q_FYS1-3 and Q_FCY2 coefficients). Its MF 6.2 example file holds the same keys in
[LONGITUDINAL_COEFFICIENTS], [LATERAL_COEFFICIENTS], [ALIGNING_COEFFICIENTS] and
[SCALING_COEFFICIENTS] as the 6.1 one; what 6.2 adds are vertical ([VERTICAL]: Q_FCY2, Q_CAM1-3,
Q_FYS1-3) and contact-patch (ENV_C1, ENV_C2) keys, which the steady-state slip equations with the
vertical load given as an input do not use. So with Fz an input, as here, steady pure and
combined lateral slip at kappa = 0 is the same for the two versions. (What differs - the loaded
radius as a function of load and camber - matters only where a tool computes Fz from the tyre's
deflection, which suspopt does not.) The evidence is MFeval's code and files; TNO's 6.2 equation
manual itself was not available to check line by line. Every other FITTYP (5, 6 = MF 5.2,
21 = PAC2002, ...) is refused.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType

from suspopt.errors import ProblemError

SUPPORTED_FITTYP = (61, 62)

# --- units -------------------------------------------------------------------------------------
# Factors that turn one unit of the file into the SI unit. Names are matched case-insensitively.
_UNIT_FACTORS = {
    "LENGTH": {
        "meter": 1.0, "metre": 1.0, "m": 1.0, "mm": 1e-3, "millimeter": 1e-3, "millimetre": 1e-3,
        "cm": 1e-2, "centimeter": 1e-2, "centimetre": 1e-2, "km": 1e3, "kilometer": 1e3,
        "inch": 0.0254, "in": 0.0254, "foot": 0.3048, "feet": 0.3048, "ft": 0.3048,
    },
    "FORCE": {
        "newton": 1.0, "n": 1.0, "kn": 1e3, "kilonewton": 1e3, "kilo_newton": 1e3,
        "lbf": 4.4482216152605, "pound_force": 4.4482216152605, "kgf": 9.80665,
        "kilogram_force": 9.80665, "dyne": 1e-5,
    },
    "ANGLE": {
        "radians": 1.0, "radian": 1.0, "rad": 1.0,
        "degrees": math.pi / 180, "degree": math.pi / 180, "deg": math.pi / 180,
    },
    "MASS": {
        "kg": 1.0, "kilogram": 1.0, "kilograms": 1.0, "gram": 1e-3, "g": 1e-3, "tonne": 1e3,
        "pound_mass": 0.45359237, "lbm": 0.45359237, "slug": 14.593902937, "kpound_mass": 453.59237,
    },
    "TIME": {
        "second": 1.0, "seconds": 1.0, "sec": 1.0, "s": 1.0, "millisecond": 1e-3, "ms": 1e-3,
        "minute": 60.0, "min": 60.0, "hour": 3600.0, "h": 3600.0,
    },
    "PRESSURE": {
        "pascal": 1.0, "pa": 1.0, "kpa": 1e3, "kilopascal": 1e3, "mpa": 1e6, "megapascal": 1e6,
        "bar": 1e5, "mbar": 100.0, "psi": 6894.757293168, "atm": 101325.0,
    },
}  # fmt: skip

# The dimension of each dimensional key, as exponents of (LENGTH, FORCE, ANGLE, MASS, TIME,
# PRESSURE). Keys not listed are dimensionless and never converted.
_L, _F, _A, _M, _T, _P = "LENGTH", "FORCE", "ANGLE", "MASS", "TIME", "PRESSURE"
DIMENSIONAL_KEYS: Mapping[str, dict] = MappingProxyType({
    # [MODEL]
    "LONGVL": {_L: 1, _T: -1}, "VXLOW": {_L: 1, _T: -1}, "ROAD_INCREMENT": {_L: 1},
    "HMAX_LOCAL": {_T: 1}, "TIME_SWITCH_INTEG": {_T: 1},
    # [DIMENSION]
    "UNLOADED_RADIUS": {_L: 1}, "WIDTH": {_L: 1}, "RIM_RADIUS": {_L: 1}, "RIM_WIDTH": {_L: 1},
    # [OPERATING_CONDITIONS], [INFLATION_PRESSURE_RANGE]
    "INFLPRES": {_P: 1}, "NOMPRES": {_P: 1}, "PRESMIN": {_P: 1}, "PRESMAX": {_P: 1},
    # [INERTIA]
    "MASS": {_M: 1}, "BELT_MASS": {_M: 1}, "IXX": {_M: 1, _L: 2}, "IYY": {_M: 1, _L: 2},
    "BELT_IXX": {_M: 1, _L: 2}, "BELT_IYY": {_M: 1, _L: 2}, "GRAVITY": {_L: 1, _T: -2},
    # [VERTICAL]
    "FNOMIN": {_F: 1}, "VERTICAL_STIFFNESS": {_F: 1, _L: -1}, "VERTICAL_DAMPING": {_F: 1, _T: 1, _L: -1},
    "BOTTOM_OFFST": {_L: 1}, "BOTTOM_STIFF": {_F: 1, _L: -1},
    # [STRUCTURAL]
    "LONGITUDINAL_STIFFNESS": {_F: 1, _L: -1}, "LATERAL_STIFFNESS": {_F: 1, _L: -1},
    "YAW_STIFFNESS": {_F: 1, _L: 1, _A: -1},
    "FREQ_LONG": {_T: -1}, "FREQ_LAT": {_T: -1}, "FREQ_YAW": {_T: -1}, "FREQ_WINDUP": {_T: -1},
    # [CONTACT_PATCH]
    "ELLIPS_MAX_STEP": {_L: 1},
    # ranges
    "FZMIN": {_F: 1}, "FZMAX": {_F: 1},
    "ALPMIN": {_A: 1}, "ALPMAX": {_A: 1}, "CAMMIN": {_A: 1}, "CAMMAX": {_A: 1},
})  # fmt: skip

# --- what the lateral model needs --------------------------------------------------------------
# Every coefficient suspopt.tyres.mf61 evaluates, by the section it belongs to.
_REQUIRED_BY_SECTION = {
    "MODEL": ("LONGVL",),
    "DIMENSION": ("UNLOADED_RADIUS",),
    "OPERATING_CONDITIONS": ("INFLPRES", "NOMPRES"),
    "VERTICAL": ("FNOMIN",),
    "LONGITUDINAL_COEFFICIENTS": (
        "PCX1", "PDX1", "PDX2", "PDX3", "PEX1", "PEX2", "PEX3", "PEX4", "PKX1", "PKX2", "PKX3",
        "PHX1", "PHX2", "PVX1", "PVX2", "PPX1", "PPX2", "PPX3", "PPX4",
        "RBX1", "RBX3", "RCX1", "REX1", "REX2", "RHX1",
    ),
    "LATERAL_COEFFICIENTS": (
        "PCY1", "PDY1", "PDY2", "PDY3", "PEY1", "PEY2", "PEY3", "PEY4", "PEY5",
        "PKY1", "PKY2", "PKY3", "PKY4", "PKY5", "PKY6", "PKY7", "PHY1", "PHY2",
        "PVY1", "PVY2", "PVY3", "PVY4", "PPY1", "PPY2", "PPY3", "PPY4", "PPY5",
    ),
    "ALIGNING_COEFFICIENTS": (
        "QBZ1", "QBZ2", "QBZ3", "QBZ4", "QBZ5", "QBZ9", "QBZ10", "QCZ1",
        "QDZ1", "QDZ2", "QDZ3", "QDZ4", "QDZ6", "QDZ7", "QDZ8", "QDZ9", "QDZ10", "QDZ11",
        "QEZ1", "QEZ2", "QEZ3", "QEZ4", "QEZ5", "QHZ1", "QHZ2", "QHZ3", "QHZ4",
        "PPZ1", "PPZ2", "SSZ1", "SSZ2", "SSZ3", "SSZ4",
    ),
}  # fmt: skip
# Scaling factors the model honours, with MF-Tyre's value when the file leaves them out.
SCALING_DEFAULTS: Mapping[str, float] = MappingProxyType({
    "LFZO": 1.0, "LCX": 1.0, "LMUX": 1.0, "LEX": 1.0, "LKX": 1.0, "LHX": 1.0, "LVX": 1.0,
    "LCY": 1.0, "LMUY": 1.0, "LEY": 1.0, "LKY": 1.0, "LHY": 1.0, "LVY": 1.0,
    "LTR": 1.0, "LRES": 1.0, "LXAL": 1.0, "LS": 1.0, "LKYC": 1.0, "LKZC": 1.0,
    "LMUV": 0.0,  # friction decay with slip speed: not in standard 6.1 files, off by default
})  # fmt: skip
REQUIRED_KEYS: tuple = tuple(k for keys in _REQUIRED_BY_SECTION.values() for k in keys)
LATERAL_MODEL_KEYS: tuple = REQUIRED_KEYS + tuple(SCALING_DEFAULTS)
_POSITIVE = ("FNOMIN", "UNLOADED_RADIUS", "NOMPRES", "INFLPRES", "LONGVL")
# Plausible values of the keys with a physical meaning, in SI: (low, high, unit). A value outside
# is a typo or a unit mistake (a radius in mm without [UNITS], a pressure in kPa), never a tyre;
# the Magic Formula would turn it into forces of 1e24 N. The bounds are wide: a kart tyre to an
# earthmover's, a bicycle's pressure to an aircraft's.
_PRESSURE = (1e4, 1e7, "Pa")
PLAUSIBLE: Mapping[str, tuple] = MappingProxyType({
    "UNLOADED_RADIUS": (0.05, 2.0, "m"),
    "FNOMIN": (50.0, 2e5, "N"), "FZMIN": (0.0, 2e5, "N"), "FZMAX": (50.0, 1e6, "N"),
    "INFLPRES": _PRESSURE, "NOMPRES": _PRESSURE, "PRESMIN": (0.0, 1e7, "Pa"), "PRESMAX": _PRESSURE,
    "LONGVL": (0.1, 150.0, "m/s"), "VXLOW": (0.0, 50.0, "m/s"),
    "ALPMIN": (-math.pi / 2, math.pi / 2, "rad"), "ALPMAX": (-math.pi / 2, math.pi / 2, "rad"),
    "CAMMIN": (-math.pi / 2, math.pi / 2, "rad"), "CAMMAX": (-math.pi / 2, math.pi / 2, "rad"),
})  # fmt: skip
# ranges whose low end must lie below the high end
_RANGES = (("FZMIN", "FZMAX"), ("PRESMIN", "PRESMAX"), ("ALPMIN", "ALPMAX"), ("CAMMIN", "CAMMAX"))
# A scaling factor is a multiplier near 1; LFZO and LMUY also divide (the nominal load, the
# friction in Bt), so they must stay clear of zero.
SCALING_RANGE = (0.0, 10.0)
DIVIDING_SCALING = {"LFZO": 0.05, "LMUY": 0.05}
# No Magic Formula coefficient of a real tyre comes near this (MFeval's example file peaks at
# PEY5 = 421); beyond it the file is corrupt or the value a slip of the keyboard.
COEFFICIENT_LIMIT = 1e4
_STRING_SECTIONS = ("MDI_HEADER", "UNITS", "MODEL")  # where unquoted names are allowed

_SECTION = re.compile(r"^\[\s*([A-Za-z0-9_ ]+?)\s*\]\s*(?:[$!].*)?$")
_ASSIGN = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)\s*=\s*(.*)$")
_NUMBER = re.compile(r"^[+-]?(?:\d+\.?\d*|\.\d+)(?:[eEdD][+-]?\d+)?$")


@dataclass(frozen=True)
class TyreFile:
    """A tyre property file as read: values in SI, keys upper-case.

    ``coefficients`` holds every numeric value of the file (key -> float), with the scaling
    factors the file leaves out set to their MF-Tyre defaults; ``sections`` holds every value
    as written in the file's sections (numbers converted to SI, strings unquoted); ``lines``
    maps each key to its line number (1-based) for messages.
    """

    source: Path
    fittyp: int
    tyreside: str  # "LEFT" or "RIGHT": the side the file describes the tyre fitted on
    coefficients: Mapping[str, float] = field(repr=False)
    sections: Mapping[str, Mapping[str, float | str]] = field(repr=False)
    units: Mapping[str, str] = field(repr=False, default_factory=dict)
    lines: Mapping[str, int] = field(repr=False, default_factory=dict)
    tables: Mapping[str, tuple] = field(repr=False, default_factory=dict)
    defaulted: tuple = ()  # scaling factors the file left out

    def __hash__(self) -> int:  # by content, so that a cache can be keyed by the tyre
        return hash((self.fittyp, self.tyreside, tuple(sorted(self.coefficients.items()))))

    def __getitem__(self, key: str) -> float:
        return self.coefficients[key.upper()]

    @property
    def n_values(self) -> int:
        """How many ``KEY = value`` lines the file has (numbers and strings)."""
        return sum(len(s) for s in self.sections.values())

    @property
    def n_read(self) -> int:
        """How many numeric coefficients the file itself gives (defaults excluded)."""
        return len(self.coefficients) - len(self.defaulted)

    @property
    def unloaded_radius_m(self) -> float:
        return self.coefficients["UNLOADED_RADIUS"]

    @property
    def fnomin_n(self) -> float:
        return self.coefficients["FNOMIN"]

    @property
    def inflation_pressure_pa(self) -> float:
        return self.coefficients["INFLPRES"]


def _strip_comment(text: str) -> str:
    """The value part of ``text`` without a trailing ``$`` or ``!`` comment (quotes respected)."""
    text = text.strip()
    if text[:1] in ("'", '"'):
        end = text.find(text[0], 1)
        if end < 0:
            return text  # unterminated: the caller reports it
        rest = text[end + 1 :].strip()
        return text[: end + 1] if not rest or rest[0] in "$!" else text
    for i, ch in enumerate(text):
        if ch in "$!":
            return text[:i].strip()
    return text


def _decode(raw: bytes) -> str:
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError:  # comments written by Windows tools in a legacy code page
        return raw.decode("latin-1")


def read_tir(path) -> TyreFile:
    """Read a ``.tir`` file, convert it to SI and check it holds an MF 6.1/6.2 lateral model.

    Raises :class:`~suspopt.errors.ProblemError` naming the file, line and key of the fault.
    """
    path = Path(path)
    try:
        text = _decode(path.read_bytes())
    except OSError as exc:
        raise ProblemError(f"{path}: cannot be read ({exc.strerror or exc})") from None
    return parse_tir(text, path)


def parse_tir(text: str, source="<string>") -> TyreFile:
    """Parse the text of a property file; ``source`` names it in messages."""
    source = Path(source)
    raw: dict[str, dict[str, tuple[str, int, bool]]] = {}  # section -> key -> (value, line, quoted)
    section_line: dict[str, int] = {}
    tables: dict[str, list] = {}
    section = None

    def fail(lineno, what):
        raise ProblemError(f"{source}: line {lineno}: {what}")

    for lineno, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip()
        if not stripped or stripped[0] in "$!":
            continue
        m = _SECTION.match(stripped)
        if m:
            section = m.group(1).strip().upper().replace(" ", "_")
            if section in section_line:
                fail(lineno, f"section [{section}] appears twice (first at line {section_line[section]})")
            section_line[section] = lineno
            raw[section] = {}
            continue
        m = _ASSIGN.match(stripped)
        if m:
            key = m.group(1).upper()
            if section is None:
                fail(lineno, f"{key}: a value before the first [SECTION] header")
            value = _strip_comment(m.group(2))
            quoted = value[:1] in ("'", '"')
            if quoted:
                if len(value) < 2 or value[-1] != value[0]:
                    fail(lineno, f"{key}: unterminated quoted string {m.group(2).strip()!r}")
                value = value[1:-1].strip()
            if key in raw[section]:
                fail(lineno, f"{key}: given twice in [{section}] (first at line {raw[section][key][1]})")
            raw[section][key] = (value, lineno, quoted)
            continue
        if section is not None and stripped.startswith("{"):
            tables.setdefault(section, [])
            continue
        if section in tables:
            try:
                tables[section].append(tuple(float(v) for v in stripped.split()))
                continue
            except ValueError:
                pass
        head = stripped.split()[0] if stripped.split() else stripped
        where = f"in [{section}]" if section else "before the first [SECTION] header"
        fail(
            lineno, f"{head}: not a [SECTION] header, a KEY = value line or a comment ({where}): {stripped!r}"
        )

    units = _read_units(raw.get("UNITS", {}), source)
    sections: dict[str, dict] = {}
    coefficients: dict[str, float] = {}
    lines: dict[str, int] = {}
    for sec, entries in raw.items():
        sections[sec] = {}
        for key, (value, lineno, quoted) in entries.items():
            coefficient = key in LATERAL_MODEL_KEYS or key in DIMENSIONAL_KEYS
            if quoted and coefficient and sec not in ("UNITS", "MDI_HEADER"):
                # a coefficient in quotes is a string to the format: name it, do not call it missing
                hint = " (write it without quotes)" if _number(value) is not None else ""
                fail(lineno, f"{key} = {_shown(value)} in [{sec}]: a quoted string, not a number{hint}")
            if quoted or sec == "UNITS":
                sections[sec][key] = value
                continue
            number = _number(value)
            if number is None:
                if sec in _STRING_SECTIONS:
                    sections[sec][key] = value
                    continue
                shown = "an empty value" if not value else repr(value)
                fail(lineno, f"{key} = {shown} in [{sec}]: not a number")
            if not math.isfinite(number):
                fail(lineno, f"{key} = {value} in [{sec}]: must be a finite number")
            number *= _si_factor(key, units)
            if key in coefficients:
                fail(
                    lineno,
                    f"{key}: given twice (also at line {lines[key]}); a coefficient belongs to one section",
                )
            sections[sec][key] = number
            coefficients[key] = number
            lines[key] = lineno

    fittyp, tyreside = _check_model(sections, coefficients, lines, section_line, source, raw)
    defaulted = tuple(k for k in SCALING_DEFAULTS if k not in coefficients)
    for k in defaulted:
        coefficients[k] = SCALING_DEFAULTS[k]
    return TyreFile(
        source=source,
        fittyp=fittyp,
        tyreside=tyreside,
        coefficients=MappingProxyType(coefficients),
        sections=MappingProxyType({k: MappingProxyType(v) for k, v in sections.items()}),
        units=MappingProxyType(units),
        lines=MappingProxyType(lines),
        tables=MappingProxyType({k: tuple(v) for k, v in tables.items()}),
        defaulted=defaulted,
    )


def _number(value: str):
    v = value.strip()
    if _NUMBER.match(v):
        return float(v.replace("D", "E").replace("d", "e"))
    if v.lower() in ("nan", "inf", "+inf", "-inf", "infinity"):
        return float(v)
    return None


def _read_units(entries: dict, source: Path) -> dict[str, str]:
    units = {}
    for quantity, table in _UNIT_FACTORS.items():
        if quantity not in entries:
            continue
        value, lineno, _ = entries[quantity]
        if value.strip().lower() not in table:
            known = ", ".join(sorted({k for k in table if len(k) > 1}))
            raise ProblemError(
                f"{source}: line {lineno}: {quantity} = {value!r}: unknown unit (known: {known})"
            )
        units[quantity] = value.strip().lower()
    return units


def _si_factor(key: str, units: dict) -> float:
    """The factor that turns ``key``'s value from the file's units into SI (1 if dimensionless)."""
    dims = DIMENSIONAL_KEYS.get(key)
    if not dims:
        return 1.0

    def factor(quantity):
        if quantity == _P and _P not in units:  # pressure as force per area of the file
            return factor(_F) / factor(_L) ** 2
        return _UNIT_FACTORS[quantity][units.get(quantity, _SI_NAMES[quantity])]

    return math.prod(factor(q) ** e for q, e in dims.items())


_SI_NAMES = {_L: "meter", _F: "newton", _A: "radians", _M: "kg", _T: "second", _P: "pascal"}


def _check_model(sections, coefficients, lines, section_line, source, raw):
    model = sections.get("MODEL", {})
    if "FITTYP" not in model:
        where = f"line {section_line['MODEL']} [MODEL]" if "MODEL" in section_line else "no [MODEL] section"
        raise ProblemError(f"{source}: {where}: FITTYP missing (the Magic Formula version, 61 or 62)")
    fittyp = model["FITTYP"]
    line = lines.get("FITTYP", section_line.get("MODEL", 0))
    if not isinstance(fittyp, float) or fittyp != int(fittyp):
        raise ProblemError(f"{source}: line {line}: FITTYP = {fittyp!r}: not an integer version number")
    fittyp = int(fittyp)
    if fittyp not in SUPPORTED_FITTYP:
        names = {5: "MF 5.2", 6: "MF 5.2", 21: "PAC2002", 41: "MF-Swift 4"}
        name = f" ({names[fittyp]})" if fittyp in names else ""
        raise ProblemError(
            f"{source}: line {line}: FITTYP = {fittyp}{name} is not supported: suspopt evaluates "
            "Magic Formula 6.1 (FITTYP = 61) and 6.2 (FITTYP = 62) property files"
        )
    side = model.get("TYRESIDE", "LEFT")
    if not isinstance(side, str) or side.strip().upper() not in ("LEFT", "RIGHT"):
        line = raw["MODEL"]["TYRESIDE"][1]
        raise ProblemError(f"{source}: line {line}: TYRESIDE = {side!r}: must be 'LEFT' or 'RIGHT'")
    missing = []
    for sec, keys in _REQUIRED_BY_SECTION.items():
        absent = [k for k in keys if k not in coefficients]
        if absent:
            where = f"line {section_line[sec]} [{sec}]" if sec in section_line else f"no [{sec}] section"
            missing.append(f"{where}: missing {', '.join(absent)}")
    if missing:
        raise ProblemError(
            f"{source}: the MF {fittyp // 10}.{fittyp % 10} lateral model needs coefficients the file "
            "does not give: " + "; ".join(missing)
        )
    for key in _POSITIVE:
        if not coefficients[key] > 0:
            raise ProblemError(
                f"{source}: line {lines[key]}: {key} = {coefficients[key]:g}: must be positive"
            )
    _check_plausible(coefficients, lines, source)
    return fittyp, side.strip().upper()


def _check_plausible(coefficients, lines, source) -> None:
    """Every physical key in its plausible range, every scaling factor and Magic Formula
    coefficient of a sensible size; the message names the line, the key and the bound."""

    def fail(key, what):
        raise ProblemError(f"{source}: line {lines[key]}: {key} = {coefficients[key]:g}: {what}")

    for key, (low, high, unit) in PLAUSIBLE.items():
        value = coefficients.get(key)
        if value is None or low <= value <= high:
            continue
        hint = ""
        if unit == "Pa":
            hint = " (pressures are read in pascals unless [UNITS] names PRESSURE, e.g. PRESSURE = 'kpa')"
        elif unit in ("m", "N"):
            hint = " (is [UNITS] missing, or naming the wrong unit?)"
        fail(key, f"outside the plausible range {low:g}..{high:g} {unit} (after conversion to SI){hint}")
    for low_key, high_key in _RANGES:
        if low_key in coefficients and high_key in coefficients:
            if not coefficients[low_key] < coefficients[high_key]:
                fail(low_key, f"must be below {high_key} = {coefficients[high_key]:g}")
    low, high = SCALING_RANGE
    for key in SCALING_DEFAULTS:
        if key not in lines:
            continue
        floor = DIVIDING_SCALING.get(key, low)
        if not floor <= coefficients[key] <= high:
            why = " (it divides: zero would make the forces infinite)" if key in DIVIDING_SCALING else ""
            fail(key, f"a scaling factor must lie in {floor:g}..{high:g}{why}")
    for key in LATERAL_MODEL_KEYS:
        if key in lines and key not in PLAUSIBLE and abs(coefficients[key]) > COEFFICIENT_LIMIT:
            fail(key, f"implausibly large for a Magic Formula coefficient (limit +-{COEFFICIENT_LIMIT:g})")


def _shown(value: str) -> str:
    """A value from a file as it may be printed: its repr, so control bytes show escaped."""
    return repr(value)
