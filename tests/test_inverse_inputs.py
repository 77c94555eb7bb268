"""Inverse design inputs: every bad targets file or option is one exit-2 message naming the key."""

import importlib
import os
from pathlib import Path

import pytest

from suspopt.cli import main
from suspopt.errors import ProblemError
from suspopt.studies.optimise.targets import load_targets, targets_from_dict

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "problems" / "targets_example.toml"


def _run(capsys, *argv):
    code = main(["inverse", *argv])
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return code, err


@pytest.mark.parametrize(
    "text,message",
    [
        ("targets = 5\n",
         "targets: expected a table [targets] of quantities and their targets, got the number 5"),
        ('[targets]\nkpi_deg = 13\n[constraints]\n', None),
        ('constraints = "kpi"\n[targets]\nkpi_deg = 13\n',
         "constraints: expected a table [constraints] of quantities and their ranges, got the string 'kpi'"),
        ("design_space = [1, 2]\n[targets]\nkpi_deg = 13\n",
         "design_space: expected a table [design_space] of offsets and their [low, high] in mm, "
         "got an array"),
        ("[targets]\nmax_rack_forse_N = 1900\n",
         "targets.max_rack_forse_N: no such quantity; did you mean 'max_rack_force_N'?"),
        ("[target]\nmax_rack_force_N = 1900\n", "target: unknown table (expected targets, constraints, "
         "design_space); did you mean 'targets'?"),
        ("[targets]\nkpi_deg = {mni = 12}\n",
         "targets.kpi_deg: unknown key 'mni' (expected value, weight, min, max); did you mean 'min'?"),
        ("[targets]\nkpi_deg = {value = 13, wieght = 2}\n",
         "targets.kpi_deg: a value target takes only value and weight, not 'wieght'; did you mean 'weight'?"),
        ("[targets]\nkpi_deg = {min = 12, weight = 2}\n",
         "targets.kpi_deg.weight: a range is a hard constraint and takes no weight"),
        ("[targets]\nkpi_deg = 13\n[design_space]\nh3_dz_m = [-5, 5]\n",
         "design_space.h3_dz_m: not an offset name (hN_dx_mm, hN_dy_mm, hN_dz_mm); did you mean 'h3_dz_mm'?"),
        ("[targets]\nkpi_deg = 13\n[constraints]\ncastor_deg = {max = 4, mni = 2}\n",
         "constraints.castor_deg: unknown key 'mni' (expected min, max); did you mean 'min'?"),
        ("[targets]\nkpi_deg = nan\n", "targets.kpi_deg: must be a finite number, got nan"),
        ("[targets\n", "not valid TOML"),
    ],
)  # fmt: skip
def test_bad_targets_file_names_file_and_key(tmp_path, capsys, text, message):
    path = tmp_path / "t.toml"
    path.write_text(text)
    if message is None:  # an empty [constraints] table is fine
        assert load_targets(path).constraints == ()
        return
    with pytest.raises(ProblemError) as err:
        load_targets(path)
    assert str(err.value).startswith(f"{path}: {message}")
    code, stderr = _run(capsys, "--targets", str(path), "--out", str(tmp_path / "o"))
    assert code == 2
    assert stderr.startswith(f"error: {path}: {message}") and stderr.count("\n") == 1


def test_targets_file_that_is_not_utf8(tmp_path, capsys):
    path = tmp_path / "t.toml"
    path.write_bytes("[targets]\n# Lenkkr\u00e4fte\nkpi_deg = 13\n".encode("latin-1"))
    code, err = _run(capsys, "--targets", str(path), "--out", str(tmp_path / "o"))
    assert code == 2
    assert err == f"error: {path}: not a UTF-8 text file (byte 18)\n"


def test_targets_file_that_is_a_folder_or_missing(tmp_path, capsys):
    code, err = _run(capsys, "--targets", str(tmp_path), "--out", str(tmp_path / "o"))
    assert (code, err) == (2, f"error: {tmp_path}: is a folder, not a targets file\n")
    code, err = _run(capsys, "--targets", str(tmp_path / "none.toml"), "--out", str(tmp_path / "o"))
    assert (code, err) == (2, f"error: {tmp_path / 'none.toml'}: no such file\n")


def test_range_weight_in_memory():
    with pytest.raises(ProblemError, match=r"^t\.toml: targets\.kpi_deg\.weight: a range is a hard"):
        targets_from_dict({"targets": {"kpi_deg": {"min": 12, "max": 14, "weight": 3}}}, "t.toml")


@pytest.fixture
def no_computation(monkeypatch):
    """Fail the test if the inverse design is started."""

    def refuse(*args, **kwargs):
        raise AssertionError("the computation started before the options were checked")

    # the package exports the function under the module's name: patch the module itself
    monkeypatch.setattr(importlib.import_module("suspopt.studies.optimise.inverse"), "inverse", refuse)


def test_starts_zero_is_exit_2(tmp_path, capsys, no_computation):
    code, err = _run(capsys, "--targets", str(EXAMPLE), "--starts", "0", "--out", str(tmp_path / "o"))
    assert (code, err) == (2, "error: --starts: must be an integer in 1..1000, got 0\n")


def test_out_that_is_a_file_is_exit_2_before_computing(tmp_path, capsys, no_computation):
    f = tmp_path / "f"
    f.write_text("x")
    code, err = _run(capsys, "--targets", str(EXAMPLE), "--out", str(f))
    assert (code, err) == (2, f"error: --out: {f} is a file, not a directory\n")
    code, err = _run(capsys, "--targets", str(EXAMPLE), "--out", str(f / "sub"))
    assert (code, err) == (2, f"error: --out: cannot create the directory {f / 'sub'} (Not a directory)\n")
    assert f.read_text() == "x"


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0, reason="root writes anywhere")
def test_out_that_is_not_writable_is_exit_2(tmp_path, capsys, no_computation):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        code, err = _run(capsys, "--targets", str(EXAMPLE), "--out", str(locked / "o"))
    finally:
        locked.chmod(0o700)
    want = f"error: --out: cannot create the directory {locked / 'o'} (Permission denied)\n"
    assert (code, err) == (2, want)
