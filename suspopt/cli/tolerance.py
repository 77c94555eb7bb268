"""``suspopt tolerance``: first-order (and Monte Carlo) scatter of the design factors and SPPs under
hardpoint tolerances."""

from __future__ import annotations

from suspopt.cli.common import (
    add_convention_arg,
    add_problem_args,
    named_as_options,
    offset_problem,
    output_dir,
    parse_offsets,
)
from suspopt.core.validate import printable
from suspopt.errors import ProblemError, check_int

# the library names its keyword arguments in its messages; the command says the options instead
OPTIONS = {
    "scheduler": "--scheduler",
    "monte_carlo": "--monte-carlo",
    "seed": "--seed",
    "convention": "--convention",
}


def add_parser(subparsers):
    p = subparsers.add_parser(
        "tolerance", help="scatter of design factors and SPPs under hardpoint tolerances"
    )
    add_problem_args(p)
    p.add_argument("--tolerances", metavar="T.toml", help="one standard deviation per coordinate [mm]")
    p.add_argument(
        "--monte-carlo", type=int, default=0, metavar="N", help="also N normal samples (0: first order only)"
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the Monte Carlo samples, an integer >= 0")
    add_convention_arg(p)
    p.add_argument("--out", default="results/tolerance", metavar="DIR", help="output directory")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run the Monte Carlo samples on Dask: local:N or tcp://host:8786")  # fmt: skip
    p.add_argument("--quiet", action="store_true", help="no progress bar on a terminal")
    return p


def run(args) -> int:
    from suspopt.io.problem import load_problem
    from suspopt.studies.tolerance import (
        ModelFailure,
        check_monte_carlo,
        load_tolerances,
        tolerance,
        write_outputs,
    )

    if not args.tolerances:
        raise ProblemError("--tolerances: a tolerances file is required (problems/tolerances_example.toml)")
    check_monte_carlo("--monte-carlo", args.monte_carlo)
    check_int("--seed", args.seed, 0)  # numpy's generators take no negative seed
    problem = load_problem(args.problem)
    tol = load_tolerances(args.tolerances, problem)
    offsets = parse_offsets(args.offset, problem)
    offset_problem(problem, args.offset)  # the moved points within the problem's bounds
    out = output_dir(args.out, "--out")  # every input read; the computation not yet started
    try:
        with named_as_options(OPTIONS):
            result = tolerance(problem, tol, offsets=offsets, monte_carlo=args.monte_carlo, seed=args.seed,
                               convention=args.convention, scheduler=args.scheduler,
                               progress=not args.quiet)  # fmt: skip
    except ModelFailure as exc:
        print(printable(f"FAILED: {exc}"))
        return 1
    paths = write_outputs(result, out)
    print(printable(f"{problem.name}  ({problem.source}), tolerances {args.tolerances}"))
    print(result.table())
    if result.samples is not None:
        print(f"Monte Carlo: {len(result.samples)} samples, seed {args.seed}, {result.failed_samples} failed")
    if not result.agree:
        print("WARNING: the linearised chain does not reproduce the forward model's values")
    print("wrote " + ", ".join(map(str, paths)))
    return 0
