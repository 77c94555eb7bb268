"""The .tir reader: every value of the example files, units, line ends, and exact error messages.

Expected values come from the files themselves, read here with a separate few-line regex
(not the reader's parser): a ``KEY = value`` line is counted and its value compared.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from suspopt.errors import ProblemError
from suspopt.tyres.mf61 import steady_state
from suspopt.tyres.tir import LATERAL_MODEL_KEYS, SCALING_DEFAULTS, parse_tir, read_tir

TYRES = Path(__file__).resolve().parents[1] / "suspopt" / "data" / "tyres"
BOOK = TYRES / "PacejkaBook_Defaults.tir"
FULL = TYRES / "MagicFormula61_Paramerters.tir"
FILES = [BOOK, FULL]

_LINE = re.compile(r"^\s*([A-Za-z_]\w*)\s*=\s*('[^']*'|[^\s$]+)")


def _lf(path: Path) -> str:
    return path.read_bytes().decode("utf-8").replace("\r\n", "\n")


def _assignments(text: str):
    """(section, key, raw value) of every assignment line, by a regex of its own."""
    section, out = None, []
    for line in text.splitlines():
        if m := re.match(r"^\[(\w+)\]", line.strip()):
            section = m.group(1)
        elif m := _LINE.match(line):
            out.append((section, m.group(1), m.group(2)))
    return out


def _line_no(text: str, startswith: str) -> int:
    """1-based number of the first line that starts with ``startswith`` (after blanks)."""
    for i, line in enumerate(text.splitlines(), start=1):
        if line.lstrip().startswith(startswith):
            return i
    raise AssertionError(startswith)


def _set(text: str, key: str, value: str) -> str:
    """The text with ``key``'s value replaced (the first line of that key)."""
    new, n = re.subn(rf"(?m)^(\s*{key}\s*=\s*)('[^']*'|[^\s$]+)", lambda m: m.group(1) + value, text, count=1)
    assert n == 1, key
    return new


def _drop(text: str, key: str) -> str:
    new, n = re.subn(rf"(?m)^\s*{key}\s*=.*\n", "", text, count=1)
    assert n == 1, key
    return new


def _write(tmp_path, text, name="broken.tir", newline="\n"):
    path = tmp_path / name
    path.write_bytes(text.replace("\n", newline).encode())
    return path


# --- every coefficient of both example files ----------------------------------------------------


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.stem)
def test_every_value_read(path):
    lines = _assignments(_lf(path))
    # counted by the regex: 263 assignment lines each, 9 of them quoted strings
    assert len(lines) == 263
    assert sum(v.startswith("'") for _, _, v in lines) == 9
    tyre = read_tir(path)
    assert tyre.n_values == 263
    assert tyre.n_read == 254  # numbers given by the file
    for section, key, raw in lines:
        got = tyre.sections[section][key]
        if raw.startswith("'"):
            assert got == raw.strip("'").strip(), key
        else:
            assert got == float(raw), key  # SI files: no conversion
            if section != "UNITS":
                assert tyre.coefficients[key] == float(raw), key
    assert set(LATERAL_MODEL_KEYS) <= set(tyre.coefficients)
    assert tyre.defaulted == ("LMUV",) and tyre["LMUV"] == 0.0  # the only factor these files omit


def test_model_fields():
    book, full = read_tir(BOOK), read_tir(FULL)
    assert (book.fittyp, book.tyreside, full.fittyp, full.tyreside) == (61, "LEFT", 61, "RIGHT")
    assert (book.fnomin_n, book.unloaded_radius_m, book.inflation_pressure_pa) == (4000.0, 0.3135, 220000.0)
    assert (full.fnomin_n, full.unloaded_radius_m, full.inflation_pressure_pa) == (6752.0, 0.393581, 260000.0)
    assert book.source == BOOK
    assert book.sections["UNITS"]["MASS"] == "kg" and book["MASS"] == 9.3  # same key, two sections
    assert hash(book) == hash(read_tir(BOOK)) and book == read_tir(BOOK) and book != full  # a cache key


# --- line ends, comments, strings, tables -------------------------------------------------------


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.stem)
def test_crlf_lf_and_cr_give_the_same_file(tmp_path, path):
    assert b"\r\n" in path.read_bytes()  # the shipped files are CRLF
    text = _lf(path)
    crlf = read_tir(path)
    for newline in ("\n", "\r"):
        other = read_tir(_write(tmp_path, text, newline=newline))
        assert dict(other.coefficients) == dict(crlf.coefficients)
        assert {k: dict(v) for k, v in other.sections.items()} == {
            k: dict(v) for k, v in crlf.sections.items()
        }
        assert dict(other.lines) == dict(crlf.lines)


def test_comments_strings_exponents_and_tables(tmp_path):
    text = _lf(BOOK)
    text = text.replace(
        "[MDI_HEADER]\n", "[MDI_HEADER]\n! : COMMENT : made by hand\nNOTE = 'a $ b ! c'  $ trailing\n"
    )
    text = _set(text, "PCY1", "1.3    ! a note after the value")
    text = _set(text, "PKY1", "-1.5D+01")
    text = _set(text, "PROPERTY_FILE_FORMAT", "USER")  # unquoted name in [MODEL]
    text += "[SHAPE]\n{radial width}\n 1.0 0.0\n 1.0 0.4\n 0.9 1.0\n"
    raw = text.encode().replace(b"made by hand", b"made at 20\xb0C")  # latin-1 degree sign
    path = tmp_path / "odd.tir"
    path.write_bytes(raw)
    tyre = read_tir(path)
    assert tyre.sections["MDI_HEADER"]["NOTE"] == "a $ b ! c"
    assert tyre["PCY1"] == 1.3 and tyre["PKY1"] == -15.0
    assert tyre.sections["MODEL"]["PROPERTY_FILE_FORMAT"] == "USER"
    assert tyre.tables["SHAPE"] == ((1.0, 0.0), (1.0, 0.4), (0.9, 1.0))


def test_scaling_factors_default_to_mf_tyre_values(tmp_path):
    tyre = read_tir(_write(tmp_path, _drop(_drop(_lf(BOOK), "LKY"), "LTR")))
    assert tyre["LKY"] == 1.0 and tyre["LTR"] == 1.0 and set(tyre.defaulted) == {"LKY", "LTR", "LMUV"}
    assert SCALING_DEFAULTS["LMUV"] == 0.0


# --- units --------------------------------------------------------------------------------------

DEG = 180 / math.pi
# file values in mm, kN, degrees, kg, s for one SI unit of each key (derived by hand per key)
TO_MM_KN_DEG = {
    "LONGVL": 1e3, "VXLOW": 1e3, "ROAD_INCREMENT": 1e3,  # m/s -> mm/s, m -> mm
    "UNLOADED_RADIUS": 1e3, "WIDTH": 1e3, "RIM_RADIUS": 1e3, "RIM_WIDTH": 1e3,
    "BOTTOM_OFFST": 1e3, "ELLIPS_MAX_STEP": 1e3,
    "INFLPRES": 1e-9, "NOMPRES": 1e-9, "PRESMIN": 1e-9, "PRESMAX": 1e-9,  # Pa -> kN/mm^2
    "IXX": 1e6, "IYY": 1e6, "BELT_IXX": 1e6, "BELT_IYY": 1e6, "GRAVITY": 1e3,  # kg m^2 -> kg mm^2
    "FNOMIN": 1e-3, "FZMIN": 1e-3, "FZMAX": 1e-3,
    "VERTICAL_STIFFNESS": 1e-6, "BOTTOM_STIFF": 1e-6, "LONGITUDINAL_STIFFNESS": 1e-6,
    "LATERAL_STIFFNESS": 1e-6, "VERTICAL_DAMPING": 1e-6,  # N/m -> kN/mm, N s/m -> kN s/mm
    "YAW_STIFFNESS": 1e-3 * 1e3 / DEG,  # N m/rad -> kN mm/deg
    "ALPMIN": DEG, "ALPMAX": DEG, "CAMMIN": DEG, "CAMMAX": DEG,
}  # fmt: skip


def _converted(path: Path, factors: dict, units: dict) -> str:
    text = _lf(path)
    si = read_tir(path)
    for key, f in factors.items():
        text = _set(text, key, repr(si[key] * f))
    for quantity, name in units.items():
        if re.search(rf"(?m)^{quantity}\s*=", text):
            text = _set(text, quantity, f"'{name}'")
        else:
            text = text.replace("[UNITS]\n", f"[UNITS]\n{quantity} = '{name}'\n")
    return text


def _model_grid(tyre):
    fz = tyre["FNOMIN"] * np.array([0.5, 1.0, 1.5])[:, None]
    a = np.radians(np.linspace(-20, 20, 17))[None, :]
    r = steady_state(tyre, fz, a, np.radians(2.0) + 0 * a)
    return np.concatenate([r.fy.ravel(), r.mz.ravel()])


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.stem)
def test_mm_kn_degrees_file_gives_the_si_model(tmp_path, path):
    text = _converted(path, TO_MM_KN_DEG, {"LENGTH": "mm", "FORCE": "kN", "ANGLE": "degrees"})
    other, si = read_tir(_write(tmp_path, text, "mm_kn_deg.tir")), read_tir(path)
    assert other["UNLOADED_RADIUS"] != float(re.search(r"UNLOADED_RADIUS\s*=\s*(\S+)", text).group(1))
    assert other.coefficients.keys() == si.coefficients.keys()
    for key, value in si.coefficients.items():
        assert other[key] == pytest.approx(value, rel=1e-14), key  # every value back in SI
    np.testing.assert_allclose(_model_grid(other), _model_grid(si), rtol=1e-12)


def test_explicit_pressure_unit_and_imperial_units(tmp_path):
    inch, lbf, psi = 0.0254, 4.4482216152605, 6894.757293168
    factors = {
        "UNLOADED_RADIUS": 1 / inch,
        "LONGVL": 1 / inch,
        "FNOMIN": 1 / lbf,
        "INFLPRES": 1 / psi,
        "NOMPRES": 1 / psi,
        "PRESMIN": 1 / psi,  # the ranges too: 10000 psi would be no tyre (tir.PLAUSIBLE)
        "PRESMAX": 1 / psi,
        "FZMIN": 1 / lbf,
        "FZMAX": 1 / lbf,
    }
    text = _converted(BOOK, factors, {"LENGTH": "inch", "FORCE": "lbf", "PRESSURE": "psi"})
    other, si = read_tir(_write(tmp_path, text, "imperial.tir")), read_tir(BOOK)
    for key in factors:
        assert other[key] == pytest.approx(si[key], rel=1e-14), key
    np.testing.assert_allclose(_model_grid(other), _model_grid(si), rtol=1e-12)
    in_bar = dict.fromkeys(("INFLPRES", "NOMPRES", "PRESMIN", "PRESMAX"), 1e-5)
    bar = read_tir(_write(tmp_path, _converted(BOOK, in_bar, {"PRESSURE": "bar"})))
    assert bar["INFLPRES"] == pytest.approx(220000.0, rel=1e-14)


# --- FITTYP -------------------------------------------------------------------------------------


def test_fittyp_62_is_read_as_61(tmp_path):
    text = _set(_lf(FULL), "FITTYP", "62")
    extra = "Q_FCY2 = -0.4751\nQ_CAM1 = 85.19\nQ_CAM2 = 257.4\nQ_CAM3 = 0.5119\nQ_FYS1 = -20496.4\n"
    text = text.replace("[VERTICAL]\n", "[VERTICAL]\n" + extra)
    mf62 = read_tir(_write(tmp_path, text, "mf62.tir"))
    assert mf62.fittyp == 62
    np.testing.assert_array_equal(_model_grid(mf62), _model_grid(read_tir(FULL)))


@pytest.mark.parametrize(
    "value, tail",
    [
        ("6", "FITTYP = 6 (MF 5.2) is not supported"),
        ("21", "FITTYP = 21 (PAC2002) is not supported"),
        ("52", "FITTYP = 52 is not supported"),
        ("61.5", "FITTYP = 61.5: not an integer version number"),
    ],
)
def test_unsupported_fittyp(tmp_path, value, tail):
    text = _set(_lf(BOOK), "FITTYP", value)
    with pytest.raises(ProblemError) as err:
        read_tir(_write(tmp_path, text))
    line = _line_no(text, "FITTYP")
    assert str(err.value).startswith(f"{tmp_path / 'broken.tir'}: line {line}: {tail}")


def test_unsupported_fittyp_message_in_full(tmp_path):
    with pytest.raises(ProblemError) as err:
        read_tir(_write(tmp_path, _set(_lf(BOOK), "FITTYP", "6")))
    assert str(err.value) == (
        f"{tmp_path / 'broken.tir'}: line 14: FITTYP = 6 (MF 5.2) is not supported: suspopt evaluates "
        "Magic Formula 6.1 (FITTYP = 61) and 6.2 (FITTYP = 62) property files"
    )


# --- malformed files: file, line and key named ---------------------------------------------------


def _error(tmp_path, text) -> str:
    with pytest.raises(ProblemError) as err:
        read_tir(_write(tmp_path, text))
    return str(err.value)


def test_missing_coefficients_listed_with_their_section(tmp_path):
    text = _drop(_drop(_drop(_lf(BOOK), "PKY6"), "PKY7"), "QDZ3")
    msg = _error(tmp_path, text)
    lat, ali = _line_no(text, "[LATERAL_COEFFICIENTS]"), _line_no(text, "[ALIGNING_COEFFICIENTS]")
    assert msg == (
        f"{tmp_path / 'broken.tir'}: the MF 6.1 lateral model needs coefficients the file does not give: "
        f"line {lat} [LATERAL_COEFFICIENTS]: missing PKY6, PKY7; "
        f"line {ali} [ALIGNING_COEFFICIENTS]: missing QDZ3"
    )


def test_missing_fittyp(tmp_path):
    text = _drop(_lf(BOOK), "FITTYP")
    msg = _error(tmp_path, text)
    line = _line_no(text, "[MODEL]")
    where = f"{tmp_path / 'broken.tir'}: line {line} [MODEL]"
    assert msg == f"{where}: FITTYP missing (the Magic Formula version, 61 or 62)"


def _cases():
    """(name, mutate(text) -> text, marker of the faulty line, expected message after 'line N: ')."""
    lat, ali = "[LATERAL_COEFFICIENTS]", "[ALIGNING_COEFFICIENTS]"
    return [
        (
            "no equals",
            lambda t: _replace_line(t, "PCY1", "PCY1    1.3"),
            "PCY1    1.3",
            f"PCY1: not a [SECTION] header, a KEY = value line or a comment (in {lat}): 'PCY1    1.3'",
        ),
        ("not a number", lambda t: _set(t, "PDY1", "1,0"), "PDY1", f"PDY1 = '1,0' in {lat}: not a number"),
        (
            "empty value",
            lambda t: _replace_line(t, "QBZ1", "QBZ1 =    $ forgot it"),
            "QBZ1 =",
            f"QBZ1 = an empty value in {ali}: not a number",
        ),
        ("nan", lambda t: _set(t, "PKY1", "NaN"), "PKY1", f"PKY1 = NaN in {lat}: must be a finite number"),
        (
            "twice in a section",
            lambda t: t.replace("PCY1 ", "PCY1 = 2\nPCY1 ", 1),
            "PCY1 ",
            "PCY1: given twice in [LATERAL_COEFFICIENTS] (first at line {first})",
        ),
        (
            "twice across sections",
            lambda t: t.replace(f"{ali}\n", f"{ali}\nPCY1 = 1\n"),
            "PCY1 = 1",
            "PCY1: given twice (also at line {first}); a coefficient belongs to one section",
        ),
        (
            "unknown unit",
            lambda t: _set(t, "LENGTH", "'furlong'"),
            "LENGTH",
            "LENGTH = 'furlong': unknown unit",
        ),
        (
            "unterminated string",
            lambda t: _set(t, "TYRESIDE", "'Left"),
            "TYRESIDE",
            'TYRESIDE: unterminated quoted string "\'Left"',
        ),
        (
            "tyreside",
            lambda t: _set(t, "TYRESIDE", "'Middle'"),
            "TYRESIDE",
            "TYRESIDE = 'Middle': must be 'LEFT' or 'RIGHT'",
        ),
        ("zero load", lambda t: _set(t, "FNOMIN", "0"), "FNOMIN", "FNOMIN = 0: must be positive"),
        (
            "before any section",
            lambda t: "FOO = 1\n" + t,
            "FOO",
            "FOO: a value before the first [SECTION] header",
        ),
        (
            "section twice",
            lambda t: t + "[MODEL]\n",
            None,
            "section [MODEL] appears twice (first at line {model})",
        ),
    ]


def _replace_line(text, key, new_line):
    new, n = re.subn(rf"(?m)^\s*{key}\s*=.*$", new_line, text, count=1)
    assert n == 1
    return new


@pytest.mark.parametrize("case", _cases(), ids=lambda c: c[0])
def test_malformed_file_names_file_line_and_key(tmp_path, case):
    _, mutate, marker, expected = case
    text = mutate(_lf(BOOK))
    lines = text.splitlines()
    if marker is None:  # the fault is the last line
        line = len(lines)
    else:  # the last line carrying the marker is the faulty one (a duplicate follows its first)
        line = max(i for i, s in enumerate(lines, start=1) if s.lstrip().startswith(marker))
    first = _line_no(text, "PCY1")
    model = _line_no(text, "[MODEL]")
    msg = _error(tmp_path, text)
    prefix = f"{tmp_path / 'broken.tir'}: line {line}: "
    assert msg.startswith(prefix + expected.format(first=first, model=model)), msg


def test_unreadable_file(tmp_path):
    with pytest.raises(ProblemError, match=r"absent\.tir: cannot be read"):
        read_tir(tmp_path / "absent.tir")


def test_parse_tir_names_its_source():
    with pytest.raises(ProblemError, match=r"^inline\.tir: line 1: "):
        parse_tir("garbage here\n", "inline.tir")
