"""Regression tests of issue 18's input classes: bad input is refused with exit 2 and a message
that names the file or option and the key (never a traceback, never an absurd number written as a
result), messages in the user's words, and the small conveniences of the tyre and inverse output."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from suspopt.cli import main
from suspopt.errors import ProblemError
from suspopt.tyres.tir import read_tir

ROOT = Path(__file__).resolve().parents[1]
BOOK = ROOT / "suspopt" / "data" / "tyres" / "PacejkaBook_Defaults.tir"


def _set(text: str, key: str, value: str) -> str:
    new, n = re.subn(rf"(?m)^{key}(\s*)=.*$", rf"{key}\1= {value}", text)
    assert n == 1, key
    return new


def _tir(tmp_path, key, value, name="t.tir") -> Path:
    path = tmp_path / name
    path.write_text(_set(BOOK.read_text(), key, value))
    return path


def _line(path: Path, key: str) -> int:
    for i, line in enumerate(path.read_text().splitlines(), start=1):
        if re.match(rf"{key}\s*=", line):
            return i
    raise AssertionError(key)


# --- class 1 and 2: .tir values that divide or are no tyre's ------------------------------------


@pytest.mark.parametrize(
    ("key", "value", "words"),
    [
        ("LFZO", "0", "a scaling factor must lie in 0.05..10"),  # divides: ZeroDivisionError before
        ("LMUY", "0", "a scaling factor must lie in 0.05..10"),
        ("LKY", "-3", "a scaling factor must lie in 0..10"),
        ("INFLPRES", "1e-300", "outside the plausible range 10000..1e+07 Pa"),
        ("NOMPRES", "220", "PRESSURE = 'kpa'"),  # kPa written without [UNITS]
        ("UNLOADED_RADIUS", "1e6", "outside the plausible range 0.05..2 m"),  # gave 1e24 N
        ("FNOMIN", "1e-3", "outside the plausible range 50..200000 N"),  # was blamed on the mechanism
        ("LONGVL", "1e9", "outside the plausible range 0.1..150 m/s"),
        ("FZMAX", "50", "must be below FZMAX"),  # FZMIN = 100 above it
        ("PKY1", "-1e9", "implausibly large for a Magic Formula coefficient"),
    ],
)
def test_an_implausible_tir_value_is_refused_naming_line_and_key(tmp_path, key, value, words):
    path = _tir(tmp_path, key, value)
    with pytest.raises(ProblemError) as err:
        read_tir(path)
    msg = str(err.value)
    named = "FZMIN" if key == "FZMAX" else key
    assert msg.startswith(f"{path}: line {_line(path, named)}: {named} = "), msg
    assert words in msg, msg


def test_a_quoted_coefficient_is_named_as_not_a_number_not_missing(tmp_path):
    path = _tir(tmp_path, "PCY1", "'1.3'")
    with pytest.raises(ProblemError) as err:
        read_tir(path)
    msg = str(err.value)
    assert "missing" not in msg
    assert f"line {_line(path, 'PCY1')}: PCY1 = '1.3' in [LATERAL_COEFFICIENTS]: a quoted string" in msg


def test_binary_bytes_of_a_tir_are_shown_escaped(tmp_path, capsys):
    path = tmp_path / "bin.tir"
    path.write_bytes(b"[MODEL]\nFITTYP = 61\x00\x1b[2J\x07\n")
    assert main(["tyre", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "\x1b" not in err and "\x00" not in err and "\x07" not in err
    assert "\\x1b" in err


# --- the tyre command ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("option", "words"),
    [
        ("--fz=1e30", "--fz: 1e+30 N is beyond the plausible 40000 N (10 x the file's FNOMIN = 4000 N)"),
        ("--camber=1e9", "--camber: 1e+09 deg is outside the plausible range +-45 deg"),
        ("--slip=0,95", "--slip: 95 deg is outside the plausible range +-89 deg"),
        ("--pressure=1e-300", "--pressure: 1e-300 Pa is outside the plausible range 10000..1e+07 Pa"),
    ],
)
def test_the_tyre_command_refuses_implausible_operating_points(tmp_path, capsys, option, words):
    assert main(["tyre", str(BOOK), option, "--out", str(tmp_path)]) == 2
    assert words in capsys.readouterr().err
    assert not (tmp_path / "tyre.csv").exists()


@pytest.mark.parametrize("name", ["PacejkaBook_Defaults.tir", "PacejkaBook_Defaults"])
def test_the_tyre_command_takes_a_shipped_tyre_by_name(tmp_path, capsys, monkeypatch, name):
    monkeypatch.chdir(tmp_path)  # nothing of that name here: found among suspopt's tyres
    assert main(["tyre", name, "--fz", "4000", "--slip=0", "--out", "o"]) == 0
    assert (tmp_path / "o" / "tyre.csv").exists()


def test_an_absolute_tyre_path_never_falls_back_to_a_shipped_tyre(tmp_path, capsys):
    absent = tmp_path / "PacejkaBook_Defaults.tir"
    assert main(["tyre", str(absent), "--out", str(tmp_path / "o")]) == 2
    assert capsys.readouterr().err == f"error: {absent}: no such file (an absolute path is used as it is)\n"


def test_a_tyre_giving_no_plausible_force_is_reported_failed_not_written(tmp_path, capsys):
    # PVY1 = 10 passes the coefficient limit, but at Fz = FNOMIN (dfz = 0) the vertical shift
    # alone is SVy = Fz PVY1 = 10 Fz (4.E29), and |Fy0 - SVy| <= Dy = Fz PDY1 = Fz: |Fy| >= 9 Fz at
    # every slip, above any tyre's friction
    path = _tir(tmp_path, "PVY1", "10")
    assert main(["tyre", str(path), "--fz", "4000", "--out", str(tmp_path / "o")]) == 1
    out = capsys.readouterr().out
    assert out.startswith("FAILED: t.tir: ") and "nothing written" in out
    assert not (tmp_path / "o" / "tyre.csv").exists()


# --- class 1: targets, tolerances and the options that take a seed, a count or a list ---------


F = "max_rack_force_N"


def _targets(tmp_path, text: str) -> Path:
    path = tmp_path / "targets.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    ("text", "words"),
    [
        # min == max reached IPOPT as a CasADi RuntimeError (LBG > UBG after the range margin)
        (f"[targets]\n{F} = {{min = 1900, max = 1900}}\n", f"targets.{F}: min = 1900 and max = 1900 leave"),
        (f"[targets]\n{F} = {{min = 1900, max = 1900.0000001}}\n", "to hit one value give {value = 1900}"),
        (f"[targets]\n{F} = 1900\n[constraints]\nkpi_deg = {{min = 13, max = 13}}\n",
         "constraints.kpi_deg: min = 13 and max = 13 leave no room"),
        (f"[targets]\n{F} = 1e300\n", f"targets.{F}: 1e+300 N is beyond the plausible"),
        ("[targets]\nkpi_deg = {min = 400}\n", "targets.kpi_deg.min: 400 deg is beyond the plausible +-90"),
        (f"[targets]\n{F} = {{value = 1900, weight = 1e300}}\n", "weight: must be <= 1e+06"),
        (f"[targets]\n{F} = {{min = 1800, sigmas = 1e6}}\n", "sigmas: at most 10 standard deviations"),
        (f"[targets]\n{F} = {{value = 1900, sigma_max = 1e9}}\n", "sigma_max: 1e+09 N is beyond"),
    ],
)  # fmt: skip
def test_a_targets_file_that_ipopt_cannot_take_is_bad_input(tmp_path, capsys, text, words):
    path = _targets(tmp_path, text)
    code = main(["inverse", "--targets", str(path), "--starts", "1", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.startswith(f"error: {path}: ") and words in err, err
    assert not (tmp_path / "o").exists()


TOLERANCES = ROOT / "problems" / "tolerances_example.toml"


def test_a_negative_seed_is_named_by_its_option(tmp_path, capsys):
    args = ["tolerance", "--tolerances", str(TOLERANCES), "--monte-carlo", "4", "--out", str(tmp_path)]
    assert main([*args, "--seed", "-1"]) == 2
    assert capsys.readouterr().err == "error: --seed: must be an integer >= 0, got -1\n"


def test_a_negative_seed_in_python_is_a_problem_error(problem):
    from suspopt.studies.tolerance import tolerance

    with pytest.raises(ProblemError, match=r"^seed: must be an integer >= 0, got -1$"):
        tolerance(problem, 0.5, monte_carlo=4, seed=-1)


@pytest.mark.parametrize("sigma", [1e6, 50.5])  # 1 km gave sigma(castor) = 123,332 deg
def test_a_sigma_that_is_no_tolerance_is_refused(tmp_path, capsys, sigma):
    path = tmp_path / "t.toml"
    path.write_text(f"[tolerances]\ndefault_sigma_mm = 0.5\nh3_dz_mm = {sigma!r}\n")
    assert main(["tolerance", "--tolerances", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {path}: tolerances.h3_dz_mm: {sigma:g} mm is no manufacturing tolerance")


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--responses", f"{F},{F}"], f"--responses: {F} is named twice"),
        (["--factors", "kpi_deg,castor_deg,kpi_deg"], "--factors: kpi_deg is named twice"),
        (["--responses=,,"], "--responses: no names given"),
        (["--responses", "max_rack_force_N,,kpi_deg"], "--responses: an empty name in"),
        (["--responses", "kpi_deg", "--factors", "kpi_deg"], "--responses, --factors: kpi_deg is in both"),
    ],
)
def test_names_of_analyze_are_each_given_once(tmp_path, capsys, args, message):
    assert main(["analyze", str(tmp_path), *args]) == 2  # checked before the table is read
    assert capsys.readouterr().err.startswith(f"error: {message}")


def test_the_analysis_in_python_refuses_a_name_twice():
    import pandas as pd

    from suspopt.statistics.analysis import analyze

    with pytest.raises(ProblemError, match="^responses: max_rack_force_N is named twice"):
        analyze(pd.DataFrame(), responses=["max_rack_force_N", "max_rack_force_N"])


# --- class 6: messages in the user's words --------------------------------------------------------

DW = ROOT / "problems" / "lotus_double_wishbone.toml"


def test_a_misspelt_option_gets_the_closest_real_one(capsys):
    assert main(["sweep", "--sampels", "3"]) == 2
    err = capsys.readouterr().err
    assert "unrecognized arguments: --sampels; --sampels: did you mean --samples?" in err


def test_a_negative_value_taken_for_an_option_gets_the_equals_spelling(capsys):
    assert main(["tyre", str(BOOK), "--slip", "-8:8:1"]) == 2
    err = capsys.readouterr().err
    assert "argument --slip: expected one argument" in err and "e.g. --slip=-8:8:1" in err


def test_every_option_has_help_with_its_default_and_no_markup():
    import argparse

    from suspopt.cli import build_parser

    top = build_parser()
    assert "``" not in top.format_help()
    sub = next(a for a in top._actions if isinstance(a, argparse._SubParsersAction))
    for name, parser in sub.choices.items():
        text = parser.format_help()
        assert "``" not in text, name
        for action in parser._actions:
            if action.dest == "help":
                continue
            assert action.help, (name, action.dest)
            shown = parser._get_formatter()._get_help_string(action) % vars(action)
            if action.option_strings and action.default is not None and action.default is not False:
                assert "default" in shown, (name, action.option_strings, shown)


def test_a_double_wishbone_without_its_type_is_told_which_type_it_is(tmp_path, capsys):
    text = DW.read_text()
    text = re.sub(r"(?m)^\[suspension\]\n(#.*\n)*type\s*=.*\n", "", text)
    assert "[suspension]" not in text and 'type = "double_wishbone"' not in text
    path = tmp_path / "dw.toml"
    path.write_text(text)
    assert main(["evaluate", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {path}: hardpoints: these are the points of a double wishbone")
    assert 'add [suspension] type = "double_wishbone"' in err


@pytest.mark.parametrize(
    ("argv", "start"),
    [
        (["evaluate", str(DW), "--offset", "h3_dz_mm=1"], "error: --offset: h3_dz_mm moves h3, a point of a"),
        (["evaluate", "--offset", "h33_dz_mm=1"], "error: --offset h33_dz_mm: not an offset name"),
        (["evaluate", "--offset", "h3_dz_mm=1e9"], "error: hardpoints.h3[z]: must be <= 10000, got 1e+09"),
        (["tolerance", "--tolerances", str(TOLERANCES), "--monte-carlo", "4", "--scheduler", "nowhere"],
         "error: --scheduler: "),
        (["sweep", "--factors", "", "--quiet"], "error: --factors: no names given"),
        (["sweep", "--range", "1e9", "--quiet"], "error: --range: +-1e+09 mm is beyond +-50 mm"),
        (["pareto", "--objectives", "max_rack_force_N:min,kpi_deg:max", "--cloud", "99999999"],
         "error: --cloud: must be an integer in 0..100000"),
        (["inverse", "--targets", str(ROOT / "problems" / "targets_example.toml"), "--starts", "99999999"],
         "error: --starts: must be an integer in 1..1000"),
    ],
)  # fmt: skip
def test_command_line_messages_name_the_option_not_the_library_keyword(tmp_path, capsys, argv, start):
    out = [] if argv[0] == "evaluate" else ["--out", str(tmp_path / "o")]
    assert main([*argv, *out]) == 2
    err = capsys.readouterr().err
    assert err.startswith(start), err
    if "1e9" in argv[-1]:
        assert "(the problem moved by --offset h3_dz_mm=1e+09)" in err


def test_control_characters_from_a_file_are_shown_escaped(tmp_path, capsys):
    text = (ROOT / "problems" / "thesis_mcpherson.toml").read_text()
    path = tmp_path / "p.toml"
    path.write_text(text.replace("[vehicle]\n", '[vehicle]\n"\\u001b[2Jbad\\u0007" = 1\n', 1))
    assert main(["evaluate", str(path)]) == 2
    err = capsys.readouterr().err
    assert "\x1b" not in err and "\x07" not in err and "\\x1b[2Jbad\\x07: unknown key" in err
    named = text.replace('name = "thesis_mcpherson"', 'name = "thesis\\u001b]0;owned\\u0007"', 1)
    assert named != text
    path.write_text(named)
    assert main(["evaluate", str(path)]) == 0
    out = capsys.readouterr().out
    assert "\x1b" not in out and out.startswith("thesis\\x1b]0;owned\\x07  (")


def test_library_warnings_never_reach_stderr_and_studies_still_count_them(monkeypatch, capsys):
    import warnings

    import numpy as np

    import suspopt.cli.evaluate as command

    counted = []

    def run(args):
        np.log(np.zeros(1))  # numpy's RuntimeWarning, as a library inside a command gives it
        with warnings.catch_warnings(record=True) as seen:  # a study that counts its own warnings
            warnings.simplefilter("always")
            np.log(np.zeros(1))
        counted.append(len(seen))
        return 0

    monkeypatch.setattr(command, "run", run)
    with warnings.catch_warnings():
        warnings.simplefilter("always")
        assert main(["evaluate"]) == 0
    assert counted == [1]
    assert capsys.readouterr().err == ""


# --- class 9: inverse output as engineers write ranges --------------------------------------------


@pytest.mark.parametrize(
    ("entry", "text"),
    [
        ({"name": "max_rack_force_N", "target": 1900.0}, "1900 N"),
        ({"name": "on_centre_rate_N_per_deg", "min": 700.0, "max": None}, ">= 700 N/deg"),
        ({"name": "kpi_deg", "min": None, "max": 13.5}, "<= 13.5 deg"),
        ({"name": "kpi_deg", "min": 12.5, "max": 13.5, "sigmas": 3.0}, "12.5..13.5 deg +-3 sigma"),
        ({"name": "max_rack_force_N", "min": None, "max": None, "sigma_max": 20.0}, "any, sigma <= 20 N"),
    ],
)
def test_inverse_prints_ranges_as_engineers_write_them(entry, text):
    from suspopt.cli.inverse import wanted

    assert wanted(entry) == text
    assert "None" not in wanted(entry) and "[" not in wanted(entry)
