"""Time of one `evaluate` on the embedded thesis problem: cold (graph built) and warm.

Cold runs each start a fresh Python process, so imports and the graph build are included.
Prints medians over repeats; run `python benchmarks/bench_evaluate.py`.
"""

import statistics
import subprocess
import sys
import time

COLD = (
    "import time; t = time.perf_counter(); import suspopt; "
    "suspopt.evaluate(suspopt.load_problem()); print(time.perf_counter() - t)"
)


def main(repeats: int = 5):
    cold = [
        float(subprocess.run([sys.executable, "-c", COLD], capture_output=True, text=True, check=True).stdout)
        for _ in range(repeats)
    ]
    import suspopt

    problem = suspopt.load_problem()
    suspopt.evaluate(problem)
    warm = []
    for i in range(20 * repeats):
        t = time.perf_counter()
        suspopt.evaluate(problem, {"h3_dz_mm": (i % 21) - 10})
        warm.append(time.perf_counter() - t)
    print(f"evaluate, cold process (imports + graph + slip table): median {statistics.median(cold):.3f} s")
    print(f"evaluate, warm (graph cached): median {statistics.median(warm) * 1e3:.2f} ms")


if __name__ == "__main__":
    main()
