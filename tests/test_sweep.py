"""Forward sweeps: the thesis' correlation table, resumability, failures, the vectorised path."""

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import suspopt.studies.sweep.local as local_module
from suspopt import evaluate
from suspopt.cli import main
from suspopt.corners.hardpoints import THESIS_FACTORS
from suspopt.statistics.with_model import THESIS_TABLE_5_4
from suspopt.studies.sweep.run import sweep

ROOT = Path(__file__).resolve().parents[1]
SDF = ["kpi_deg", "castor_deg", "scrub_radius_mm", "kingpin_offset_wc_mm", "castor_trail_mm",
       "castor_offset_wc_mm"]  # fmt: skip
# the package's transcription of the thesis' Table 5.4 (design-factor block): the model has to
# reproduce it, so a typo in the transcription fails this test too
TABLE_5_4 = THESIS_TABLE_5_4.loc[SDF, SDF].to_numpy()


@pytest.fixture(scope="module")
def thesis512(tmp_path_factory, problem):
    out = tmp_path_factory.mktemp("t512")
    return sweep(problem, "thesis512", convention="thesis", out=out), out


def test_thesis512_reproduces_table_5_4(thesis512):
    df, _ = thesis512
    assert len(df) == 512 and df["converged"].all()
    pearson = df[SDF].corr().to_numpy()
    np.testing.assert_array_equal(np.round(pearson, 3), TABLE_5_4)


def test_thesis512_files(thesis512):
    df, out = thesis512
    table = pd.read_parquet(out / "sweep.parquet")
    assert len(table) == 512 and {"phase", "config_id", "converged", "error"} <= set(table.columns)
    curves = pd.read_parquet(out / "curves.parquet")
    assert len(curves) == 512 * 21
    assert set(curves.columns) >= {"config_id", "ay_mps2", "slip_deg", "rack_force_N", "converged"}
    assert curves["converged"].all() and not curves.isna().any().any()
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["rows"] == 512 and manifest["converged"] == 512 and manifest["failed"] == 0
    assert manifest["design"] == "thesis512" and "casadi" in manifest["versions"]
    from suspopt._version import MODEL_VERSION

    plan = json.loads((out / "plan.json").read_text())
    assert plan["model_version"] == manifest["model_version"] == MODEL_VERSION
    for name in ("rack_force_vs_ay.png", "rack_force_vs_slip.png", "castor_vs_max_rack_force.png"):
        assert (out / name).read_bytes()[:4] == b"\x89PNG"


def test_vectorised_path_equals_evaluate(thesis512, problem):
    df, _ = thesis512
    factors = list(THESIS_FACTORS)
    for i in (0, 77, 300, 511):
        row = df.loc[i]
        r = evaluate(problem, {k: row[k] for k in factors}, convention="thesis")
        for k, v in r.design_factors.items():
            assert row[k] == pytest.approx(v, abs=1e-9), (i, k)
        for k, v in r.performance.items():
            assert float(row[k]) == pytest.approx(v, rel=1e-9), (i, k)


def _stop_after(monkeypatch, n_chunks):
    real = local_module.evaluate_chunk
    calls = {"n": 0}

    def interrupting(*args, **kwargs):
        if calls["n"] == n_chunks:
            raise KeyboardInterrupt
        calls["n"] += 1
        return real(*args, **kwargs)

    monkeypatch.setattr(local_module, "evaluate_chunk", interrupting)


def test_interrupted_sweep_resumes_to_the_same_table(tmp_path, problem, monkeypatch):
    kw = dict(design="lhs", samples=60, range_mm=15, seed=3, chunk_size=8)
    whole = sweep(problem, out=tmp_path / "whole", **kw)
    with monkeypatch.context() as mp:
        _stop_after(mp, 3)
        with pytest.raises(KeyboardInterrupt):
            sweep(problem, out=tmp_path / "cut", **kw)
    assert len(list((tmp_path / "cut" / "chunks").glob("rows_*.parquet"))) == 3
    with monkeypatch.context() as mp:
        calls = []
        real = local_module.evaluate_chunk
        mp.setattr(local_module, "evaluate_chunk", lambda *a, **k: calls.append(1) or real(*a, **k))
        resumed = sweep(problem, out=tmp_path / "cut", resume=True, **kw)
    assert len(calls) == 8 - 3  # only the missing chunks were computed
    pd.testing.assert_frame_equal(resumed, whole)
    pd.testing.assert_frame_equal(
        pd.read_parquet(tmp_path / "cut" / "curves.parquet"),
        pd.read_parquet(tmp_path / "whole" / "curves.parquet"),
    )


@pytest.mark.slow
def test_killed_cli_sweep_resumes(tmp_path):
    out = tmp_path / "killed"
    args = [sys.executable, str(ROOT / "cli.py"), "sweep", "--design", "lhs", "--samples", "3000",
            "--range", "20", "--chunk-size", "50", "--out", str(out), "--quiet"]  # fmt: skip
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 60
    while time.time() < deadline and len(list((out / "chunks").glob("rows_*.parquet"))) < 2:
        time.sleep(0.002)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    kept = len(list((out / "chunks").glob("rows_*.parquet")))
    assert 2 <= kept < 60 and not (out / "sweep.parquet").exists()
    assert subprocess.run([*args, "--resume"], capture_output=True).returncode == 0
    whole = tmp_path / "whole"
    subprocess.run([*args[:-3], "--out", str(whole), "--quiet"], check=True)
    pd.testing.assert_frame_equal(
        pd.read_parquet(out / "sweep.parquet"), pd.read_parquet(whole / "sweep.parquet")
    )


def test_resume_refuses_a_different_sweep(tmp_path, problem):
    sweep(problem, "lhs", samples=8, seed=1, out=tmp_path)
    with pytest.raises(Exception, match="holds a different sweep \\(differs in seed\\)"):
        sweep(problem, "lhs", samples=8, seed=2, out=tmp_path, resume=True)


def test_broken_geometry_rows_are_flagged_and_the_sweep_finishes(tmp_path, problem):
    df = sweep(problem, "factorial", factors=["h7_dy_mm"], levels=5, range_mm=400, out=tmp_path,
               fmt="csv")  # fmt: skip
    assert len(df) == 5
    bad = ~df["converged"]
    assert 0 < bad.sum() < 5
    assert (df.loc[bad, "error"].str.len() > 0).all() and (df.loc[~bad, "error"] == "").all()
    assert df.loc[bad, "max_rack_force_N"].isna().all()
    text = (tmp_path / "sweep.csv").read_text()
    assert "nan" not in text.lower()
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    assert manifest["failed"] == int(bad.sum())


@pytest.mark.slow
def test_default_cli_sweep_is_thesis512_into_results(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["sweep", "--quiet"]) == 0
    table = pd.read_parquet(tmp_path / "results" / "thesis512" / "sweep.parquet")
    assert len(table) == 512 and table["converged"].all()
