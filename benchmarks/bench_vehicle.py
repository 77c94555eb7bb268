"""The whole car beside the axle: `evaluate` warm and a thesis512 sweep end to end, in one run.

Issue #20's target: the whole car (problems/thesis_vehicle.toml) at most 4x the axle
(problems/thesis_mcpherson.toml, the same front corner) per configuration. The car's file has a
steering system (#21), whose weave each evaluation runs: the car is timed with its c-factor alone
(#20's comparison) and with the system, beside the axle given the same system. Both sweeps run in
this process with the figures drawn here, into temporary directories; both graphs run compiled
(loaded from the cache after the first run on a machine): the axle's mapped over a chunk on its
default threads, the whole car's configurations split between threads, each share in lockstep
(each Newton iteration of a round's solves one call of its compiled function mapped over them).
Every problem is first swept once untimed: a process's first sweep also loads what later ones
reuse (the axle's compiled mapped graph, matplotlib's fonts and caches: about 1.3 ms a configuration
of the axle's 3 ms), which the car, swept after the axle, would otherwise be spared.
Run `python benchmarks/bench_vehicle.py [--repeats N] [--runs K] [--cold]`: with K runs each prints
its rows, then the median of the K runs' ratios (each run times every problem in turn, so a ratio
is of one moment's load); ``--cold`` skips the untimed sweeps (what this benchmark compared before).
"""

import argparse
import statistics
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PROBLEMS = {"axle": ROOT / "problems" / "thesis_mcpherson.toml",
            "vehicle": ROOT / "problems" / "thesis_vehicle.toml"}  # fmt: skip


def warm_evaluate(problem, repeats: int) -> float:
    """Median seconds of one evaluate with the graph built (h3 moved by -10..10 mm)."""
    import suspopt

    suspopt.evaluate(problem)
    times = []
    for i in range(repeats):
        t = time.perf_counter()
        suspopt.evaluate(problem, {"h3_dz_mm": (i % 21) - 10})
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def thesis512(problem) -> float:
    """Seconds of a thesis512 sweep end to end (tables, curves, figures, manifest)."""
    import suspopt

    with tempfile.TemporaryDirectory() as out:
        t = time.perf_counter()
        suspopt.sweep(problem, "thesis512", out=out)
        return time.perf_counter() - t


def problems():
    """The axle and the whole car, each without and with the car's steering system (whose weave
    every evaluation then runs): issue #20's ratio is the car's c-factor alone against the axle;
    like for like, both with the steering system."""
    from dataclasses import replace

    import suspopt
    from suspopt.loadcases.steering import Steering

    axle, car = (suspopt.load_problem(PROBLEMS[k]) for k in ("axle", "vehicle"))
    system = car.load_case.steering
    bare = Steering(rack_travel_per_rev_mm=system.rack_travel_per_rev_mm)
    return {
        "axle": axle,
        "axle + steering": replace(axle, steering=replace(system, speed_kph=car.vehicle.speed_kph)),
        "car, c-factor": replace(car, load_case=replace(car.load_case, steering=bare)),
        "car + steering": car,
    }


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=10, help="warm evaluates per load case")
    parser.add_argument("--runs", type=int, default=1, help="runs of every problem, then the medians")
    parser.add_argument("--cold", action="store_true", help="no untimed first sweep of each problem")
    args = parser.parse_args()
    pairs = (("car, c-factor", "axle", "issue #20's ratio, target at most 4x"),
             ("car + steering", "axle + steering", "both with the steering system"))
    cases = problems()
    if not args.cold:
        for p in cases.values():
            thesis512(p)
    ratios = {car: [] for car, _, _ in pairs}
    for run in range(args.runs):
        if args.runs > 1:
            print(f"run {run + 1} of {args.runs}")
        rows = {kind: (warm_evaluate(p, args.repeats), thesis512(p)) for kind, p in cases.items()}
        for kind, (warm, sweep_s) in rows.items():
            print(f"{kind:16s} evaluate warm {warm * 1e3:9.1f} ms   thesis512 {sweep_s:8.2f} s "
                  f"= {sweep_s / 512 * 1e3:8.2f} ms per configuration")  # fmt: skip
        for car, axle, what in pairs:
            (axle_warm, axle_sweep), (car_warm, car_sweep) = rows[axle], rows[car]
            ratios[car].append(car_sweep / axle_sweep)
            print(f"{car} / {axle}: evaluate warm {car_warm / axle_warm:.1f}x, per configuration in a sweep "
                  f"{car_sweep / axle_sweep:.1f}x ({what})")  # fmt: skip
    if args.runs > 1:
        for car, axle, what in pairs:
            runs = ", ".join(f"{r:.2f}" for r in ratios[car])
            median = statistics.median(ratios[car])
            print(f"{car} / {axle}, per configuration in a sweep: median {median:.2f}x "
                  f"of {args.runs} runs ({runs}; {what})")  # fmt: skip


if __name__ == "__main__":
    main()
