"""Inverse-design benchmark: `suspopt inverse` with 1 and with 8 starts, fresh processes.

Imports, building the graph and the NLP are included. Targets: one start <= 10 s, 8 starts
<= 40 s on this 2-core machine. Prints medians over repeats.

    python benchmarks/bench_inverse.py [--repeats 3]
"""

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    opts = ap.parse_args()
    out = tempfile.mkdtemp()
    for starts in (1, 8):
        times = []
        for _ in range(opts.repeats):
            t = time.perf_counter()
            subprocess.run(
                [sys.executable, str(ROOT / "cli.py"), "inverse", "--targets",
                 str(ROOT / "problems" / "targets_example.toml"), "--starts", str(starts), "--out", out],
                check=True, capture_output=True,
            )  # fmt: skip
            times.append(time.perf_counter() - t)
        print(f"inverse, {starts} start(s), targets_example.toml: median {statistics.median(times):.2f} s")


if __name__ == "__main__":
    main()
