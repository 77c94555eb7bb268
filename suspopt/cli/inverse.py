"""``suspopt inverse``: IPOPT finds hardpoint offsets that meet target performance."""

from __future__ import annotations

from pathlib import Path

from suspopt.cli.common import add_convention_arg, add_problem_args, offset_problem, output_dir
from suspopt.errors import ProblemError, check_int

MAX_STARTS = 1000  # IPOPT runs of one inverse design; more is a typo, not a study


def add_parser(subparsers):
    p = subparsers.add_parser("inverse", help="IPOPT finds hardpoint offsets that meet target performance")
    add_problem_args(p)
    p.add_argument("--targets", metavar="TARGETS.toml", help="targets, constraints and design space")
    p.add_argument("--starts", type=int, default=8, help="IPOPT starts, an integer >= 1")
    p.add_argument("--seed", type=int, default=0, help="seed of the random starts, an integer >= 0")
    add_convention_arg(p)
    p.add_argument(
        "--tolerances",
        metavar="T.toml",
        help="hardpoint tolerances for scatter requirements (sigmas, sigma_max) and the sigma report",
    )
    p.add_argument(
        "--monte-carlo",
        type=int,
        default=200,  # DEFAULT_MONTE_CARLO of suspopt.studies.optimise.inverse, which loads CasADi
        metavar="N",
        help="samples of the Monte Carlo check at the solution (with --tolerances; 0: none)",
    )
    p.add_argument("--out", default="results/inverse", metavar="DIR", help="output directory")
    return p


def run(args) -> int:
    from suspopt.core.interrupts import DeferredInterrupts
    from suspopt.io.problem import load_problem
    from suspopt.studies.optimise.inverse import inverse, write_outputs
    from suspopt.studies.optimise.targets import load_targets
    from suspopt.studies.tolerance import check_monte_carlo

    if not args.targets:
        raise ProblemError("--targets: a targets file is required (see problems/targets_example.toml)")
    # the library's checks, under the options' names and before any file is read
    check_int("--starts", args.starts, 1, MAX_STARTS)
    check_int("--seed", args.seed, 0)
    check_monte_carlo("--monte-carlo", args.monte_carlo)
    if args.problem and (Path(args.out) / "problem.toml").resolve() == Path(args.problem).resolve():
        raise ProblemError(
            f"--out {args.out}: inverse writes its optimised problem.toml there, which is the problem "
            f"file given ({args.problem}); choose another --out"
        )
    problem = offset_problem(load_problem(args.problem), args.offset)
    targets = load_targets(args.targets)
    tol = None
    if args.tolerances:
        from suspopt.studies.tolerance import load_tolerances

        tol = load_tolerances(args.tolerances, problem)
    elif targets.robust:
        from suspopt.studies.optimise.robust import needs_tolerances

        raise ProblemError(needs_tolerances(targets))
    out = output_dir(args.out, "--out")  # every input read; the computation not yet started
    with DeferredInterrupts():  # Ctrl-C stops IPOPT at its next iteration: exit 130 (143)
        result = inverse(problem, targets, starts=args.starts, seed=args.seed, convention=args.convention,
                         tolerances=tol, monte_carlo=args.monte_carlo)  # fmt: skip
    write_outputs(result, problem, out)
    _print_result(result, args.starts, args.tolerances)
    print(f"wrote {out / 'inverse.json'}")
    if result.offsets_mm:
        from suspopt.cli.view import view_of_result

        view_of_result(problem, result.offsets_mm, out, "the inverse design")
    return {"solved": 0, "unreachable": 3}.get(result.status, 1)


def _num(v) -> str:
    return "-" if v is None else f"{v:.4f}"


def wanted(e: dict) -> str:
    """What a target or constraint asks for, as an engineer writes it: ``1900 N``, ``>= 700 N/deg``,
    ``12.5..13.5 deg``, with its scatter requirement (``+-3 sigma``, ``sigma <= 20 N``)."""
    from suspopt.core.units import unit_of

    unit = unit_of(e["name"])
    unit = f" {unit}" if unit else ""
    lo, hi = e.get("min"), e.get("max")
    if "target" in e:
        text = f"{e['target']:g}{unit}"
    elif lo is not None and hi is not None:
        text = f"{lo:g}..{hi:g}{unit}"
    elif lo is not None:
        text = f">= {lo:g}{unit}"
    elif hi is not None:
        text = f"<= {hi:g}{unit}"
    else:
        text = "any"  # a bare scatter requirement
    if e.get("sigmas") is not None:
        text += f" +-{e['sigmas']:g} sigma"
    if e.get("sigma_max") is not None:
        text += f", sigma <= {e['sigma_max']:g}{unit}"
    return text


def _print_result(result, starts: int, tolerances: str | None) -> None:
    """The outcome: the runs, the design, each target and, with tolerances, its scatter."""
    runs = [s for s in result.starts if s["ipopt_status"] != "not run"]
    ok = sum(s["ipopt_status"] == "Solve_Succeeded" for s in runs)
    rejected = sum(not s["accepted"] for s in runs)
    print(f"{result.status}: {result.message}")
    print(
        f"{starts} starts, {len(runs)} IPOPT runs ({ok} converged, {rejected} rejected by the "
        f"forward check), {result.iterations} IPOPT iterations, {result.wall_time_s:.2f} s"
    )
    if result.chosen:
        print(f"design: {result.chosen}")
    if result.offsets_mm:
        print("offsets: " + ", ".join(f"{k}={v:+.3f}" for k, v in result.offsets_mm.items()))
    if result.rates:
        print("bushing rates: " + ", ".join(f"{k}={v['change_pct']:+.3f} % ({v['N_per_mm']:.6g} N/mm)"
                                            for k, v in result.rates.items()))  # fmt: skip
    wants = [wanted(e) for e in result.targets]
    width = max([16, *map(len, wants)])
    for e, want in zip(result.targets, wants, strict=True):
        got = "failed" if e["achieved"] is None else f"{e['achieved']:.4f}"
        verdict = "met" if e["met"] else "MISSED"
        print(f"  {e['kind']:<10s} {e['name']:<28s} want {want:<{width}s} got {got:<12s} {verdict}")
    if result.scatter:
        mc = result.scatter.get("monte_carlo")
        head = f"scatter under {tolerances}: sigma first order"
        if mc:
            head += f", Monte Carlo ({mc['samples']} samples, seed {mc['seed']}, {mc['failed']} failed)"
        print(head)
        for e in result.targets:
            line = f"  {e['name']:<28s} sigma {_num(e['sigma'])}"
            if mc:
                line += f"  MC mean {_num(e['mean_monte_carlo'])} sigma {_num(e['sigma_monte_carlo'])}"
            if e.get("band") is not None:
                lo, hi = e["band"]
                verdict = "inside" if e["band_inside"] else "OUTSIDE"
                line += f"  band +-{e['sigmas']:g}s [{lo:.4f}, {hi:.4f}] {verdict}"
                if e.get("band_monte_carlo") is not None:
                    lo, hi = e["band_monte_carlo"]
                    share = 100 * e["inside_share_monte_carlo"]
                    line += f", MC band [{lo:.4f}, {hi:.4f}], {share:.1f} % of the samples in range"
            print(line)
    for a in result.active:
        print(f"  active: {a.get('bound', a.get('constraint'))} at its {a['at']}")
