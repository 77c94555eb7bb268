"""Sweeps under abuse: failed curves, interrupts at any moment, stale and foreign files, bad options."""

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

import suspopt.studies.sweep.local as local_module
import suspopt.studies.sweep.outputs as outputs_module
import suspopt.studies.sweep.store as store_module
from suspopt.cli import main
from suspopt.errors import ProblemError, SweepInterrupted
from suspopt.studies.sweep.run import sweep

ROOT = Path(__file__).resolve().parents[1]
SMALL = dict(design="lhs", samples=24, range_mm=15, seed=1, chunk_size=8)  # three chunks


def _counting(monkeypatch):
    """Count the chunks evaluated from now on."""
    calls = []
    real = local_module.evaluate_chunk
    monkeypatch.setattr(local_module, "evaluate_chunk", lambda *a, **k: calls.append(1) or real(*a, **k))
    return calls


# ----------------------------------------------------------------------------------------------
# item 1: failed configurations in curves and figures


def test_failed_configurations_are_flagged_in_the_curves(tmp_path, problem, monkeypatch):
    # the reproduction: +-300 mm on four offsets breaks some geometries
    import suspopt.figures.curves as plots  # _figures imports it when it runs: patched where it lives

    captured = {}

    real = plots.sweep_figures

    def capture(**job):
        captured.update(job)
        return real(**job)

    monkeypatch.setattr(plots, "sweep_figures", capture)
    rows = sweep(problem, "lhs", samples=200, range_mm=300, factors="h3_dz_mm,h4_dy_mm,h8_dy_mm,h6_dx_mm",
                 out=tmp_path)  # fmt: skip
    curves = pd.read_parquet(tmp_path / "curves.parquet")
    n_ay = len(problem.ay_grid_mps2)
    assert len(curves) == 200 * n_ay and curves["converged"].dtype == bool
    failed = rows.index[~rows["converged"]]
    assert 0 < len(failed) < 200  # the reproduction must produce failures, or it tests nothing
    of_failed = curves["config_id"].isin(failed)
    assert not curves.loc[of_failed, "converged"].any()  # every point of a failed configuration
    values = curves[["slip_deg", "rack_force_N", "travel_inner_mm", "travel_outer_mm"]]
    assert not curves.loc[values.isna().any(axis=1), "converged"].any()  # NaN only where flagged
    good = curves[curves["converged"]]
    assert len(good) == (len(rows) - len(failed)) * n_ay
    assert np.isfinite(good[values.columns]).all().all()
    assert good["rack_force_N"].abs().max() < 1e5  # a sane rack force [N]
    # rows and curves agree: the located maximum is at least every grid point of its curve
    grid_max = good.groupby("config_id")["rack_force_N"].max()
    table_max = rows.loc[grid_max.index, "max_rack_force_N"].astype(float)
    assert (table_max >= grid_max - 1e-6 * grid_max.abs()).all()
    # the figures show the converged configurations only and say how many were left out
    shown = good.pivot(index="config_id", columns="ay_mps2", values="rack_force_N").to_numpy()
    np.testing.assert_array_equal(captured["force"], shown)
    converged = rows[rows["converged"]]
    np.testing.assert_array_equal(captured["castor_deg"], converged["castor_deg"].to_numpy(float))
    assert f"{len(failed)} of 200 failed, left out" in captured["note"]


# ----------------------------------------------------------------------------------------------
# item 4: interrupts


def test_a_signal_inside_a_chunk_waits_for_the_chunk(tmp_path, problem, monkeypatch):
    whole = sweep(problem, out=tmp_path / "whole", **SMALL)
    before = signal.getsignal(signal.SIGINT)
    real = local_module.evaluate_chunk
    calls = []

    def signalling(*a, **k):
        calls.append(1)
        if len(calls) == 2:  # arrives while chunk 1 is being computed
            os.kill(os.getpid(), signal.SIGINT)
        return real(*a, **k)

    monkeypatch.setattr(local_module, "evaluate_chunk", signalling)
    with pytest.raises(SweepInterrupted) as info:
        sweep(problem, out=tmp_path / "cut", **SMALL)
    assert info.value.signum == signal.SIGINT and isinstance(info.value, KeyboardInterrupt)
    assert signal.getsignal(signal.SIGINT) is before  # the caller's handler is back
    chunks = tmp_path / "cut" / "chunks"
    assert sorted(p.name for p in chunks.iterdir()) == [
        "curves_00000.parquet", "curves_00001.parquet", "rows_00000.parquet", "rows_00001.parquet",
    ]  # fmt: skip
    assert len(calls) == 2  # the chunk in flight was finished and written, no further one begun
    monkeypatch.setattr(local_module, "evaluate_chunk", real)
    calls = _counting(monkeypatch)
    pd.testing.assert_frame_equal(sweep(problem, out=tmp_path / "cut", resume=True, **SMALL), whole)
    assert len(calls) == 1


def test_an_ignored_signal_stays_ignored(tmp_path, problem, monkeypatch):
    real = local_module.evaluate_chunk

    def signalling(*a, **k):
        os.kill(os.getpid(), signal.SIGTERM)
        return real(*a, **k)

    monkeypatch.setattr(local_module, "evaluate_chunk", signalling)
    before = signal.signal(signal.SIGTERM, signal.SIG_IGN)  # as under nohup-like launchers
    try:
        assert len(sweep(problem, out=tmp_path, **SMALL)) == 24
        assert signal.getsignal(signal.SIGTERM) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGTERM, before)


def test_a_signal_while_finishing_leaves_a_resumable_sweep(tmp_path, problem, monkeypatch):
    whole = sweep(problem, out=tmp_path / "whole", **SMALL)
    real = outputs_module.draw_figures

    def signalling(*args):
        os.kill(os.getpid(), signal.SIGTERM)
        return real(*args)

    monkeypatch.setattr(outputs_module, "draw_figures", signalling)
    with pytest.raises(SweepInterrupted) as info:
        sweep(problem, out=tmp_path / "cut", **SMALL)
    assert info.value.signum == signal.SIGTERM
    assert not (tmp_path / "cut" / "manifest.json").exists()  # not a finished sweep
    monkeypatch.setattr(outputs_module, "draw_figures", real)
    calls = _counting(monkeypatch)
    pd.testing.assert_frame_equal(sweep(problem, out=tmp_path / "cut", resume=True, **SMALL), whole)
    assert len(calls) == 0 and (tmp_path / "cut" / "manifest.json").exists()


def _stamp(path: Path):
    """Identity of a file's current version (os.replace gives a new inode, a rewrite a new mtime)."""
    try:
        st = path.stat()
    except FileNotFoundError:
        return None
    return st.st_ino, st.st_mtime_ns


def _happened(after, marks, before, rows_before) -> bool:
    """Has this run written its plan (started its sweep) and then reached ``after``?"""
    if _stamp(marks["plan"]) in (None, before["plan"]):
        return False
    if after == "chunk":
        return bool(set(marks["plan"].parent.glob("chunks/rows_*.parquet")) - rows_before)
    return _stamp(marks[after]) not in (None, before[after])


@pytest.mark.slow
def test_cli_sweep_interrupted_at_many_moments(tmp_path, problem):
    """12 signals at different moments of runs that resume each other: exit 130 (143) every time.

    Each signal is timed from an event of the run (its plan written, which is when signals start
    being deferred; a new chunk; the table or the first figure written while finishing), so the
    moments hit the same phases on a fast or a slow machine.
    """
    reference = tmp_path / "reference"
    sweep(problem, "thesis512", chunk_size=64, out=reference)  # also warms the compiled graph
    out = tmp_path / "cut"
    chunks = out / "chunks"
    base = [sys.executable, str(ROOT / "cli.py"), "sweep", "--chunk-size", "64", "--out", str(out), "--quiet"]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    INT, TERM = signal.SIGINT, signal.SIGTERM
    marks = {
        "plan": out / "plan.json",
        "table": out / "sweep.parquet",
        "figure": out / "rack_force_vs_ay.png",
    }
    schedule = [  # (resume, after, delay [s], signal)
        (False, "plan", 0.0, INT), (True, "plan", 0.3, INT), (False, "chunk", 0.01, INT),
        (False, "chunk", 0.015, INT), (False, "chunk", 0.02, TERM), (True, "chunk", 0.0, INT),
        (True, "chunk", 0.03, INT), (True, "chunk", 0.06, INT), (True, "table", 0.0, INT),
        (True, "table", 0.05, TERM), (True, "table", 0.15, INT), (True, "figure", 0.0, INT),
    ]  # fmt: skip
    interrupted = 0
    for resume, after, delay, sig in schedule:
        before = {name: _stamp(path) for name, path in marks.items()}
        rows_before = set(chunks.glob("rows_*.parquet")) if resume else set()

        proc = subprocess.Popen([*base, *(["--resume"] if resume else [])], env=env,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE)  # fmt: skip
        deadline = time.time() + 60
        while (
            proc.poll() is None
            and time.time() < deadline
            and not _happened(after, marks, before, rows_before)
        ):
            time.sleep(0.001)
        time.sleep(delay)
        running = proc.poll() is None
        if running:
            proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
        err = err.decode()
        if running or proc.returncode != 0:
            assert proc.returncode == 128 + sig, (resume, after, delay, err[-2000:])
            assert "Traceback" not in err and "interrupted" in err
            interrupted += 1
        # never a half file, never a rows file without its curves
        assert not list(out.rglob("*.tmp"))
        for rows in chunks.glob("rows_*.parquet"):
            assert (chunks / rows.name.replace("rows_", "curves_")).exists()
    assert interrupted >= 10  # nearly every signal arrived while the sweep ran
    done = subprocess.run([*base, "--resume"], env=env, capture_output=True)
    assert done.returncode == 0, done.stderr.decode()[-2000:]
    for name in ("sweep.parquet", "curves.parquet"):
        pd.testing.assert_frame_equal(pd.read_parquet(out / name), pd.read_parquet(reference / name))


# ----------------------------------------------------------------------------------------------
# item 5: stale outputs and resume validation


def test_a_new_sweep_removes_the_previous_sweeps_outputs_only(tmp_path, problem, monkeypatch):
    sweep(problem, out=tmp_path, **SMALL)
    (tmp_path / "analysis").mkdir()
    (tmp_path / "analysis" / "report.md").write_text("report of the old sweep")
    (tmp_path / "notes.txt").write_text("the user's own file")
    old_files = json.loads((tmp_path / "manifest.json").read_text())["files"]
    assert len(old_files) == 6
    real = local_module.evaluate_chunk
    calls = []

    def stop_in_second(*a, **k):
        if calls:
            raise KeyboardInterrupt
        calls.append(1)
        return real(*a, **k)

    monkeypatch.setattr(local_module, "evaluate_chunk", stop_in_second)
    with pytest.raises(KeyboardInterrupt):
        sweep(problem, out=tmp_path, **{**SMALL, "seed": 2})
    left = sorted(p.name for p in tmp_path.iterdir())
    assert left == ["analysis", "chunks", "notes.txt", "plan.json"]  # the analysis is not the sweep's
    assert (tmp_path / "analysis" / "report.md").read_text() == "report of the old sweep"
    assert json.loads((tmp_path / "plan.json").read_text())["seed"] == 2
    assert sorted(p.name for p in (tmp_path / "chunks").iterdir()) == [
        "curves_00000.parquet",
        "rows_00000.parquet",
    ]
    assert main(["analyze", str(tmp_path)]) == 2  # no table: the old one is not read silently


def test_a_new_sweep_keeps_other_files_and_the_problem_it_sweeps(tmp_path, problem, monkeypatch):
    from suspopt import load_problem

    own = tmp_path / "own"
    own.mkdir()
    (own / "sweep.csv").write_text("a stale table\n")  # no plan, no manifest: not a sweep's directory
    sweep(problem, out=own, **{**SMALL, "samples": 8})
    assert (own / "sweep.parquet").exists()
    assert (own / "sweep.csv").read_text() == "a stale table\n"  # not the sweep's: never removed
    # sweeping the problem.toml an earlier sweep wrote, into the same directory
    again = load_problem(own / "problem.toml")
    text = (own / "problem.toml").read_text()
    monkeypatch.setattr(
        local_module, "evaluate_chunk", lambda *a, **k: (_ for _ in ()).throw(KeyboardInterrupt)
    )
    with pytest.raises(KeyboardInterrupt):
        sweep(again, out=own, **{**SMALL, "samples": 8, "seed": 5})
    assert (own / "problem.toml").read_text() == text
    assert sorted(p.name for p in own.iterdir()) == ["chunks", "plan.json", "problem.toml", "sweep.csv"]


@pytest.fixture(scope="module")
def small_sweep(tmp_path_factory, problem):
    out = tmp_path_factory.mktemp("small") / "whole"
    return sweep(problem, out=out, **SMALL), out


@pytest.fixture
def whole_and_cut(small_sweep, tmp_path):
    """A finished sweep in ``whole`` and a copy in ``cut`` whose tables are gone (chunks kept)."""
    whole, where = small_sweep
    shutil.copytree(where, tmp_path / "whole")
    cut = tmp_path / "cut"
    shutil.copytree(where, cut)
    for name in ("manifest.json", "sweep.parquet", "curves.parquet"):
        (cut / name).unlink()
    return whole, cut


def _rewrite(path: Path, change):
    """Rewrite a chunk file with ``change`` applied to its table, keeping its metadata."""
    table = pq.read_table(path)
    pq.write_table(change(table).replace_schema_metadata(table.schema.metadata), path)


@pytest.mark.parametrize(
    "damage,reason",
    [
        ("foreign", "written by another sweep or model (differs in plan)"),
        ("other_chunk", "(differs in chunk)"),
        ("truncated", "unreadable"),
        ("garbage", "unreadable"),
        ("no_curves", "its curves file curves_00001.parquet is missing"),
        ("no_metadata", "carries no sweep metadata"),
        ("column_dropped", "do not have the expected columns and types"),
        ("type_changed", "do not have the expected columns and types"),
        ("offsets_changed", "its offsets differ from the plan's design"),
        ("rows_dropped", "does not hold config ids 8..15"),
        ("curves_short", "its curves do not hold"),
    ],
)
def test_resume_recomputes_a_chunk_that_does_not_belong(
    whole_and_cut, tmp_path, problem, monkeypatch, caplog, damage, reason
):
    import pyarrow as pa
    import pyarrow.compute as pc

    whole, cut = whole_and_cut
    rows, curves = cut / "chunks" / "rows_00001.parquet", cut / "chunks" / "curves_00001.parquet"
    if damage == "foreign":  # the same slot of another sweep (other seed): same ids, other plan
        sweep(problem, out=tmp_path / "other", **{**SMALL, "seed": 9})
        for p in (rows, curves):
            shutil.copy(tmp_path / "other" / "chunks" / p.name, p)
    elif damage == "other_chunk":
        shutil.copy(cut / "chunks" / "rows_00000.parquet", rows)
    elif damage == "truncated":
        rows.write_bytes(rows.read_bytes()[:300])
    elif damage == "garbage":
        curves.write_bytes(b"PAR1 not really")
    elif damage == "no_curves":
        curves.unlink()
    elif damage == "no_metadata":
        pq.write_table(pq.read_table(rows).replace_schema_metadata(None), rows)
    elif damage == "column_dropped":
        _rewrite(rows, lambda t: t.drop_columns(["castor_deg"]))
    elif damage == "type_changed":
        _rewrite(curves, lambda t: t.set_column(0, "config_id", pc.cast(t.column("config_id"), pa.int32())))
    elif damage == "offsets_changed":
        _rewrite(rows, lambda t: t.set_column(1, t.schema.field(1), pc.add(t.column(1), 1e-12)))
    elif damage == "rows_dropped":
        _rewrite(rows, lambda t: t.slice(0, 7))
    elif damage == "curves_short":
        _rewrite(curves, lambda t: t.slice(0, t.num_rows - 1))
    calls = _counting(monkeypatch)
    with caplog.at_level("WARNING", logger="suspopt"):
        resumed = sweep(problem, out=cut, resume=True, **SMALL)
    assert len(calls) == 1  # that chunk, and only that one, again
    warning = " ".join(r.getMessage() for r in caplog.records)
    assert str(rows) in warning and reason in warning and "computing chunk 1 again" in warning
    pd.testing.assert_frame_equal(resumed, whole)
    pd.testing.assert_frame_equal(
        pd.read_parquet(cut / "curves.parquet"), pd.read_parquet(tmp_path / "whole" / "curves.parquet")
    )


def test_resume_reuses_valid_chunks_and_refuses_another_model_version(
    whole_and_cut, tmp_path, problem, monkeypatch
):
    whole, cut = whole_and_cut
    calls = _counting(monkeypatch)
    pd.testing.assert_frame_equal(sweep(problem, out=cut, resume=True, **SMALL), whole)
    assert len(calls) == 0  # every chunk was valid
    monkeypatch.setattr(store_module, "MODEL_VERSION", "999")
    with pytest.raises(ProblemError, match=r"holds a different sweep \(differs in model_version\)"):
        sweep(problem, out=cut, resume=True, **SMALL)
    # an old plan without a model version is another model too
    plan = json.loads((cut / "plan.json").read_text())
    del plan["model_version"]
    (cut / "plan.json").write_text(json.dumps(plan))
    monkeypatch.undo()
    with pytest.raises(ProblemError, match=r"differs in model_version\)"):
        sweep(problem, out=cut, resume=True, **SMALL)


def test_chunks_of_another_model_version_are_recomputed(
    whole_and_cut, tmp_path, problem, monkeypatch, caplog
):
    # chunk files written under another model, in a directory whose plan is this one's
    whole, cut = whole_and_cut
    path = cut / "chunks" / "rows_00002.parquet"
    table = pq.read_table(path)
    meta = json.loads(table.schema.metadata[b"suspopt"])
    meta["model_version"] = "1"
    pq.write_table(
        table.replace_schema_metadata({**table.schema.metadata, b"suspopt": json.dumps(meta)}), path
    )
    calls = _counting(monkeypatch)
    with caplog.at_level("WARNING", logger="suspopt"):
        pd.testing.assert_frame_equal(sweep(problem, out=cut, resume=True, **SMALL), whole)
    assert len(calls) == 1 and "differs in model_version" in caplog.text


@pytest.mark.parametrize("text", ["{not json", "[1, 2]", "\udcff"])
def test_corrupted_plan_is_a_clear_error(whole_and_cut, tmp_path, problem, capsys, text):
    _, cut = whole_and_cut
    plan = cut / "plan.json"
    if text == "\udcff":
        plan.write_bytes(b"\xff\xfe{")
    else:
        plan.write_text(text)
    with pytest.raises(ProblemError, match=f"^{plan}: not a .*sweep plan.*rerun without --resume"):
        sweep(problem, out=cut, resume=True, **SMALL)
    args = ["sweep", "--design", "lhs", "--samples", "24", "--range", "15", "--seed", "1",
            "--chunk-size", "8", "--out", str(cut), "--quiet"]  # fmt: skip
    assert main([*args, "--resume"]) == 2
    assert str(plan) in capsys.readouterr().err
    assert main(args) == 0  # without --resume the sweep starts again


def test_cli_resume_with_a_corrupted_rows_file_recomputes(whole_and_cut, tmp_path, problem):
    _, cut = whole_and_cut
    (cut / "chunks" / "rows_00000.parquet").write_bytes(b"\x00" * 100)
    args = ["sweep", "--design", "lhs", "--samples", "24", "--range", "15", "--seed", "1",
            "--chunk-size", "8", "--out", str(cut), "--quiet", "--resume"]  # fmt: skip
    assert main(args) == 0
    pd.testing.assert_frame_equal(
        pd.read_parquet(cut / "sweep.parquet"), pd.read_parquet(tmp_path / "whole" / "sweep.parquet")
    )


# ----------------------------------------------------------------------------------------------
# item 3: bad options, checked before anything is computed


@pytest.fixture
def no_computation(monkeypatch):
    def refuse(*a, **k):
        raise AssertionError("a chunk was computed before the options were checked")

    monkeypatch.setattr(local_module, "evaluate_chunk", refuse)
    monkeypatch.setattr(local_module, "engine_for", refuse)


def _out_cases(tmp_path):
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    cases = [(a_file, "is a file, not a directory"), (a_file / "sub", "cannot create the directory")]
    try:  # sysfs refuses new files to root too: a real read-only place on Linux
        Path("/sys/suspopt-probe").touch()
        Path("/sys/suspopt-probe").unlink()
    except OSError:
        cases.append((Path("/sys"), "cannot write into"))
        cases.append((Path("/sys/suspopt-results"), "cannot create the directory"))
    if os.geteuid() != 0:
        locked = tmp_path / "locked"
        locked.mkdir(mode=0o555)
        cases.append((locked, "cannot write into"))
        cases.append((locked / "sub", "cannot create the directory"))
    return cases


def test_bad_out_is_exit_2_before_computing(tmp_path, capsys, monkeypatch, no_computation):
    for path, message in _out_cases(tmp_path):
        assert main(["sweep", "--out", str(path), "--quiet"]) == 2, path
        err = capsys.readouterr().err
        assert err.startswith("error: --out: ") and str(path) in err and message in err, err

    # a directory that refuses files (as a read-only one does for a user who is not root)
    def refused(**kwargs):
        raise PermissionError(13, "Permission denied")

    import tempfile

    monkeypatch.setattr(tempfile, "mkstemp", refused)  # the shared check, problem.output_dir
    assert main(["sweep", "--out", str(tmp_path), "--quiet"]) == 2
    assert capsys.readouterr().err == f"error: --out: cannot write into {tmp_path} (Permission denied)\n"


@pytest.mark.parametrize(
    "argv,message",
    [
        (["--seed", "-1"], "--seed: must be an integer >= 0, got -1"),
        (["--chunk-size", "0"], "--chunk-size: must be an integer >= 1, got 0"),
        (["--workers", "0"], "--workers: must be an integer in 1..64, got 0"),
        (["--samples", "0", "--design", "lhs"], "--samples: must be an integer in 1..5000000, got 0"),
        (["--levels", "1", "--design", "factorial"], "--levels: must be an integer >= 2, got 1"),
        (["--range", "-2"], "--range: must be a positive number of millimetres, got -2.0"),
        (["--range", "nan"], "--range: must be a positive number of millimetres, got nan"),
        (["--factors", "h3_dz"], "--factors: h3_dz: not an offset name"),
        (["--design", "factorial", "--factors", "h3_dz_mm,h3_dz_mm"], "--factors: a factor is named twice"),
    ],
)
def test_cli_names_its_options(tmp_path, capsys, no_computation, argv, message):
    out = tmp_path / "out"
    assert main(["sweep", *argv, "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {message}") and err.count("\n") == 1, err  # one line, no traceback
    assert not out.exists()  # nothing written


@pytest.mark.parametrize(
    "kwargs,message",
    [
        ({"levels": 1}, "levels: must be an integer >= 2, got 1"),
        ({"samples": 0}, "samples: must be an integer in 1..5000000, got 0"),
        ({"seed": -1}, "seed: must be an integer >= 0, got -1"),
        ({"range_mm": 0}, "range_mm: must be a positive number"),
        ({"chunk_size": 0}, "chunk_size: must be an integer >= 1, got 0"),
        ({"workers": 65}, "workers: must be an integer in 1..64, got 65"),
        ({"fmt": "xlsx"}, "fmt: 'xlsx' is not one of parquet, csv"),
        ({"convention": "sae"}, "convention: 'sae' is not one of"),
        ({"design": "taguchi"}, "design: 'taguchi' is not one of"),
    ],
)
def test_library_names_its_keywords(tmp_path, problem, no_computation, kwargs, message):
    import re

    with pytest.raises(ProblemError, match="^" + re.escape(message)):
        sweep(problem, out=tmp_path / "out", **kwargs)
    assert not (tmp_path / "out").exists()
