"""``suspopt kc``: the K&C rig's compliance tests of the problem's corner with its bushings
([bushings.JOINT], docs/model.md §12): body held, loads at the wheel from -P to +P; kc.csv (every
point), kc_values.csv (the rig's numbers) and the two figures."""

from __future__ import annotations

import json
import logging

from suspopt.cli.common import add_problem_args, finite_option, offset_problem, output_dir

log = logging.getLogger("suspopt")
MAX_FORCE_N = 2e4
MAX_MOMENT_NM = 2e3
UNITS = {"_deg_per_kNm": "deg/(kN·m)", "_deg_per_kN": "deg/kN", "_mm_per_kN": "mm/kN"}


def add_parser(subparsers):
    p = subparsers.add_parser("kc", help="K&C rig: compliance steer, camber and compliance under wheel loads")
    add_problem_args(p)
    p.add_argument("--lateral-N", type=float, default=2000.0, metavar="N",
                   help=f"lateral force amplitude at the contact patch [N], in (0, {MAX_FORCE_N:g}]")
    p.add_argument("--aligning-Nm", type=float, default=200.0, metavar="NM",
                   help=f"aligning moment amplitude [N·m], in (0, {MAX_MOMENT_NM:g}]")
    p.add_argument("--longitudinal-N", type=float, default=2000.0, metavar="N",
                   help="longitudinal force amplitude at the contact point and at the wheel centre [N], "
                        f"in (0, {MAX_FORCE_N:g}]")
    p.add_argument("--points", type=int, default=21, help="points per test from -P to +P, 3..201")
    p.add_argument("--axle", choices=("front", "rear"), default="front",
                   help="the corner on the rig: the front (default) or, of a whole-car problem, the rear "
                        "with its [rear.bushings.JOINT] (its toe link's inner joint fixed; no --offset)")
    p.add_argument("--out", default="results/kc", metavar="DIR",
                   help="output directory for kc.csv, kc_values.csv and the two figures")
    p.add_argument("--json", action="store_true", help="print the rig's values as JSON")
    return p  # fmt: skip


def _amplitude(key, value, high):
    from suspopt.errors import ProblemError

    value = finite_option(key, value)
    if not 0 < value <= high:
        raise ProblemError(f"{key}: must be in (0, {high:g}], got {value:g}")
    return value


def run(args) -> int:
    import pandas as pd

    from suspopt.corners.hardpoints import flat_m
    from suspopt.errors import ProblemError
    from suspopt.figures.kc import kc_figures
    from suspopt.io.problem import load_problem
    from suspopt.model.compliant import KCRig, kc_tests

    lateral = _amplitude("--lateral-N", args.lateral_N, MAX_FORCE_N)
    aligning = _amplitude("--aligning-Nm", args.aligning_Nm, MAX_MOMENT_NM)
    longitudinal = _amplitude("--longitudinal-N", args.longitudinal_N, MAX_FORCE_N)
    if not 3 <= args.points <= 201:
        raise ProblemError(f"--points: must be in 3..201, got {args.points}")
    problem = load_problem(args.problem)
    tables = "[bushings.JOINT]"
    if args.axle == "rear":
        from dataclasses import replace

        from suspopt.io.problem import rear_corner_problem

        if args.offset:
            raise ProblemError("--offset: the rear corner's hardpoints and bushing rates are not design "
                               "variables; leave it out with --axle rear")  # fmt: skip
        problem = replace(rear_corner_problem(problem), bushings=problem.load_case.rear.bushings)
        tables = "[rear.bushings.JOINT]"
    if not problem.bushings:
        raise ProblemError(f"{problem.source}: no {tables} tables: a rigid corner on a rig held at "
                           "its body does not move (see problems/thesis_mcpherson_bushings.toml)")
    config = offset_problem(problem, args.offset)
    out = output_dir(args.out, "--out")
    table, values, converged = kc_tests(KCRig(config), flat_m(config.hardpoints_mm), lateral, aligning,
                                        longitudinal, args.points)
    if not converged:  # a slope from loads the rig did not hold is no number
        values = dict.fromkeys(values)
    table.to_csv(out / "kc.csv", index=False)
    pd.DataFrame({"value": list(values), "number": list(values.values())}).to_csv(
        out / "kc_values.csv", index=False)
    paths = [out / "kc.csv", out / "kc_values.csv"]
    if converged:
        lat, ali = (table[table.test == t] for t in ("lateral", "aligning"))
        paths += kc_figures(
            (lat.load / 1e3, lat.toe_deg, lat.camber_deg), (ali.load / 1e3, ali.toe_deg, ali.camber_deg),
            (values["lateral_steer_deg_per_kN"], values["aligning_steer_deg_per_kNm"]), out,
            title=problem.name,
        )
    (log.info if args.json else print)("wrote " + ", ".join(map(str, paths)))
    if args.json:
        print(json.dumps({"values": values, "converged": converged}, indent=2))
    else:
        print(f"K&C rig, body held, ±{lateral:g} N lateral, ±{aligning:g} N·m aligning, "
              f"±{longitudinal:g} N longitudinal")
        for k, v in values.items():
            unit = next(u for suffix, u in UNITS.items() if k.endswith(suffix))
            print(f"  {k:<44s}{'-' if v is None else f'{v:12.4f}':>12s} {unit}")
        if not converged:
            print("note: the rig's equilibrium did not converge at every load; no values, no figures")
    return 0 if converged else 1
