"""Sweeps on Dask: the same chunks and tables as the local engine, nothing lost when a worker dies.

The reference everywhere is the local threaded engine on the same design: a second, independent
way of running the same chunks. Real clusters are started here (a LocalCluster, and a `dask
scheduler` with `dask worker` processes on 127.0.0.1 at free ports) and always stopped.
"""

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pyarrow.parquet as pq
import pytest

import suspopt.studies.sweep.local as local_module
from suspopt.cli import main
from suspopt.errors import ProblemError
from suspopt.studies.sweep.run import sweep

pytestmark = pytest.mark.slow  # Dask clusters in subprocesses

ROOT = Path(__file__).resolve().parents[1]
SMALL = dict(design="lhs", samples=128, range_mm=20, seed=3, chunk_size=16)  # 8 chunks
LONG = dict(design="lhs", samples=768, range_mm=20, seed=4, chunk_size=64)  # 12 chunks
ENV = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
NO_SUSPOPT = """
import sys
class NoSuspopt:  # this worker's Python has no suspopt
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] == "suspopt":
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)
sys.meta_path.insert(0, NoSuspopt())
from distributed.cli.dask_worker import main
sys.argv[0] = "dask-worker"
main()
"""


def _needs_distributed():
    return pytest.importorskip(
        "distributed", reason='Dask distributed is not installed (pip install "suspopt[distributed]")'
    )


def _cli_args(design: dict) -> list:
    return ["--design", design["design"], "--samples", str(design["samples"]), "--range",
            str(design["range_mm"]), "--seed", str(design["seed"]),
            "--chunk-size", str(design["chunk_size"])]  # fmt: skip


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_for_chunks(out: Path, n: int, proc, timeout=60.0):
    t = time.monotonic()
    while len(list((out / "chunks").glob("rows_*.parquet"))) < n:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() - t < timeout, "the sweep wrote no chunks"
        time.sleep(0.01)


def assert_same_sweep(got: Path, want: Path):
    """Two sweep directories hold the same plan, chunk files (metadata too), tables and curves."""
    assert (got / "plan.json").read_text() == (want / "plan.json").read_text()
    names = sorted(p.name for p in (want / "chunks").iterdir())
    assert sorted(p.name for p in (got / "chunks").iterdir()) == names
    for name in names:
        a, b = pq.read_table(got / "chunks" / name), pq.read_table(want / "chunks" / name)
        assert a.equals(b, check_metadata=True), name
    for table in ("sweep.parquet", "curves.parquet"):
        pd.testing.assert_frame_equal(
            pd.read_parquet(got / table), pd.read_parquet(want / table), check_exact=True
        )
    local, dist = (json.loads((d / "manifest.json").read_text()) for d in (want, got))
    assert set(dist) == set(local) | {"distributed"}
    for key in ("rows", "converged", "failed", "chunks", "files", "model_version", "problem_fingerprint"):
        assert dist[key] == local[key], key


@pytest.fixture(scope="module")
def reference(tmp_path_factory, problem):
    """Both designs swept by the local engine, each into a directory of its own."""
    base = tmp_path_factory.mktemp("local")
    for name, design in (("small", SMALL), ("long", LONG)):
        sweep(problem, **design, out=base / name)
    return base


@pytest.fixture(scope="module")
def cluster():
    """A `dask scheduler` and two `dask worker` processes (no nanny: a killed worker stays dead)."""
    _needs_distributed()
    procs = []

    def start(*args, script=None):
        cmd = [sys.executable, "-c", script, *args] if script else [sys.executable, "-m", "dask", *args]
        procs.append(subprocess.Popen(cmd, env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        return procs[-1]

    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    start("scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard")
    workers = {}

    def add_worker(script=None):
        worker_port = _free_port()
        args = [address, "--host", "127.0.0.1", "--worker-port", str(worker_port), "--nthreads", "1",
                "--no-nanny", "--no-dashboard"]  # fmt: skip
        proc = start(*args, script=script) if script else start("worker", *args)
        workers[f"tcp://127.0.0.1:{worker_port}"] = proc
        return f"tcp://127.0.0.1:{worker_port}"

    try:
        for _ in range(2):
            add_worker()
        import distributed

        t = time.monotonic()
        while True:  # the scheduler takes a moment to listen
            try:
                with distributed.Client(address, timeout=5) as client:
                    client.wait_for_workers(2, timeout=60)
                break
            except OSError:
                assert time.monotonic() - t < 60, "the test's dask scheduler did not start"
                time.sleep(0.2)
        yield {"address": address, "workers": workers, "add_worker": add_worker}
    finally:
        for proc in procs:  # test processes with nothing to save: stopped at once
            if proc.poll() is None:
                proc.kill()
            proc.wait()


# ----------------------------------------------------------------------------------------------
# the same sweep, whatever ran the chunks


def test_local_cluster_gives_the_local_sweep_row_for_row(tmp_path, problem, reference, monkeypatch):
    _needs_distributed()
    rows = sweep(problem, **SMALL, out=tmp_path, scheduler="local:2")
    assert_same_sweep(tmp_path, reference / "small")
    assert rows.index.tolist() == list(range(128))
    info = json.loads((tmp_path / "manifest.json").read_text())["distributed"]
    assert info["scheduler"] == "local:2" and info["workers_seen"] == 2
    assert info["chunks_computed"] == 8 and info["chunks_loaded"] == 0
    assert sum(w["chunks"] for w in info["per_worker"].values()) == 8  # each chunk exactly once
    assert info["retried"] == 0 and info["retries"] == []
    assert 1 <= info["max_in_flight"] <= 4 * 2  # the window: four per worker thread
    # the local engine takes these chunks as its own: resuming computes nothing
    calls = []
    real = local_module.evaluate_chunk
    monkeypatch.setattr(local_module, "evaluate_chunk", lambda *a, **k: calls.append(1) or real(*a, **k))
    again = sweep(problem, **SMALL, out=tmp_path, resume=True)
    assert calls == []
    pd.testing.assert_frame_equal(again, rows, check_exact=True)


def test_scheduler_and_two_workers_give_the_local_sweep(tmp_path, problem, reference, cluster):
    import distributed

    with distributed.Client(cluster["address"], set_as_default=False) as client:  # a Client is accepted
        sweep(problem, **SMALL, out=tmp_path, scheduler=client)
        assert client.status == "running"  # and left open: it is the caller's
    assert_same_sweep(tmp_path, reference / "small")
    info = json.loads((tmp_path / "manifest.json").read_text())["distributed"]
    assert info["scheduler_address"] == cluster["address"]
    assert set(info["per_worker"]) <= set(cluster["workers"]) and info["workers_seen"] == 2
    assert sum(w["chunks"] for w in info["per_worker"].values()) == 8


def test_a_killed_worker_loses_nothing(tmp_path, reference, cluster):
    doomed = sorted(cluster["workers"])[1]
    cmd = [sys.executable, str(ROOT / "cli.py"), "sweep", *_cli_args(LONG), "--out", str(tmp_path),
           "--scheduler", cluster["address"], "--quiet"]  # fmt: skip
    proc = subprocess.Popen(cmd, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        _wait_for_chunks(tmp_path, 3, proc)
        cluster["workers"].pop(doomed).send_signal(signal.SIGKILL)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert_same_sweep(tmp_path, reference / "long")  # every row, each exactly once
    info = json.loads((tmp_path / "manifest.json").read_text())["distributed"]
    assert info["retried"] >= 1 and info["retried"] == len(info["retries"])
    for retry in info["retries"]:  # the chunks the dead worker held, and only those
        if retry["reason"].startswith("result lost before it was fetched"):
            assert retry["worker"] == "?"  # the client saw the result vanish, not where it was
        else:
            assert retry["worker"] == doomed and retry["reason"] in ("worker lost", "result lost")
        assert 0 <= retry["chunk"] < 12
        assert f"chunk {retry['chunk']}: {retry['reason']} on {retry['worker']}" in err  # said too
    assert sum(w["chunks"] for w in info["per_worker"].values()) == 12


# ----------------------------------------------------------------------------------------------
# interrupts and faults


def test_ctrl_c_keeps_the_finished_chunks_and_resumes(tmp_path, problem, reference, monkeypatch):
    _needs_distributed()
    design = dict(LONG, chunk_size=32)  # 24 chunks
    cmd = [sys.executable, str(ROOT / "cli.py"), "sweep", *_cli_args(design), "--out", str(tmp_path),
           "--scheduler", "local:2", "--quiet"]  # fmt: skip
    proc = subprocess.Popen(cmd, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        _wait_for_chunks(tmp_path, 2, proc)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert "interrupted (SIGINT)" in err and "--resume" in err
    kept = len(list((tmp_path / "chunks").glob("rows_*.parquet")))
    assert 2 <= kept < 24 and not (tmp_path / "manifest.json").exists()
    calls = []
    real = local_module.evaluate_chunk
    monkeypatch.setattr(local_module, "evaluate_chunk", lambda *a, **k: calls.append(1) or real(*a, **k))
    rows = sweep(problem, **design, out=tmp_path, resume=True)  # resumed by the local engine
    assert len(calls) == 24 - kept
    want = pd.read_parquet(reference / "long" / "sweep.parquet").set_index("config_id")
    pd.testing.assert_frame_equal(rows, want, check_exact=True)  # the chunk size is no part of a row


def test_an_unreachable_scheduler_is_exit_2_at_once(tmp_path, capsys):
    _needs_distributed()
    t = time.monotonic()
    code = main(
        ["sweep", *_cli_args(SMALL), "--out", str(tmp_path / "s"), "--scheduler", "tcp://127.0.0.1:1"]
    )
    assert code == 2 and time.monotonic() - t < 10
    err = capsys.readouterr().err
    assert "--scheduler: cannot connect to a Dask scheduler at tcp://127.0.0.1:1" in err
    assert not (tmp_path / "s" / "plan.json").exists()  # nothing was started


def test_a_worker_without_suspopt_is_exit_2(tmp_path, cluster, capsys):
    bad = cluster["add_worker"](script=NO_SUSPOPT)
    import distributed

    try:
        with distributed.Client(cluster["address"], set_as_default=False) as client:
            client.wait_for_workers(len(cluster["workers"]), timeout=60)
        code = main(["sweep", *_cli_args(SMALL), "--out", str(tmp_path), "--scheduler", cluster["address"]])
    finally:
        cluster["workers"].pop(bad).kill()
    assert code == 2
    err = capsys.readouterr().err
    assert f"worker {bad} cannot import suspopt" in err and "No module named 'suspopt'" in err
    assert not (tmp_path / "plan.json").exists()


def _damaged_results():
    """(name, change of a genuine result, expected reason): what a worker might send back."""

    def rows(change):
        return lambda r: {**r, "rows": change(r["rows"].copy())}

    def curves(change):
        return lambda r: {**r, "curves": change(r["curves"].copy())}

    def shift_ids(df):
        df.index = df.index + 1
        return df

    def nudge_offset(df):
        df.iloc[0, 0] += 1e-3
        return df

    columns = "its rows do not have the expected columns and types"
    return [
        ("another chunk", lambda r: {**r, "chunk": 0}, "not the chunk asked for"),
        ("no curves", lambda r: {**r, "curves": None}, "not the chunk asked for"),
        ("column dropped", rows(lambda df: df.drop(columns="castor_deg")), columns),
        ("type changed", rows(lambda df: df.astype({"converged": "int64"})), columns),
        ("ids shifted", rows(shift_ids), "does not hold config ids 4..7"),
        ("offset changed", rows(nudge_offset), "its offsets differ from the plan's design"),
        ("curve point lost", curves(lambda df: df.iloc[:-1]), "its curves do not hold"),
        ("curve ids dropped", curves(lambda df: df.drop(columns="config_id")), "its curves do not have the"),
    ]  # fmt: skip


def test_a_returned_chunk_is_checked_as_a_chunk_read_back_from_disk(problem):
    from suspopt.model.engine import engine_for
    from suspopt.studies.designs import make_design
    from suspopt.studies.sweep.chunks import evaluate_chunk
    from suspopt.studies.sweep.dask import ClusterRun
    from suspopt.studies.sweep.run import factors_for
    from suspopt.studies.sweep.store import ChunkStore

    table = make_design("lhs", factors_for(problem, None), range_mm=20, samples=8, seed=1)
    table.index = pd.RangeIndex(len(table), name="config_id")
    run = ChunkStore(problem, table, None, 4, "plan")
    cluster = ClusterRun(None, "test", run, [None, None], convention="iso", compiled=False, threads=1)
    rows, curves = evaluate_chunk(engine_for(problem), problem, run.part(1), "iso")
    genuine = {"chunk": 1, "rows": rows, "curves": curves}
    assert cluster._check(1, genuine) is None
    for name, damage, reason in _damaged_results():
        got = cluster._check(1, damage(genuine))
        assert got is not None and reason in got, (name, got)


def test_a_worker_of_another_version_refuses_the_chunk(problem, monkeypatch):
    from suspopt.io.problem import problem_to_toml
    from suspopt.studies.sweep import dask as dist

    spec = {"problem": problem_to_toml(problem), "convention": "iso", "compiled": False, "threads": 1,
            "suspopt_version": "0.1.0", "model_version": "0"}  # fmt: skip
    with pytest.raises(dist.WorkerMismatch, match="model version 0"):
        dist.run_chunk(spec, 0, None)


@pytest.mark.parametrize(
    "scheduler, message",
    [("local:0", "local:N needs N in 1.."), ("local:x", "local:N needs N"), ("", "expected 'local:N'")],
)
def test_bad_scheduler_names_the_option(tmp_path, capsys, scheduler, message):
    _needs_distributed()
    args = ["sweep", "--design", "lhs", "--samples", "8", "--out", str(tmp_path), "--scheduler", scheduler]
    assert main(args) == 2
    assert f"--scheduler: {message}" in capsys.readouterr().err


def test_library_rejects_a_scheduler_of_the_wrong_type(problem):
    _needs_distributed()
    with pytest.raises(ProblemError, match=r"^scheduler: expected 'local:N'"):
        sweep(problem, "lhs", samples=8, scheduler=8786)


def test_a_sweep_without_scheduler_never_imports_dask(tmp_path):
    code = (
        "import sys\n"
        "from suspopt.cli import main\n"
        f"argv = ['sweep', '--design', 'lhs', '--samples', '8', '--out', {str(tmp_path)!r}, '--quiet']\n"
        "assert main(argv) == 0\n"
        "print(sorted({m.split('.')[0] for m in sys.modules} & {'dask', 'distributed'}))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], env=ENV, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
    assert "distributed" not in json.loads((tmp_path / "manifest.json").read_text())


def test_offsets_travel_as_toml_text_that_reads_back_to_the_same_problem(problem):
    from suspopt.io.problem import load_problem
    from suspopt.studies.sweep import dask as dist
    from suspopt.studies.sweep.dask_worker import problem_from_payload

    for p in (problem.with_offsets({"h3_dz_mm": 0.1, "h8_dy_mm": -1 / 3}),
              load_problem(ROOT / "problems" / "lotus_double_wishbone.toml")):  # fmt: skip
        text = dist.problem_payload(p)
        assert isinstance(text, str)  # not the pickled dataclass
        back = problem_from_payload(text)
        assert back.model_key() == p.model_key() and back.hardpoints_mm == p.hardpoints_mm


def test_tolerance_monte_carlo_on_a_local_cluster_equals_the_local_engine():
    # issue 13: the Monte Carlo of a tolerance analysis through --scheduler; same samples, so
    # the same statistics (the cluster runs the compiled graph, the local path the VM: 1e-9)
    from suspopt.io.problem import load_problem
    from suspopt.studies.tolerance import tolerance

    problem = load_problem()
    here = tolerance(problem, 0.5, monte_carlo=40, seed=3)
    there = tolerance(problem, 0.5, monte_carlo=40, seed=3, scheduler="local:2")
    for name in ("max_rack_force_N", "on_centre_rate_N_per_deg", "castor_deg"):
        for stat in ("mean", "sigma"):
            assert there.monte_carlo[name][stat] == pytest.approx(here.monte_carlo[name][stat], rel=1e-9)
