"""Two checkouts against each other, in turn: did a change make suspopt slower to start or to run?

For each checkout (default: this one and ``--base``), fresh processes of

- ``import``: ``import suspopt``;
- ``evaluate``: ``suspopt.evaluate(suspopt.load_problem())`` with the compiled graph cached;
- ``thesis512``: ``python -m suspopt sweep`` into a temporary directory (tables and figures);

are timed from outside, the checkouts and commands taking turns round robin so that a change of
load on a shared machine falls on both alike. Prints the median wall time of each and the ratio.

    python benchmarks/bench_ab.py --base ../base [--repeats 9]
"""

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
COMMANDS = {
    "import": ["-c", "import suspopt"],
    "evaluate": ["-c", "import suspopt; suspopt.evaluate(suspopt.load_problem())"],
    "thesis512": ["-m", "suspopt", "sweep", "--quiet", "--out"],
}


def run(checkout: Path, label: str, scratch: Path) -> float:
    env = dict(os.environ, PYTHONPATH=str(checkout))
    cmd = [sys.executable, *COMMANDS[label]]
    if label == "thesis512":
        out = scratch / f"{checkout.name}-{time.monotonic_ns()}"
        cmd.append(str(out))
    t = time.perf_counter()
    subprocess.run(cmd, check=True, env=env, cwd=checkout, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - t
    if label == "thesis512":
        shutil.rmtree(out, ignore_errors=True)
    return wall


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--base", type=Path, required=True, help="the other checkout")
    ap.add_argument("--repeats", type=int, default=9)
    args = ap.parse_args()
    checkouts = {"base": args.base.resolve(), "this": ROOT}
    times = {(c, lb): [] for c in checkouts for lb in COMMANDS}
    with tempfile.TemporaryDirectory() as scratch:
        for path in checkouts.values():  # warm the compile cache and the OS file cache
            for lb in COMMANDS:
                run(path, lb, Path(scratch))
        for _ in range(args.repeats):
            for lb in COMMANDS:
                for c, path in checkouts.items():
                    times[c, lb].append(run(path, lb, Path(scratch)))
    print(f"median wall time of {args.repeats} runs each, taken in turn [s]")
    print(f"{'command':<12}{'base':>10}{'this':>10}{'this/base':>11}")
    for lb in COMMANDS:
        b, t = statistics.median(times["base", lb]), statistics.median(times["this", lb])
        print(f"{lb:<12}{b:>10.3f}{t:>10.3f}{t / b:>11.3f}")


if __name__ == "__main__":
    main()
