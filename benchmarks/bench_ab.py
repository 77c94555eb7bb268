"""Two checkouts against each other, in turn: did a change make suspopt slower to start or to run?

For each checkout (default: this one and ``--base``), fresh processes of

- ``import``: ``import suspopt``;
- ``evaluate``: ``suspopt.evaluate(suspopt.load_problem())`` with the compiled graph cached;
- ``thesis512``: ``python -m suspopt sweep`` into a temporary directory (tables and figures);

are timed from outside, the checkouts and commands taking turns round robin so that a change of
load on a shared machine falls on both alike. Prints the median wall and CPU time of each and the ratios.

    python benchmarks/bench_ab.py --base ../base [--repeats 9]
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
COMMANDS = {
    "import": ["-c", "import suspopt"],
    "evaluate": ["-c", "import suspopt; suspopt.evaluate(suspopt.load_problem())"],
    "thesis512": ["-m", "suspopt", "sweep", "--quiet", "--out"],
}


def _cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def run(checkout: Path, label: str, scratch: Path) -> tuple[float, float]:
    env = dict(os.environ, PYTHONPATH=str(checkout))
    cmd = [sys.executable, *COMMANDS[label]]
    if label == "thesis512":
        out = scratch / f"{checkout.name}-{time.monotonic_ns()}"
        cmd.append(str(out))
    t, c = time.perf_counter(), _cpu()
    subprocess.run(cmd, check=True, env=env, cwd=checkout, stdout=subprocess.DEVNULL)
    wall, cpu = time.perf_counter() - t, _cpu() - c
    if label == "thesis512":
        shutil.rmtree(out, ignore_errors=True)
    return wall, cpu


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
    print(f"medians of {args.repeats} runs each, taken in turn [s]; CPU = user + system of the process")
    head = ("command", "base wall", "this wall", "ratio", "base CPU", "this CPU", "ratio")
    print("".join(f"{h:>10}" if i else f"{h:<12}" for i, h in enumerate(head)))
    for lb in COMMANDS:
        bw, tw = (statistics.median(r[0] for r in times[c, lb]) for c in ("base", "this"))
        bc, tc = (statistics.median(r[1] for r in times[c, lb]) for c in ("base", "this"))
        print(f"{lb:<12}{bw:>10.3f}{tw:>10.3f}{tw / bw:>10.3f}{bc:>10.3f}{tc:>10.3f}{tc / bc:>10.3f}")


if __name__ == "__main__":
    main()
