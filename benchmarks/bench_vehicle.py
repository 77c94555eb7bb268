"""The whole car against the front axle, per configuration, in one run.

- ``evaluate``: ``suspopt.evaluate`` warm (graphs built, the first call not timed) on the axle
  problem (problems/thesis_mcpherson.toml) and on the whole car (problems/thesis_vehicle.toml),
  the same front corner;
- ``per configuration``: the axle's thesis512 sweep (in process, compiled graph cached) divided
  by its 512 rows, against the whole car's curve (its grid and the grip search) on the first
  ``--configs`` rows of the same design, one after the other (the whole car has no batched sweep
  yet).

Prints medians and the ratio; the issue's target is the whole car at most 4x the axle per
configuration.

    python benchmarks/bench_vehicle.py [--repeats 5] [--configs 16]
"""

import argparse
import statistics
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _median_time(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--configs", type=int, default=16)
    args = parser.parse_args()

    import suspopt
    from suspopt.corners.hardpoints import flat_m
    from suspopt.model.vehicle import vehicle_curve
    from suspopt.studies.designs import make_design

    axle = suspopt.load_problem(ROOT / "problems" / "thesis_mcpherson.toml")
    car = suspopt.load_problem(ROOT / "problems" / "thesis_vehicle.toml")
    for p in (axle, car):
        suspopt.evaluate(p)  # build (and compile) the graphs first
    t_axle = _median_time(lambda: suspopt.evaluate(axle), args.repeats)
    t_car = _median_time(lambda: suspopt.evaluate(car), args.repeats)
    print(f"evaluate warm: axle {t_axle * 1e3:.1f} ms, whole car {t_car * 1e3:.1f} ms, "
          f"ratio {t_car / t_axle:.1f}")  # fmt: skip

    suspopt.sweep(axle, "thesis512")  # compiled graph cached
    t_sweep = _median_time(lambda: suspopt.sweep(axle, "thesis512"), max(1, args.repeats // 2))
    design = make_design("thesis512")[: args.configs]
    rows = [flat_m(car.with_offsets(dict(row)).hardpoints_mm) for _, row in design.iterrows()]

    def curves():
        for hp in rows:
            vehicle_curve(car, hp)

    t_curves = _median_time(curves, max(1, args.repeats // 2))
    per_axle, per_car = t_sweep / 512, t_curves / len(rows)
    print(f"per configuration: axle {per_axle * 1e3:.2f} ms (thesis512 sweep {t_sweep:.2f} s / 512), "
          f"whole car {per_car * 1e3:.1f} ms ({len(rows)} curves), "
          f"ratio {per_car / per_axle:.0f}")  # fmt: skip


if __name__ == "__main__":
    main()
