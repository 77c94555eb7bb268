"""Start-up benchmarks: what a user waits for before any model work happens.

Each measurement is a fresh Python process, timed from outside, median over ``--repeats`` runs of
its wall time and of its CPU time (which other load on the machine disturbs less). The commands
take turns, so that the ratios to the bare imports hold on a machine whose load changes:

- ``bare``: ``import casadi, numpy, pandas, pyarrow`` -- the floor no suspopt start can beat;
- ``import suspopt``: the package alone (target: within 10 % of bare);
- ``import suspopt + names``: the package and every public name touched (the model modules load);
- ``sweep thesis512``: ``python cli.py sweep`` to a temporary directory with the compiled graph
  already in the cache, tables and figures included (target: <= 1.3 s, about 2.5x bare).

    python benchmarks/bench_startup.py [--repeats 7]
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
BARE = "import casadi, numpy, pandas, pyarrow"
NAMES = "import suspopt\nfor n in suspopt.__all__: getattr(suspopt, n)"


def _cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def wall(cmd, env) -> tuple[float, float]:
    """Wall time and CPU time (user + system, all threads) of one fresh process [s]."""
    t, c = time.perf_counter(), _cpu()
    # cwd: `python -c` puts the working directory first on sys.path, so it must be this checkout
    subprocess.run(cmd, check=True, env=env, stdout=subprocess.DEVNULL, cwd=ROOT)
    return time.perf_counter() - t, _cpu() - c


def medians(cmds: dict, env, repeats) -> dict:
    """Median wall and CPU time per command, the commands taken in turn (round robin), so that a
    change of load on a shared machine falls on all of them alike and their ratios hold."""
    runs = {label: [] for label in cmds}
    for _ in range(repeats):
        for label, cmd in cmds.items():
            runs[label].append(wall(cmd, env))
    return {
        label: (statistics.median(r[0] for r in rs), statistics.median(r[1] for r in rs))
        for label, rs in runs.items()
    }


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=7)
    opts = ap.parse_args()
    work = Path(tempfile.mkdtemp())
    env = dict(os.environ, SUSPOPT_CACHE=str(work / "cache"))
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), env.get("PYTHONPATH")]))
    sweep = [sys.executable, str(ROOT / "cli.py"), "sweep", "--out", str(work / "t512"), "--quiet"]
    wall(sweep, env)  # compiles the graph into the cache once
    py = [sys.executable, "-c"]
    rows = medians(
        {
            "bare imports (casadi, numpy, pandas, pyarrow)": [*py, BARE],
            "import suspopt": [*py, "import suspopt"],
            "import suspopt + every public name": [*py, NAMES],
            "suspopt sweep thesis512 (warm cache)": sweep,
        },
        env,
        opts.repeats,
    )
    bare = rows["bare imports (casadi, numpy, pandas, pyarrow)"][0]
    print(f"medians over {opts.repeats} fresh processes (CPU: user + system of all threads)")
    for label, (t, cpu) in rows.items():
        print(f"  {label:<46s} {t:6.3f} s  {t / bare:5.2f} x bare   CPU {cpu:6.3f} s")
    shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
