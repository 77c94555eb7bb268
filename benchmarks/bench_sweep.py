"""Sweep benchmarks: thesis512 through the CLI, and a 100,000-configuration LHS at +-20 mm.

Every run is a fresh `python cli.py sweep` process, so imports, graph building and (for a cold
cache) compiling the graph to C are included. Prints medians, configurations per second and the
peak resident memory of the process. Targets (2-core machine): thesis512 <= 3 s; LHS 100k <= 120 s
with peak memory < 2 GB.

    python benchmarks/bench_sweep.py [--repeats 5] [--skip-lhs]
"""

import argparse
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run(args, env):
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    t = time.perf_counter()
    subprocess.run([sys.executable, str(ROOT / "cli.py"), "sweep", *args, "--quiet"], check=True, env=env)
    wall = time.perf_counter() - t
    peak_kb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    return wall, max(peak_kb, before) / 1024


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--skip-lhs", action="store_true")
    opts = ap.parse_args()
    work = Path(tempfile.mkdtemp())
    env = dict(os.environ, SUSPOPT_CACHE=str(work / "cache"))
    cold = []
    for _ in range(opts.repeats):
        shutil.rmtree(work / "cache", ignore_errors=True)
        cold.append(run(["--out", str(work / "t512")], env)[0])
    warm = [run(["--out", str(work / "t512")], env)[0] for _ in range(opts.repeats)]
    print(
        f"thesis512, cold cache (graph compiled to C): median {statistics.median(cold):.2f} s, "
        f"{512 / statistics.median(cold):.0f} configurations/s"
    )
    print(
        f"thesis512, warm cache:                       median {statistics.median(warm):.2f} s, "
        f"{512 / statistics.median(warm):.0f} configurations/s"
    )
    if not opts.skip_lhs:
        wall, peak = run(
            ["--design", "lhs", "--samples", "100000", "--range", "20", "--out", str(work / "lhs")], env
        )
        print(
            f"LHS 100,000 at +-20 mm: {wall:.1f} s, {100000 / wall:.0f} configurations/s, "
            f"peak memory {peak:.0f} MB"
        )
    shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
