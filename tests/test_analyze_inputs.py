"""Bad input to ``analyze``: one clear message naming the option, file, column and row; exit 2,
and a bad output directory is found before any computation."""

import numpy as np
import pytest
from analysis_tables import synthetic_table

from suspopt.cli import main
from suspopt.errors import ProblemError
from suspopt.statistics.analysis import analyze


@pytest.fixture
def sweep_dir(tmp_path):
    d = tmp_path / "sw"
    d.mkdir()
    synthetic_table().to_csv(d / "sweep.csv", index=False)
    return d


def run(args, capsys):
    code = main(args)
    return code, capsys.readouterr().err


@pytest.mark.slow  # writes a whole report (its figures take seconds)
def test_a_good_csv_sweep_is_analysed(sweep_dir, capsys):
    code, err = run(["analyze", str(sweep_dir)], capsys)
    assert code == 0, err
    assert (sweep_dir / "analysis" / "report.html").exists()


@pytest.mark.parametrize("degree", [0, -1, 5])
def test_degree_out_of_range(sweep_dir, capsys, degree):
    code, err = run(["analyze", str(sweep_dir), "--degree", str(degree)], capsys)
    assert (code, err) == (2, f"error: --degree: must be in 1..4, got {degree}\n")
    assert not (sweep_dir / "analysis").exists()  # refused before anything was written


@pytest.mark.parametrize("degree", [0, 5, 2.0, True, "3"])
def test_degree_in_the_library_vocabulary(degree):
    with pytest.raises(ProblemError) as err:
        analyze(synthetic_table(), degree=degree)
    assert str(err.value) == f"degree must be in 1..4, got {degree!r}"


def test_corrupted_parquet(tmp_path, capsys):
    d = tmp_path / "sw"
    d.mkdir()
    (d / "sweep.parquet").write_bytes(b"PAR1 this is not a parquet file")
    code, err = run(["analyze", str(d)], capsys)
    assert code == 2
    assert err.startswith(f"error: {d / 'sweep.parquet'}: not a readable Parquet table (")
    assert err.count("\n") == 1  # one line, no traceback


def test_unreadable_csv(tmp_path, capsys):
    d = tmp_path / "sw"
    d.mkdir()
    (d / "sweep.csv").write_bytes(b"\xff\xfe\x00garbage\x00\n\x81")
    code, err = run(["analyze", str(d)], capsys)
    assert code == 2 and err.startswith(f"error: {d / 'sweep.csv'}: ")


def _csv_with(sweep_dir, column, config_id, text):
    lines = (sweep_dir / "sweep.csv").read_text().splitlines()
    head = lines[0].split(",")
    cells = lines[1 + config_id].split(",")
    assert int(cells[head.index("config_id")]) == config_id
    cells[head.index(column)] = text
    lines[1 + config_id] = ",".join(cells)
    (sweep_dir / "sweep.csv").write_text("\n".join(lines) + "\n")


@pytest.mark.parametrize(
    ("column", "text", "what"),
    [
        ("castor_deg", "abc", "'abc' is not a number"),
        ("castor_deg", "", "is empty (NaN) in a converged row"),
        ("max_rack_force_N", "nan", "is empty (NaN) in a converged row"),
        ("drop_rate_N_per_deg", "inf", "inf is not a finite number"),
        ("h3_dx_mm", "ten", "'ten' is not a number"),
        ("converged", "maybe", "'maybe' is not true or false"),
    ],
)
def test_bad_cells_name_file_column_and_row(sweep_dir, capsys, column, text, what):
    _csv_with(sweep_dir, column, 17, text)
    code, err = run(["analyze", str(sweep_dir)], capsys)
    assert (code, err) == (2, f"error: {sweep_dir / 'sweep.csv'}: column {column}, config_id 17: {what}\n")


def test_failed_rows_may_have_empty_performance(sweep_dir, capsys):
    df = synthetic_table()
    df.loc[[3, 8], "converged"] = False
    df.loc[[3, 8], "max_rack_force_N"] = np.nan
    df.loc[3, "castor_deg"] = np.nan
    df.to_csv(sweep_dir / "sweep.csv", index=False)
    code, err = run(["analyze", str(sweep_dir)], capsys)
    assert code == 0, err
    assert "2 left out because their evaluation failed" in (sweep_dir / "analysis" / "report.md").read_text()


def test_out_is_a_file(sweep_dir, tmp_path, capsys):
    f = tmp_path / "a_file"
    f.write_text("x")
    code, err = run(["analyze", str(sweep_dir), "--out", str(f)], capsys)
    assert (code, err) == (2, f"error: --out: {f} is a file, not a directory\n")


def test_out_cannot_be_created(sweep_dir, tmp_path, capsys):
    f = tmp_path / "a_file"
    f.write_text("x")
    (sweep_dir / "sweep.csv").write_text("broken")  # the out check comes first
    code, err = run(["analyze", str(sweep_dir), "--out", str(f / "sub")], capsys)
    assert (code, err) == (2, f"error: --out: cannot create the directory {f / 'sub'} (Not a directory)\n")


def test_default_out_is_a_file(sweep_dir, capsys):
    (sweep_dir / "analysis").write_text("x")
    code, err = run(["analyze", str(sweep_dir)], capsys)
    assert (code, err) == (2, f"error: --out: {sweep_dir / 'analysis'} is a file, not a directory\n")


def test_with_model_needs_problem_toml(sweep_dir, capsys):
    code, err = run(["analyze", str(sweep_dir), "--with-model"], capsys)
    assert (code, err) == (
        2,
        f"error: {sweep_dir}: no problem.toml, the sweep's problem that --with-model runs the model on\n",
    )


def test_unknown_column_names_the_file(sweep_dir, capsys):
    code, err = run(["analyze", str(sweep_dir), "--responses", "max_rack_force"], capsys)
    assert (code, err) == (
        2,
        f"error: {sweep_dir / 'sweep.csv'}: max_rack_force: not a column of the sweep table\n",
    )
