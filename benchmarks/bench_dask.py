"""Sweeps on Dask against the local engine: the 100,000-configuration LHS at +-20 mm, side by side.

Three ways of running the same sweep, each a fresh `python cli.py sweep` process (imports, graph
loading and, for Dask, starting or reaching the cluster included): the local threaded engine,
`--scheduler local:2`, and `--scheduler tcp://...` with a `dask scheduler` and two single-threaded
`dask worker` processes started here on 127.0.0.1. The tables are checked equal row for row.

Prints per set-up the median wall time, configurations per second and the Dask overhead over the
local engine; from the manifests the measured time of one chunk on one worker, the time the client
spends per chunk (fetch, check, write) and the per-task overhead of the scheduler round trip; and
the rate of empty tasks the scheduler sustains here. Those are the inputs of the scaling model in
the README. Target (2-core machine): the Dask overhead at most 15 %.

    python benchmarks/bench_dask.py [--repeats 1] [--samples 100000] [--chunk-size 256]
"""

import argparse
import json
import os
import shutil
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[1]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def run(args, out: Path, env) -> tuple[float, dict]:
    shutil.rmtree(out, ignore_errors=True)
    t = time.perf_counter()
    cmd = [sys.executable, str(ROOT / "cli.py"), "sweep", *args, "--out", str(out), "--quiet"]
    subprocess.run(cmd, check=True, env=env)
    return time.perf_counter() - t, json.loads((out / "manifest.json").read_text())


def start_cluster(env):
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    quiet = dict(env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    procs = [subprocess.Popen([sys.executable, "-m", "dask", "scheduler", "--host", "127.0.0.1", "--port",
                               str(port), "--no-dashboard"], **quiet)]  # fmt: skip
    for _ in range(2):
        procs.append(subprocess.Popen([sys.executable, "-m", "dask", "worker", address, "--host", "127.0.0.1",
                                       "--nthreads", "1", "--no-dashboard"], **quiet))  # fmt: skip
    import distributed

    t = time.monotonic()
    while True:
        try:
            with distributed.Client(address, timeout=5) as client:
                client.wait_for_workers(2, timeout=60)
            return address, procs
        except OSError:
            if time.monotonic() - t > 60:
                raise
            time.sleep(0.2)


def empty_task_rate(address: str, n: int = 4000) -> float:
    """Tasks per second through the scheduler for tasks that do nothing (window of 8 in flight)."""
    import distributed

    with distributed.Client(address, set_as_default=False) as client:
        ac = distributed.as_completed(loop=client.loop)
        submitted = done = 0
        t = time.perf_counter()
        while done < n:
            while submitted < n and submitted - done < 8:
                ac.add(client.submit(abs, -submitted, pure=False))
                submitted += 1
            for f in ac.next_batch(block=True):
                f.release()
                done += 1
        return n / (time.perf_counter() - t)


def write_time(chunks: Path, rows: int) -> float:
    """Seconds to write one chunk of ``rows`` configurations (rows and curves files), as the client does."""
    import pyarrow.parquet as pq

    from suspopt.io.files import write_parquet_atomic

    names = sorted(chunks.glob("rows_*.parquet"))
    r = pd.concat([pq.read_table(f).to_pandas() for f in names])[:rows]
    c = pd.concat([pq.read_table(f.with_name(f.name.replace("rows", "curves"))).to_pandas() for f in names])
    c = c[c["config_id"].isin(r["config_id"])]
    out = chunks.parent / "write_test"
    out.mkdir(exist_ok=True)
    times = []
    for _ in range(5):
        t = time.perf_counter()
        write_parquet_atomic(c, out / "c.parquet", {b"suspopt": json.dumps({"chunk": 0}).encode()})
        write_parquet_atomic(r, out / "r.parquet", {b"suspopt": json.dumps({"chunk": 0}).encode()})
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--samples", type=int, default=100_000)
    ap.add_argument("--chunk-size", type=int, default=256)
    opts = ap.parse_args()
    work = Path(tempfile.mkdtemp())
    env = dict(os.environ, SUSPOPT_CACHE=str(work / "cache"),
               PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
               DASK_LOGGING__DISTRIBUTED="error")  # fmt: skip
    design = ["--design", "lhs", "--samples", str(opts.samples), "--range", "20",
              "--chunk-size", str(opts.chunk_size)]  # fmt: skip
    run([*design[:3], "64", *design[4:]], work / "warm", env)  # compile the graph once, into the cache
    address, procs = start_cluster(env)
    try:
        setups = {"local engine": [], "local:2": ["--scheduler", "local:2"], "scheduler + 2 workers": [
            "--scheduler", address]}  # fmt: skip
        walls = {name: [] for name in setups}
        manifests = {}
        for _ in range(opts.repeats):  # interleaved, so a busy moment of the machine hits all three
            for name, extra in setups.items():
                wall, manifests[name] = run([*design, *extra], work / name.replace(" ", "_"), env)
                walls[name].append(wall)
        tables = [pd.read_parquet(work / name.replace(" ", "_") / "sweep.parquet") for name in setups]
        for table in tables[1:]:
            pd.testing.assert_frame_equal(table, tables[0], check_exact=True)
        rate = empty_task_rate(address)
    finally:
        for p in procs:
            p.kill()
            p.wait()
    n = opts.samples
    base = statistics.median(walls["local engine"])
    print(f"LHS {n:,} configurations at +-20 mm, chunks of {opts.chunk_size}, {opts.repeats} run(s) each; "
          f"tables equal row for row")  # fmt: skip
    for name in setups:
        wall = statistics.median(walls[name])
        line = f"  {name:22s} median {wall:7.1f} s  {n / wall:7.0f} configurations/s"
        if name != "local engine":
            d = manifests[name]["distributed"]
            line += (f"  overhead {100 * (wall - base) / base:+5.1f} %  (startup {d['startup_s']:.1f} s, "
                     f"cluster phase {d['configurations_per_s']:.0f} configurations/s, "
                     f"retried {d['retried']})")  # fmt: skip
        print(line)
    for name in list(setups)[1:]:
        d = manifests[name]["distributed"]
        workers = d["per_worker"].values()
        chunks = sum(w["chunks"] for w in workers)
        per_chunk = sum(w["compute_s"] for w in workers) / chunks
        phase = d["chunks_computed"] * opts.chunk_size / d["configurations_per_s"]
        # what a worker slot spends per task beyond evaluating its chunk: scheduling, transfer, idling
        overhead = (phase * len(workers) - sum(w["compute_s"] for w in workers)) / chunks
        print(f"  {name}: one chunk on one worker thread {1e3 * per_chunk:.0f} ms "
              f"({opts.chunk_size / per_chunk:.0f} configurations/s per worker), per-task overhead "
              f"{1e3 * overhead:.1f} ms ({100 * overhead / per_chunk:.1f} %), client per chunk "
              f"{1e3 * d['client_s_per_chunk']:.1f} ms, max in flight {d['max_in_flight']}")  # fmt: skip
    print(f"  scheduler: {rate:.0f} empty tasks/s on this machine (client, scheduler, 2 workers on 2 cores)")
    chunks = work / "local_engine" / "chunks"
    for rows in (256, 1024, 4096):
        if rows <= n:
            print(f"  writing one chunk of {rows} configurations: {1e3 * write_time(chunks, rows):.1f} ms")
    shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
