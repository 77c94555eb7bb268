"""``suspopt weave``: the quasi-static weave of ISO 13674-1 (ay from -a to +a and back at the
problem's speed): weave.csv, the two cross-plots and the characteristic values."""

from __future__ import annotations

import json
import logging

from suspopt.cli.common import add_problem_args, finite_option, offset_problem, output_dir

log = logging.getLogger("suspopt")
WEAVE_AY_MPS2 = 2.0  # suspopt.model.weave.WEAVE_AY_MPS2, written out: the parser stays cheap
MAX_WEAVE_AY_MPS2 = 15.0


def add_parser(subparsers):
    p = subparsers.add_parser("weave", help="quasi-static weave: steering-wheel torque and angle against ay")
    add_problem_args(p)
    p.add_argument("--weave-ay", type=float, default=WEAVE_AY_MPS2, metavar="MPS2",
                   help=f"the weave's amplitude a [m/s²], in (0, {MAX_WEAVE_AY_MPS2:g}]")  # fmt: skip
    p.add_argument("--points", type=int, default=41, help="points per half branch (0 to a), 5..2000")
    p.add_argument("--out", default="results/weave", metavar="DIR",
                   help="output directory for weave.csv and the two cross-plots")  # fmt: skip
    p.add_argument("--json", action="store_true", help="print the characteristic values as JSON")
    return p


def run(args) -> int:
    from suspopt.core.units import unit_of
    from suspopt.errors import ProblemError
    from suspopt.figures.weave import weave_figures
    from suspopt.io.problem import load_problem
    from suspopt.model.weave import weave

    amplitude = finite_option("--weave-ay", args.weave_ay)
    if not 0 < amplitude <= MAX_WEAVE_AY_MPS2:
        raise ProblemError(f"--weave-ay: must be in (0, {MAX_WEAVE_AY_MPS2:g}] m/s², got {amplitude:g}")
    if not 5 <= args.points <= 2000:
        raise ProblemError(f"--points: must be in 5..2000, got {args.points}")
    problem = load_problem(args.problem)
    config = offset_problem(problem, args.offset)
    out = output_dir(args.out, "--out")
    result = weave(config, config.design_vector(), amplitude, args.points)
    result.table.to_csv(out / "weave.csv", index=False)
    paths = [out / "weave.csv"]
    if result.converged:
        title = f"{problem.name}: weave ±{amplitude:g} m/s² at {result.speed_kph:g} km/h"
        paths += weave_figures(result.table, result.values, out, title=title)
    (log.info if args.json else print)("wrote " + ", ".join(map(str, paths)))
    if args.json:
        print(json.dumps({"values": result.values, "converged": result.converged, "notes": result.notes,
                          "weave_ay_mps2": amplitude, "speed_kph": result.speed_kph}, indent=2))  # fmt: skip
    else:
        print(f"Weave ±{amplitude:g} m/s² at {result.speed_kph:g} km/h (quasi-static)")
        for k, v in result.values.items():
            shown = "n/a" if v is None else f"{v:12.4f}"
            print(f"  {k:<40s}{shown:>12s} {unit_of(k)}")
        for note in result.notes:
            print(f"note: {note}")
    return 0 if result.converged else 1
