"""``suspopt evaluate``: the design factors and steering performance of one configuration."""

from __future__ import annotations

import json
import logging

from suspopt.cli.common import add_convention_arg, add_problem_args, offset_problem, output_dir, parse_offsets
from suspopt.core.units import unit_of
from suspopt.core.validate import printable

log = logging.getLogger("suspopt")


def add_parser(subparsers):
    p = subparsers.add_parser("evaluate", help="design factors and steering performance of one configuration")
    add_problem_args(p)
    add_convention_arg(p)
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.add_argument("--plot", metavar="DIR", help="write rack force vs ay and vs slip as PNG")
    return p


def _table(title: str, values: dict) -> str:
    lines = [title]
    width = max([28, *(len(k) + 2 for k in values)])
    for k, v in values.items():
        shown = "failed" if v is None else f"{v:12.4f}"
        lines.append(f"  {k:<{width}s}{shown:>12s} {unit_of(k)}")
    return "\n".join(lines)


def run(args) -> int:
    from suspopt.io.problem import load_problem
    from suspopt.model.evaluate import dense_curve, evaluate

    problem = load_problem(args.problem)
    offsets = parse_offsets(args.offset, problem)
    offset_problem(problem, args.offset)  # the moved points within the problem's bounds
    if args.plot:
        output_dir(args.plot, "--plot")
    result = evaluate(problem, offsets, convention=args.convention)
    if args.plot and problem.load_case.kind == "vehicle":
        from suspopt.figures.vehicle import vehicle_figures

        perf = result.performance
        peak = (perf["ay_at_max_mps2"], perf["max_rack_force_N"])
        paths = vehicle_figures(
            result.curve, args.plot, maximum=None if None in peak else peak, title=problem.name
        )
        (log.info if args.json else print)("wrote " + ", ".join(map(str, paths)))
    elif args.plot:
        from suspopt.figures.curves import rack_force_curves

        perf = result.performance
        marks = None
        if result.converged:
            marks = [(perf["ay_at_max_mps2"], perf["slip_at_max_deg"], perf["max_rack_force_N"])]
        curve = dense_curve(problem, result.offsets)
        failed = curve.attrs["failed_points"]
        note = f" ({failed} of {failed + len(curve)} points failed, left out)" if failed else ""
        paths = rack_force_curves([curve], args.plot, marks=marks, title=problem.name + note)
        log.info("wrote %s", ", ".join(map(str, paths)))
    if args.json:
        print(json.dumps(result.to_dict(), indent=2, allow_nan=False))
    else:
        print(printable(f"{problem.name}  ({problem.source})"))
        if result.offsets:
            print("offsets: " + ", ".join(f"{k}={v:g}" for k, v in result.offsets.items()))
        print(_table(f"Design factors ({args.convention})", result.design_factors))
        print(_table("Steering performance", result.performance))
        print(result.summary)
    return 0 if result.converged else 1
