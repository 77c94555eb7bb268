"""Property-based tests of the command line: whatever a user or an adversary types, suspopt answers
with an exit code it documents (0, 1, 2 or 3) and never with a traceback; when it shows results
(exit 0 or 1) none of them is a non-finite or absurd number.

Generated inputs: problem files (the thesis file with keys removed, added or misspelt, values of
the wrong type, NaN, infinities, huge and negative numbers, points moved far or onto each other,
bytes that are not UTF-8), targets files and command lines of every command; since issue 18 also
the newer inputs: ``.tir`` tyre files (coefficients mutated, quoted, deleted or doubled, binary
bytes), double-wishbone problem files, tolerances files, targets files with collapsed ranges, and
the Python API (``load_problem``, ``read_tir``, ``load_tolerances``, ``load_targets`` on a mutated
file raise ProblemError or work, never another exception).

The example counts are modest so that the suite stays fast; ``SUSPOPT_PROPERTY_EXAMPLES=N`` runs N
examples per property (the closing note of issue 8 quotes a run with 500). Runs are derandomised,
so CI sees the same cases every time; a new seed is ``SUSPOPT_PROPERTY_SEED``.
"""

from __future__ import annotations

import json
import math
import os
import re
import tomllib
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from suspopt.cli import main
from suspopt.tyres.tir import LATERAL_MODEL_KEYS

pytestmark = pytest.mark.slow  # hypothesis drives the command line many times

ROOT = Path(__file__).resolve().parents[1]
THESIS = tomllib.loads((ROOT / "problems" / "thesis_mcpherson.toml").read_text())
TARGETS = tomllib.loads((ROOT / "problems" / "targets_example.toml").read_text())
DW = tomllib.loads((ROOT / "problems" / "lotus_double_wishbone.toml").read_text())
TOLERANCES = tomllib.loads((ROOT / "problems" / "tolerances_example.toml").read_text())
BOOK_TIR = (ROOT / "suspopt" / "data" / "tyres" / "PacejkaBook_Defaults.tir").read_text()
EXAMPLES = int(os.environ.get("SUSPOPT_PROPERTY_EXAMPLES", "25"))
SEED = os.environ.get("SUSPOPT_PROPERTY_SEED")
ABSURD = 1e7  # no design factor or SPP of a car is this large in its unit (mm, deg, N, N/deg)


def _settings(examples: int):
    return settings(
        max_examples=examples,
        deadline=None,
        derandomize=SEED is None,
        database=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
    )


PROPERTY = _settings(EXAMPLES)
# the properties added for issue 18 run a model per example too (a tyre curve, a tolerance
# linearisation, a double-wishbone solve): fewer by default, as many with SUSPOPT_PROPERTY_EXAMPLES
PROPERTY_NEW = _settings(int(os.environ.get("SUSPOPT_PROPERTY_EXAMPLES", "10")))
PROPERTY_API = _settings(int(os.environ.get("SUSPOPT_PROPERTY_EXAMPLES", "40")))  # no model: cheap


# ----------------------------------------------------------------------------------------------
# TOML out of Python values (the standard library reads TOML but does not write it)


def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(type(v))


def to_toml(doc: dict) -> str:
    scalars = [f"{json.dumps(k)} = {_value(v)}" for k, v in doc.items() if not isinstance(v, dict)]
    lines = scalars[:]
    for key, table in doc.items():
        if isinstance(table, dict):
            lines.append(f"[{json.dumps(key)}]")
            lines += [f"{json.dumps(k)} = {_value(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


def _copy(doc):
    return json.loads(json.dumps(doc))


# ----------------------------------------------------------------------------------------------
# strategies

WEIRD = st.one_of(
    st.sampled_from([math.nan, math.inf, -math.inf, 0, 0.0, -1.0, 1e300, -1e300, 1e-300, True, "", "x"]),
    st.integers(-(10**6), 10**6),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=5),
    st.lists(st.floats(-1e4, 1e4), max_size=4),
    st.just({}),
)
NAMES = st.one_of(st.text(min_size=1, max_size=12), st.sampled_from(["h33", "cog_hieght_m", "h9", "Tyre"]))


def _paths(doc, prefix=()):
    for k, v in doc.items():
        yield (*prefix, k)
        if isinstance(v, dict):
            yield from _paths(v, (*prefix, k))


def _get_parent(doc, path):
    for k in path[:-1]:
        doc = doc[k]
    return doc


@st.composite
def mutated(draw, base: dict, max_mutations: int = 3):
    """The document with one to ``max_mutations`` random edits."""
    doc = _copy(base)
    for _ in range(draw(st.integers(1, max_mutations))):
        paths = list(_paths(doc))
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent = _get_parent(doc, path)
        kind = draw(st.sampled_from(["delete", "replace", "add", "nudge", "copy_point"]))
        if kind == "delete":
            del parent[path[-1]]
        elif kind == "replace":
            parent[path[-1]] = draw(WEIRD)
        elif kind == "add":
            parent[draw(NAMES)] = draw(WEIRD)
        elif kind == "nudge" and isinstance(parent[path[-1]], list):
            parent[path[-1]] = [
                x + draw(st.floats(-2000, 2000)) if isinstance(x, int | float) else x
                for x in parent[path[-1]]
            ]
        elif kind == "copy_point" and "hardpoints" in doc and isinstance(doc["hardpoints"], dict):
            points = list(doc["hardpoints"])
            if len(points) >= 2:
                a, b = draw(st.sampled_from(points)), draw(st.sampled_from(points))
                doc["hardpoints"][a] = doc["hardpoints"][b]
    return doc


def _write(tmp_path, name: str, text_or_bytes) -> Path:
    path = tmp_path / name
    if isinstance(text_or_bytes, bytes):
        path.write_bytes(text_or_bytes)
    else:
        path.write_text(text_or_bytes)
    return path


@st.composite
def file_bytes(draw, base: dict):
    """A mutated document as TOML, sometimes with its bytes corrupted or cut."""
    text = to_toml(draw(mutated(base)))
    how = draw(st.sampled_from(["as_is", "as_is", "as_is", "cut", "bytes", "garbage"]))
    if how == "cut":
        return text[: draw(st.integers(0, len(text)))]
    if how == "bytes":
        data = text.encode()
        i = draw(st.integers(0, len(data)))
        return data[:i] + draw(st.binary(min_size=1, max_size=4)) + data[i:]
    if how == "garbage":
        return draw(st.binary(max_size=64))
    return text


TIR_VALUES = st.one_of(
    st.sampled_from(["0", "1e6", "1e-300", "-1", "1e300", "-1e300", "nan", "inf", "", "'1.3'", "'x'", "1,0",
                     "1D-3", "[1, 2]", "-1e6", "0.0001"]),
    st.floats(-1e5, 1e5, allow_nan=False).map(repr),
)  # fmt: skip
# what a key that sets a size gets: zero, the unit slips (1e6, 1e-3) and the underflow of issue 18
SCALE_VALUES = st.sampled_from(["0", "1e6", "1e-300", "1e-3", "-1", "1e3"])
_TIR_KEY = re.compile(r"(?m)^([A-Z_][A-Z0-9_]*)(\s*=\s*)([^$!\n]*)")


# the keys the lateral model reads, and the ranges beside them: most mutations go there, where a bad
# value reaches the Magic Formula (the rest of a property file is only read)
_MODEL_KEYS = frozenset(LATERAL_MODEL_KEYS) | {"PRESMIN", "PRESMAX", "FZMIN", "FZMAX", "ALPMIN", "ALPMAX"}
# the ones that set the size of every force or divide: nominal load, radius, pressure, speed, friction
_SCALES = ("LFZO", "UNLOADED_RADIUS", "INFLPRES", "FNOMIN", "LMUY", "NOMPRES", "LONGVL", "PDY1", "PKY1",
           "PCY1", "QDZ1", "PVY1", "PHY1")  # fmt: skip


@st.composite
def tir_text(draw):
    """The book's property file with one to three lines mutated, sometimes with binary bytes."""
    text = BOOK_TIR
    for _ in range(draw(st.integers(1, 3))):
        matches = list(_TIR_KEY.finditer(text))
        where = draw(st.sampled_from(["scales", "model", "model", "any"]))
        if where == "scales":
            key = draw(st.sampled_from(_SCALES))
            matches = [m for m in matches if m.group(1) == key] or matches
        elif where == "model":
            matches = [m for m in matches if m.group(1) in _MODEL_KEYS] or matches
        m = draw(st.sampled_from(matches))
        kind = draw(st.sampled_from(["value", "value", "value", "delete", "double", "quote"]))
        if kind == "value":
            values = SCALE_VALUES if where == "scales" else TIR_VALUES
            line = f"{m.group(1)}{m.group(2)}{draw(values)}"
        elif kind == "delete":
            line = ""
        elif kind == "double":
            line = f"{m.group(0)}\n{m.group(0)}"
        else:
            line = f"{m.group(1)}{m.group(2)}'{m.group(3).strip()}'"
        text = text[: m.start()] + line + text[m.end() :]
    how = draw(st.sampled_from(["as_is", "as_is", "as_is", "bytes", "cut"]))
    if how == "bytes":
        data = text.encode()
        i = draw(st.integers(0, len(data)))
        return data[:i] + draw(st.binary(min_size=1, max_size=6)) + data[i:]
    if how == "cut":
        return text[: draw(st.integers(0, len(text)))]
    return text


@st.composite
def targets_doc(draw):
    """A targets file, sometimes mutated, sometimes with a range collapsed to one value or made absurd."""
    doc = draw(mutated(TARGETS)) if draw(st.booleans()) else _copy(TARGETS)
    table = doc.get("targets")
    if isinstance(table, dict) and table and draw(st.booleans()):
        name = draw(st.sampled_from(sorted(table)))
        value = draw(st.sampled_from([700.0, 13.0, 1e300, -1e300, 0.0]))
        table[name] = draw(st.sampled_from([{"min": value, "max": value}, {"min": value}, value,
                                            {"value": value, "sigma_max": value}]))  # fmt: skip
    return doc


SIGMAS = st.one_of(
    st.sampled_from([1e6, 1000.0, 50.5, 50.0, 1e300, -1.0, 0.0, math.nan, math.inf, "1", True]),
    st.floats(0, 100),
)


@st.composite
def tolerances_doc(draw):
    """A tolerances file, sometimes mutated, with one to three standard deviations drawn: from a
    plausible tenth of a millimetre to a unit slip of a kilometre."""
    doc = draw(mutated(TOLERANCES)) if draw(st.booleans()) else _copy(TOLERANCES)
    table = doc.get("tolerances")
    if isinstance(table, dict):
        keys = ["default_sigma_mm", "h3", "h4_dz_mm", "lower_ball_joint", "h9", "wheel_centre_dx_mm"]
        for _ in range(draw(st.integers(1, 3))):
            table[draw(st.sampled_from(keys))] = draw(SIGMAS)
    return doc


# ----------------------------------------------------------------------------------------------
# the invariant


def _numbers(obj):
    if isinstance(obj, dict):
        for v in obj.values():
            yield from _numbers(v)
    elif isinstance(obj, list):
        for v in obj:
            yield from _numbers(v)
    elif isinstance(obj, int | float) and not isinstance(obj, bool):
        yield float(obj)


def run(argv, capsys, allowed=(0, 1, 2, 3)) -> tuple[int, str, str]:
    """Run the CLI in this process: any exception escaping ``main`` fails the test as it stands."""
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    assert code in allowed, (argv, code, out[-2000:], err[-2000:])
    if code == 2:
        assert err.startswith("error: ") or "usage:" in err, (argv, err)
    return code, out, err


def _no_absurd_number_in_text(out: str):
    for word in re.findall(r"[-+]?(?:\d+\.?\d*(?:e[-+]?\d+)?|nan|inf)", out, flags=re.I):
        value = float(word)
        assert math.isfinite(value) and abs(value) < ABSURD, (word, out[-2000:])


# ----------------------------------------------------------------------------------------------
# properties


@PROPERTY
@given(data=file_bytes(THESIS))
def test_any_problem_file_gives_a_documented_exit(data, tmp_path_factory, capsys):
    _evaluates_or_says_why(_write(tmp_path_factory.mktemp("p"), "problem.toml", data), capsys)


def _evaluates_or_says_why(path, capsys):
    """``evaluate --json`` on a problem file: exit 0 with valid numbers, 1 with the cause and no
    performance, or 2 (bad input) with a message; never another code or a traceback."""
    code, out, _ = run(["evaluate", path, "--json"], capsys, allowed=(0, 1, 2))
    if code in (0, 1):
        result = json.loads(out)
        assert result["converged"] is (code == 0)
        for value in _numbers({"f": result["design_factors"], "p": result["performance"]}):
            assert math.isfinite(value) and abs(value) < ABSURD, result
        if code == 1:
            assert result["error"] and all(v is None for v in result["performance"].values())


@PROPERTY
@given(data=file_bytes(TARGETS))
def test_any_targets_file_gives_a_documented_exit(data, tmp_path_factory, capsys):
    tmp = tmp_path_factory.mktemp("t")
    path = _write(tmp, "targets.toml", data)
    code, out, _ = run(["inverse", "--targets", path, "--starts", "1", "--out", tmp / "out"], capsys)
    if code in (0, 1, 3):
        report = json.loads((tmp / "out" / "inverse.json").read_text())
        if report["status"] != "failed":
            for value in _numbers(report["achieved"]):
                assert math.isfinite(value) and abs(value) < ABSURD, report["achieved"]


@PROPERTY_NEW
@given(data=tir_text())
def test_any_tyre_file_gives_a_documented_exit(data, tmp_path_factory, capsys):
    tmp = tmp_path_factory.mktemp("tir")
    path = _write(tmp, "tyre.tir", data)
    code, out, err = run(["tyre", path, "--fz", "2000,4000", "--slip=-10:10:5", "--camber=0,3",
                          "--out", tmp / "o"], capsys, allowed=(0, 1, 2))  # fmt: skip
    assert "\x1b" not in err and "\x00" not in err  # bytes of the file are shown escaped
    if code == 0:
        import pandas as pd

        df = pd.read_csv(tmp / "o" / "tyre.csv")
        for value in df[["fy_N", "mz_Nm"]].to_numpy().ravel():
            assert math.isfinite(value) and abs(value) < ABSURD, df
    else:
        assert not (tmp / "o" / "tyre.csv").exists()


@PROPERTY_NEW
@given(data=file_bytes(DW))
def test_any_double_wishbone_file_gives_a_documented_exit(data, tmp_path_factory, capsys):
    _evaluates_or_says_why(_write(tmp_path_factory.mktemp("dw"), "problem.toml", data), capsys)


@PROPERTY_NEW
@given(
    doc=tolerances_doc(), problem=st.sampled_from([None, ROOT / "problems" / "lotus_double_wishbone.toml"])
)
def test_any_tolerances_file_gives_a_documented_exit(doc, problem, tmp_path_factory, capsys):
    tmp = tmp_path_factory.mktemp("tol")
    path = _write(tmp, "tolerances.toml", to_toml(doc))
    argv = ["tolerance", *([problem] if problem else []), "--tolerances", path, "--out", tmp / "o"]
    code, _, _ = run(argv, capsys, allowed=(0, 1, 2))
    if code == 0:
        report = json.loads((tmp / "o" / "tolerance.json").read_text())
        for value in _numbers({"n": report["nominal"], "s": report["first_order"]}):
            assert math.isfinite(value) and abs(value) < ABSURD, report["first_order"]


@PROPERTY
@given(doc=targets_doc())
def test_any_targets_document_gives_a_documented_exit(doc, tmp_path_factory, capsys):
    tmp = tmp_path_factory.mktemp("tg")
    path = _write(tmp, "targets.toml", to_toml(doc))
    code, _, _ = run(["inverse", "--targets", path, "--starts", "1", "--out", tmp / "out"], capsys)
    if code in (0, 1, 3):
        report = json.loads((tmp / "out" / "inverse.json").read_text())
        if report["status"] != "failed":
            for value in _numbers(report["achieved"]):
                assert math.isfinite(value) and abs(value) < ABSURD, report["achieved"]


@PROPERTY_API
@given(
    kind=st.sampled_from(["problem", "dw", "tir", "tolerances", "targets"]),
    data=st.data(),
)
def test_the_python_api_raises_problem_error_or_works(kind, data, tmp_path_factory):
    import suspopt

    tmp = tmp_path_factory.mktemp("api")
    if kind == "tir":
        path = _write(tmp, "t.tir", data.draw(tir_text()))
    else:
        base = {"problem": THESIS, "dw": DW, "tolerances": TOLERANCES, "targets": TARGETS}[kind]
        path = _write(tmp, "f.toml", data.draw(file_bytes(base)))
    load = {
        "problem": suspopt.load_problem, "dw": suspopt.load_problem, "tir": suspopt.read_tir,
        "tolerances": suspopt.load_tolerances, "targets": suspopt.load_targets,
    }[kind]  # fmt: skip
    try:
        load(path)
    except suspopt.ProblemError as exc:
        assert str(exc), kind  # any other exception fails the test as it stands


@PROPERTY_NEW
@given(
    argv=st.one_of(
        st.tuples(
            st.just("tolerance"),
            st.sampled_from(["-1", "0", "7", "x", str(2**70)]),
            st.sampled_from(["3", "0", "1", "2", "-3", str(10**7)]),
        ).map(lambda t: [t[0], "--tolerances", ROOT / "problems" / "tolerances_example.toml",
                         "--seed", t[1], "--monte-carlo", t[2]]),
        st.tuples(
            st.sampled_from(["--fz", "--slip", "--camber"]),
            st.sampled_from(["1e30", "-8:8:1", "0:90:1", "-1e9", "1,1,1", "4000,nan", "0:1:0", "[0, 1]"]),
        ).map(lambda t: ["tyre", "PacejkaBook_Defaults", t[0], t[1]]),
        st.sampled_from(["max_rack_force_N,max_rack_force_N", ",", "kpi_deg,,kpi_deg", " "]).map(
            lambda names: ["analyze", ROOT / "problems", f"--responses={names}"]
        ),
    )
)  # fmt: skip
def test_any_seed_count_or_list_option_gives_a_documented_exit(argv, tmp_path_factory, capsys):
    tmp = tmp_path_factory.mktemp("opt")
    code, out, err = run([*argv, "--out", tmp / "o"], capsys)
    if argv[0] == "tyre" and code == 0:
        import pandas as pd

        for value in pd.read_csv(tmp / "o" / "tyre.csv")[["fy_N", "mz_Nm"]].to_numpy().ravel():
            assert math.isfinite(value) and abs(value) < ABSURD


NUMBER_TEXT = st.one_of(
    st.sampled_from(["nan", "inf", "-inf", "-1", "0", "1e9", "abc", "", "1e-300", "3", "-0"]),
    st.integers(-5, 40).map(str),
    st.floats(-1e3, 1e3, allow_nan=False).map(repr),
)
OFFSET = st.builds(
    lambda h, c, v: f"h{h}_d{c}_mm={v}",
    st.integers(0, 9),
    st.sampled_from(["x", "y", "z", "w"]),
    NUMBER_TEXT,
)


@st.composite
def command_line(draw, tmp: Path):
    """A command of suspopt with random options; sizes kept small so that a valid run is quick."""
    command = draw(
        st.sampled_from(
            ["evaluate", "kinematics", "sweep", "inverse", "analyze", "tyre", "tolerance", "bogus"]
        )
    )
    argv = [command]
    if command == "evaluate":
        for _ in range(draw(st.integers(0, 3))):
            argv += ["--offset", draw(OFFSET)]
        argv += draw(st.sampled_from([[], ["--json"], ["--convention", "thesis"], ["--convention", "x"]]))
    elif command == "kinematics":
        argv += [
            "--travel",
            draw(NUMBER_TEXT),
            "--step",
            draw(st.sampled_from(["nan", "0", "-2", "5", "50"])),
        ]
        argv += ["--rack", draw(NUMBER_TEXT), "--out", tmp / "kin"]
    elif command == "sweep":
        design = draw(st.sampled_from(["lhs", "sobol", "factorial", "thesis512", "nope"]))
        argv += ["--design", design, "--quiet", "--out", tmp / "sweep"]
        argv += ["--samples", draw(st.sampled_from(["-1", "0", "3", "8", "x", "1e3"]))]
        argv += ["--levels", draw(st.sampled_from(["-1", "0", "1", "2", "x"]))]
        argv += ["--seed", draw(st.sampled_from(["-1", "0", "7", "x", "1e20"]))]
        argv += ["--range", draw(NUMBER_TEXT)]
        argv += [
            "--factors",
            draw(st.sampled_from(["h3_dx_mm", "h3_dx_mm,h3_dx_mm", "h9_dx_mm", "", "h8_dy_mm,h6_dz_mm"])),
        ]
        argv += ["--chunk-size", draw(st.sampled_from(["0", "-3", "2", "64"]))]
        argv += ["--workers", draw(st.sampled_from(["0", "1", "2", "999"]))]
    elif command == "inverse":
        argv += [
            "--targets",
            draw(st.sampled_from([ROOT / "problems" / "targets_example.toml", tmp, tmp / "none.toml"])),
        ]
        argv += ["--starts", draw(st.sampled_from(["-1", "0", "1", "x"])), "--out", tmp / "inv"]
        argv += ["--seed", draw(st.sampled_from(["-1", "0", "x"]))]
    elif command == "analyze":
        argv += [draw(st.sampled_from([tmp, tmp / "nothing", ROOT / "problems"]))]
        argv += ["--degree", draw(st.sampled_from(["-1", "0", "1", "9", "x"]))]
        names = ["max_rack_force_N,max_rack_force_N", "kpi_deg", ",,", "x", "max_rack_force_N,,kpi_deg"]
        argv += [f"--responses={draw(st.sampled_from(names))}", f"--factors={draw(st.sampled_from(names))}"]
    elif command == "tyre":
        argv += [draw(st.sampled_from(["PacejkaBook_Defaults", ROOT / "problems", tmp / "none.tir"]))]
        argv += [f"--fz={draw(st.sampled_from(['4000', '1e30', '-1', '0', 'x', '2000,4000', 'nan']))}"]
        argv += [f"--slip={draw(st.sampled_from(['-8:8:4', '0', '1:0:1', '95', '[1, 2]', '0:1e9:1e-9']))}"]
        argv += [f"--camber={draw(st.sampled_from(['0', '1e9', '-3,3', '']))}"]
        argv += draw(
            st.sampled_from([[], ["--pressure", "1e-300"], ["--pressure", "200000"], ["--pressure", "x"]])
        )
        argv += ["--out", tmp / "tyre"]
    elif command == "tolerance":
        argv += ["--tolerances", draw(st.sampled_from([ROOT / "problems" / "tolerances_example.toml", tmp]))]
        argv += ["--seed", draw(st.sampled_from(["-1", "0", "x", "1e20"]))]
        argv += ["--monte-carlo", draw(st.sampled_from(["-1", "0", "1", "3", "x"]))]
        argv += ["--out", tmp / "tol"]
    return argv


@PROPERTY
@given(data=st.data())
def test_any_command_line_gives_a_documented_exit(data, tmp_path_factory, capsys):
    tmp = tmp_path_factory.mktemp("c")
    argv = data.draw(command_line(tmp))
    code, out, _ = run(argv, capsys)
    if code in (0, 1) and argv[0] == "evaluate" and "--json" in argv:
        result = json.loads(out)
        for value in _numbers({"f": result["design_factors"], "p": result["performance"]}):
            assert math.isfinite(value) and abs(value) < ABSURD
    elif code in (0, 1) and argv[0] == "evaluate":
        _no_absurd_number_in_text(out.split("\n", 1)[1])  # the first line names the source file


def test_the_toml_writer_round_trips():
    # the generator is only as good as its TOML: the unmutated documents must read back equal
    for doc in (THESIS, TARGETS, DW, TOLERANCES):
        assert tomllib.loads(to_toml(doc)) == doc


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_the_writer_emits_non_finite_floats_as_toml_does(value):
    back = tomllib.loads(to_toml({"t": {"v": value}}))["t"]["v"]
    assert (math.isnan(back) and math.isnan(value)) or back == value
