"""Command line: ``suspopt COMMAND [PROBLEM] [options]`` (also ``python cli.py ...``).

Exit codes: 0 success, 1 the model failed for this geometry or load case, 2 bad input,
3 inverse design: targets unreachable inside the design space, 130 interrupted (Ctrl-C),
143 terminated (SIGTERM).
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import sys
from pathlib import Path

from suspopt import corners
from suspopt.core.units import unit_of
from suspopt.errors import ProblemError, check_int

log = logging.getLogger("suspopt")
EXIT_CODES = """exit codes:
  0    success
  1    the model failed for this geometry or load case (the cause is printed)
  2    bad input (the message names the file or option and the key)
  3    inverse design: the targets cannot be met inside the design space
  130  interrupted (Ctrl-C); a sweep keeps its finished chunks for --resume
  143  terminated (SIGTERM); the same"""


def output_dir(path, key: str) -> Path:
    """:func:`suspopt.problem.output_dir`, imported when a command runs: ``suspopt sweep`` starts
    its figure process before numpy loads."""
    from suspopt.io.problem import output_dir as checked

    return checked(path, key)


def _parse_offsets(items) -> dict:
    from suspopt.corners.hardpoints import parse_offset_name

    offsets = {}
    for item in items or []:
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep:
            raise ProblemError(f"--offset {item!r}: expected NAME=VALUE, e.g. h3_dz_mm=10")
        parse_offset_name(name)
        if name in offsets:
            raise ProblemError(f"--offset {name}: given twice; give each offset once")
        try:
            offsets[name] = float(value)
        except ValueError:
            raise ProblemError(f"--offset {name}: {value!r} is not a number of millimetres") from None
        if not math.isfinite(offsets[name]):
            raise ProblemError(f"--offset {name}: must be a finite number of millimetres, got {value}")
    return offsets


def _finite_option(option: str, value: float, *, positive: bool = False) -> float:
    if not math.isfinite(value):
        raise ProblemError(f"{option}: must be a finite number, got {value}")
    if positive and value <= 0:
        raise ProblemError(f"{option}: must be a positive number of millimetres, got {value:g}")
    return value


def _table(title: str, values: dict) -> str:
    lines = [title]
    for k, v in values.items():
        shown = "failed" if v is None else f"{v:12.4f}"
        lines.append(f"  {k:<28s}{shown:>12s} {unit_of(k)}")
    return "\n".join(lines)


def cmd_evaluate(args) -> int:
    from suspopt.io.problem import load_problem
    from suspopt.model.evaluate import evaluate

    problem = load_problem(args.problem)
    offsets = _parse_offsets(args.offset)
    if args.plot:
        output_dir(args.plot, "--plot")
    result = evaluate(problem, offsets, convention=args.convention)
    if args.plot:
        from suspopt.figures.curves import rack_force_curves

        perf = result.performance
        marks = None
        if result.converged:
            marks = [(perf["ay_at_max_mps2"], perf["slip_at_max_deg"], perf["max_rack_force_N"])]
        from suspopt.model.evaluate import dense_curve

        curve = dense_curve(problem, result.offsets)
        failed = curve.attrs["failed_points"]
        note = f" ({failed} of {failed + len(curve)} points failed, left out)" if failed else ""
        title = problem.name + note
        paths = rack_force_curves([curve], args.plot, marks=marks, title=title)
        log.info("wrote %s", ", ".join(map(str, paths)))
    if args.json:
        print(json.dumps(result.to_dict(), indent=2, allow_nan=False))
    else:
        print(f"{problem.name}  ({problem.source})")
        if result.offsets:
            print("offsets: " + ", ".join(f"{k}={v:g}" for k, v in result.offsets.items()))
        print(_table(f"Design factors ({args.convention})", result.design_factors))
        print(_table("Steering performance", result.performance))
        print("converged" if result.converged else f"FAILED: {result.error}")
    return 0 if result.converged else 1


MAX_TRAVEL_POSITIONS = 10_000  # a finer grid than this is a typo, not a study


def cmd_kinematics(args) -> int:
    """Bump sweep, and optionally a rack and a roll sweep: CSV and PNG each (docs/model.md §2.6)."""
    from suspopt.figures.kinematics import bump_figure, roll_figure, steering_figure
    from suspopt.io.problem import load_problem
    from suspopt.model.kinematic_sweeps import (
        first_failure,
        roll_sweep,
        steering_sweep,
        symmetric_grid,
        travel_curves,
    )

    problem = load_problem(args.problem)
    reach = _finite_option("--travel", args.travel, positive=True)
    step = _finite_option("--step", args.step, positive=True)
    rack = _finite_option("--rack", args.rack)
    sweeps = [("--travel", reach, "--step", step)]
    if args.steer is not None:
        sweeps.append(("--steer", _finite_option("--steer", args.steer, positive=True), "--steer-step",
                       _finite_option("--steer-step", args.steer_step, positive=True)))  # fmt: skip
    if args.roll is not None:
        for option, value in (("--roll", args.roll), ("--roll-step", args.roll_step)):
            if _finite_option(option, value) <= 0:
                raise ProblemError(f"{option}: must be a positive number of degrees, got {value:g}")
        if args.roll >= 90:
            raise ProblemError(f"--roll: must be below 90 degrees, got {args.roll:g}")
        sweeps.append(("--roll", args.roll, "--roll-step", args.roll_step))
    for option, span, step_option, size in sweeps:
        if span / size > MAX_TRAVEL_POSITIONS:
            raise ProblemError(
                f"{step_option}: {size:g} over +-{span:g} ({option}) gives more than "
                f"{MAX_TRAVEL_POSITIONS} positions"
            )
    offsets = _parse_offsets(args.offset)
    out = output_dir(args.out, "--out")
    name = problem.name
    tables = [
        ("kinematics", "bump_travel_mm", travel_curves(problem, offsets, symmetric_grid(reach, step), rack),
         lambda df: bump_figure(df, out, title=f"{name}: kinematics over bump travel")),
    ]  # fmt: skip
    if args.steer is not None:
        df = steering_sweep(problem, offsets, symmetric_grid(args.steer, args.steer_step))
        tables.append(("steering", "rack_travel_mm", df,
                       lambda df: steering_figure(df, out, title=f"{name}: rack sweep")))  # fmt: skip
    if args.roll is not None:
        df = roll_sweep(problem, offsets, symmetric_grid(args.roll, args.roll_step))
        tables.append(("roll", "roll_deg", df, lambda df: roll_figure(df, out, title=f"{name}: body roll")))
    failed = False
    for stem, index, df, figure in tables:
        df.to_csv(out / f"{stem}.csv", index=False)
        figure(df)
        print(f"wrote {out / (stem + '.csv')} and {out / (stem + '.png')} ({len(df)} positions)")
        message = first_failure(df, index)
        if message:
            print(f"{stem}: {message}")
            failed = True
    return 1 if failed else 0


def cmd_tyre(args) -> int:
    """Fy and Mz of a .tir file against slip, per load and camber: tyre.csv and tyre.png (ISO-W)."""
    import os

    import numpy as np
    import pandas as pd
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from suspopt.tyres.mf61 import steady_state
    from suspopt.tyres.tir import read_tir

    max_points = 100_000  # a grid larger than this is a typo, not a tyre check

    def numbers(text, option):
        values = []
        for item in text.split(","):
            try:
                v = float(item)
            except ValueError:
                raise ProblemError(f"{option}: {item.strip()!r} is not a number") from None
            if not math.isfinite(v):
                raise ProblemError(f"{option}: must be finite numbers, got {item.strip()}")
            values.append(v)
        return values

    def slips(text):
        if ":" not in text:
            return numbers(text, "--slip")
        parts = text.split(":")
        if len(parts) != 3:
            raise ProblemError(f"--slip {text!r}: a range is FROM:TO:STEP in degrees, e.g. -15:15:0.5")
        a, b, step = numbers(",".join(parts), "--slip")
        if step <= 0 or b < a:
            raise ProblemError(f"--slip {text!r}: needs FROM <= TO and a positive STEP")
        n = int(math.floor((b - a) / step * (1 + 1e-12) + 1e-9))
        if n + 1 > max_points:
            raise ProblemError(f"--slip {text!r}: more than {max_points} slip angles")
        return list(np.round(a + step * np.arange(n + 1), 12))

    tyre = read_tir(args.file)
    fz = numbers(args.fz, "--fz") if args.fz else [tyre.fnomin_n * k for k in (0.5, 1.0, 1.5)]
    if min(fz) <= 0:
        raise ProblemError(f"--fz: loads must be positive newtons, got {min(fz):g}")
    slip = slips(args.slip)
    camber = numbers(args.camber, "--camber")
    pressure = tyre.inflation_pressure_pa if args.pressure is None else args.pressure
    if not (math.isfinite(pressure) and pressure > 0):
        raise ProblemError(f"--pressure: must be a positive number of pascals, got {pressure:g}")
    if len(fz) * len(slip) * len(camber) > max_points:
        raise ProblemError(f"--fz/--slip/--camber: more than {max_points} points")
    out = output_dir(args.out, "--out")

    grid = np.array([(f, s, g) for f in fz for g in camber for s in slip])
    r = steady_state(tyre, grid[:, 0], np.radians(grid[:, 1]), np.radians(grid[:, 2]), pressure)
    df = pd.DataFrame({"fz_N": grid[:, 0], "slip_deg": grid[:, 1], "camber_deg": grid[:, 2],
                       "fy_N": r.fy, "mz_Nm": r.mz})  # fmt: skip
    tmp = out / ".tyre.csv.tmp"
    df.to_csv(tmp, index=False)
    os.replace(tmp, out / "tyre.csv")  # atomic: a reader never sees half a table

    fig = Figure(figsize=(7.0, 7.2))
    FigureCanvasAgg(fig)
    ax_fy, ax_mz = fig.subplots(2, 1, sharex=True)
    for (f, g), part in df.groupby(["fz_N", "camber_deg"], sort=False):
        label = f"Fz {f:g} N, camber {g:g} deg"
        ax_fy.plot(part["slip_deg"], part["fy_N"], lw=1.3, label=label)
        ax_mz.plot(part["slip_deg"], part["mz_Nm"], lw=1.3, label=label)
    ax_fy.set_ylabel("lateral force Fy [N]")
    ax_mz.set_ylabel("aligning moment Mz [N·m]")
    ax_mz.set_xlabel("slip angle [deg]")
    for ax in (ax_fy, ax_mz):
        ax.grid(True, alpha=0.4)
        ax.axhline(0.0, color="k", lw=0.6)
    ax_fy.legend(fontsize=7)
    name = Path(args.file).name
    title = f"{name}: FITTYP {tyre.fittyp}, TYRESIDE {tyre.tyreside}, {pressure / 1e3:g} kPa, ISO-W axes"
    fig.suptitle(title, fontsize=9)
    fig.subplots_adjust(left=0.13, right=0.97, bottom=0.08, top=0.94, hspace=0.08)
    tmp = out / ".tyre.png.tmp"
    fig.savefig(tmp, dpi=120, format="png")
    os.replace(tmp, out / "tyre.png")
    print(f"wrote {out / 'tyre.csv'} and {out / 'tyre.png'} ({len(df)} points)")
    return 0


def cmd_sweep(args) -> int:
    """Run a sweep. SIGINT/SIGTERM: the chunk in flight is finished, then exit 130/143 (128 + N).

    With ``--scheduler`` the chunks run on Dask; a chunk that fails on every attempt there is
    exit 1 (the finished chunks are kept for ``--resume``). The figures are drawn by a helper
    process started first, which imports matplotlib while this one imports and computes.
    """
    from suspopt.figures.process import FigureProcess

    with FigureProcess() as figures:  # stopped before an analysis, which draws its own figures
        code = _sweep(args, figures)
    if code != 0 or not args.analyze:
        return code
    out = _sweep_out(args)
    try:
        return _analyze_dir(out, None, quiet=args.quiet)
    except KeyboardInterrupt:
        print(f"interrupted during the analysis; the sweep in {out} is complete", file=sys.stderr)
        return 130


def _sweep_out(args) -> Path:
    return Path(args.out or f"results/{args.design}")


def _sweep(args, figures) -> int:
    from suspopt.io.problem import load_problem
    from suspopt.studies.sweep.run import DeferredInterrupts, sweep

    # the library names its keyword arguments in its messages; say the options instead
    options = {"design": "--design", "factors": "--factors", "levels": "--levels", "samples": "--samples",
               "range_mm": "--range", "seed": "--seed", "convention": "--convention", "workers": "--workers",
               "out": "--out", "fmt": "--format", "chunk_size": "--chunk-size",
               "scheduler": "--scheduler"}  # fmt: skip
    out = _sweep_out(args)
    if args.scheduler and not args.verbose:  # Dask's own log is chatty; suspopt says what matters
        import os

        os.environ.setdefault("DASK_LOGGING__DISTRIBUTED", "error")  # read when Dask is imported
    try:
        with DeferredInterrupts():  # no signal may land inside a CasADi call
            problem = load_problem(args.problem).with_offsets(_parse_offsets(args.offset))
            df = sweep(
                problem, args.design, factors=args.factors, levels=args.levels, samples=args.samples,
                range_mm=args.range, seed=args.seed, convention=args.convention, workers=args.workers,
                out=out, fmt=args.format, resume=args.resume, progress=not args.quiet,
                chunk_size=args.chunk_size, scheduler=args.scheduler, figures=figures,
            )  # fmt: skip
            failed = int((~df["converged"]).sum())
            manifest = json.loads((out / "manifest.json").read_text())
            if not args.quiet:
                print(
                    f"{len(df)} configurations ({failed} failed) in {manifest['wall_time_s']:.2f} s -> "
                    f"{out / ('sweep.' + args.format)}"
                )
            if len(df) and failed == len(df):  # nothing computed: as evaluate, exit 1 with the cause
                print(
                    f"FAILED: every configuration failed; the first: {df['error'].iloc[0]}", file=sys.stderr
                )
                return 1
    except KeyboardInterrupt as exc:  # SweepInterrupted names the signal
        import signal

        signum = getattr(exc, "signum", signal.SIGINT)
        done = len(list((out / "chunks").glob("rows_*.parquet")))
        print(
            f"interrupted ({signal.Signals(signum).name}): {done} finished chunks kept in {out}; "
            "rerun with --resume",
            file=sys.stderr,
        )
        return 128 + signum
    except ProblemError as exc:
        key, sep, rest = str(exc).partition(":")
        if sep and key in options:
            raise ProblemError(f"{options[key]}:{rest}") from None
        raise
    except RuntimeError as exc:
        if type(exc).__name__ != "ChunkFailed":  # only a sweep on Dask raises it; not imported here
            raise
        print(f"error: {exc}", file=sys.stderr)
        return 1
    return 0


def _analyze_dir(results, out: Path | None, responses=None, factors=None, degree=4, quiet=False,
                 with_model=False):  # fmt: skip
    """One sweep directory (a Path): its analysis, by default into RESULTS_DIR/analysis. Several (a
    list of Paths): the pooled study and the cross-type test into ``out`` (``degree``: at most 2)."""

    import pandas as pd

    from suspopt.io.problem import load_problem
    from suspopt.report.analysis import write_report
    from suspopt.statistics.analysis import analyze

    several = isinstance(results, list | tuple)
    dirs = list(results) if several else [results]
    tables = []
    for results in dirs:
        table = next((results / f for f in ("sweep.parquet", "sweep.csv") if (results / f).exists()), None)
        if table is None:
            raise ProblemError(
                f"{results}: no sweep.parquet or sweep.csv (run suspopt sweep --out {results})"
            )
        problem_file = results / "problem.toml"
        if with_model and not problem_file.exists():
            raise ProblemError(
                f"{results}: no problem.toml, the sweep's problem that --with-model runs the model on"
            )
        tables.append(table)
    if several and out is None:
        raise ProblemError("--out: several sweep directories need --out DIR for their cross-type report")
    # the output directory first: a bad one fails now, not after the computation
    out = output_dir(out or results / "analysis", "--out")
    frames = []
    for table in tables:
        try:
            if table.suffix == ".parquet":
                df = pd.read_parquet(table)
            else:
                df = pd.read_csv(table, keep_default_na=True)
        except (OSError, ValueError, UnicodeDecodeError) as exc:  # pyarrow's errors are both
            kind = "Parquet" if table.suffix == ".parquet" else "CSV"
            raise ProblemError(f"{table}: not a readable {kind} table ({str(exc).splitlines()[0]})") from None
        frames.append(df)
    if several:  # label each population by its problem's suspension type (or its offsets, or its folder)
        import tomllib

        from suspopt.report.analysis import write_cross_type_report
        from suspopt.statistics.analysis import cross_type, suspension_of_table

        kinds, problems = [], {}
        for results, df in zip(dirs, frames, strict=True):
            problem_file = results / "problem.toml"
            kind = suspension_of_table(df) or results.name
            if problem_file.exists():
                try:
                    doc = tomllib.loads(problem_file.read_text())
                    kind = doc.get("suspension", {}).get("type", corners.DEFAULT)
                except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
                    raise ProblemError(f"{problem_file}: not a readable problem file ({exc})") from None
            kinds.append(str(kind))
        labels = [k if kinds.count(k) == 1 else f"{k} ({d.name})" for k, d in zip(kinds, dirs, strict=True)]
        if len(set(labels)) < len(labels):
            labels = [f"{lb} {i + 1}" for i, lb in enumerate(labels)]
        for lb, results in zip(labels, dirs, strict=True):
            if (results / "problem.toml").exists():
                problems[lb] = load_problem(results / "problem.toml")
        try:
            study = cross_type(
                dict(zip(labels, frames, strict=True)), responses=responses, factors=factors,
                degrees=tuple(range(1, min(degree, 2) + 1)), problems=problems, with_model=with_model,
            )  # fmt: skip
        except ProblemError as exc:
            raise ProblemError(f"{', '.join(map(str, tables))}: {exc}") from None
        write_cross_type_report(study, out, {lb: str(t) for lb, t in zip(labels, tables, strict=True)})
        if not quiet:
            sizes = ", ".join(f"{lb}: {len(f)} configurations" for lb, f in zip(labels, frames, strict=True))
            print(f"analysed {sizes} across types -> {out / 'report.html'}")
        return 0
    problem = load_problem(problem_file) if with_model else None
    try:
        analysis = analyze(df, responses=responses, factors=factors, degree=degree, problem=problem,
                           with_model=with_model)  # fmt: skip
    except ProblemError as exc:
        raise ProblemError(f"{table}: {exc}") from None
    write_report(analysis, out, source=str(table))
    if not quiet:
        print(f"analysed {len(df) - analysis.n_failed} of {len(df)} configurations -> {out / 'report.html'}")
    return 0


def _names(text):
    return [t.strip() for t in text.split(",") if t.strip()] if text else None


def cmd_analyze(args) -> int:
    from suspopt.statistics.analysis import CROSS_DEGREES, DEGREES

    several = len(args.results) > 1
    if several and args.degree is not None and args.degree not in CROSS_DEGREES:
        raise ProblemError(
            f"--degree: across suspension types the models are of degree {CROSS_DEGREES[0]} to "
            f"{CROSS_DEGREES[-1]} (fitted on one type, a higher degree fits its rows and extrapolates wildly "
            f"to the other's), got {args.degree}"
        )
    degree = (CROSS_DEGREES[-1] if several else 4) if args.degree is None else args.degree
    if degree not in DEGREES:
        raise ProblemError(f"--degree: must be in {DEGREES.start}..{DEGREES.stop - 1}, got {degree}")
    results = [Path(r) for r in args.results] if several else Path(args.results[0])
    return _analyze_dir(results, Path(args.out) if args.out else None, _names(args.responses),
                        _names(args.factors), degree, with_model=args.with_model)  # fmt: skip


def cmd_inverse(args) -> int:
    from suspopt.io.problem import load_problem
    from suspopt.studies.optimise.inverse import inverse, write_outputs
    from suspopt.studies.optimise.targets import load_targets
    from suspopt.studies.tolerance import check_monte_carlo

    if not args.targets:
        raise ProblemError("--targets: a targets file is required (see problems/targets_example.toml)")
    # the library's checks, under the options' names and before any file is read
    check_int("--starts", args.starts, 1)
    check_int("--seed", args.seed, 0)
    check_monte_carlo("--monte-carlo", args.monte_carlo)
    if args.problem and (Path(args.out) / "problem.toml").resolve() == Path(args.problem).resolve():
        raise ProblemError(
            f"--out {args.out}: inverse writes its optimised problem.toml there, which is the problem "
            f"file given ({args.problem}); choose another --out"
        )
    problem = load_problem(args.problem).with_offsets(_parse_offsets(args.offset))
    targets = load_targets(args.targets)
    tol = None
    if args.tolerances:
        from suspopt.studies.tolerance import load_tolerances

        tol = load_tolerances(args.tolerances, problem.suspension)
    elif targets.robust:
        from suspopt.studies.optimise.inverse import _needs_tolerances

        raise ProblemError(_needs_tolerances(targets))
    out = output_dir(args.out, "--out")  # every input read; the computation not yet started
    result = inverse(problem, targets, starts=args.starts, seed=args.seed, convention=args.convention,
                     tolerances=tol, monte_carlo=args.monte_carlo)  # fmt: skip
    write_outputs(result, problem, out)
    runs = [s for s in result.starts if s["ipopt_status"] != "not run"]
    ok = sum(s["ipopt_status"] == "Solve_Succeeded" for s in runs)
    rejected = sum(not s["accepted"] for s in runs)
    print(f"{result.status}: {result.message}")
    print(
        f"{args.starts} starts, {len(runs)} IPOPT runs ({ok} converged, {rejected} rejected by the "
        f"forward check), {result.iterations} IPOPT iterations, {result.wall_time_s:.2f} s"
    )
    if result.chosen:
        print(f"design: {result.chosen}")
    if result.offsets_mm:
        print("offsets: " + ", ".join(f"{k}={v:+.3f}" for k, v in result.offsets_mm.items()))
    for e in result.targets:
        want = f"{e['target']:g}" if "target" in e else f"[{e['min']}, {e['max']}]"
        if want == "[None, None]":
            want = "any"  # a bare scatter requirement
        got = "failed" if e["achieved"] is None else f"{e['achieved']:.4f}"
        verdict = "met" if e["met"] else "MISSED"
        if e.get("sigmas") is not None:
            want += f" +-{e['sigmas']:g}s"
        if e.get("sigma_max") is not None:
            want += f" s<={e['sigma_max']:g}"
        print(f"  {e['kind']:<10s} {e['name']:<28s} want {want:<16s} got {got:<12s} {verdict}")
    if result.scatter:

        def _num(v):
            return "-" if v is None else f"{v:.4f}"

        mc = result.scatter.get("monte_carlo")
        head = f"scatter under {args.tolerances}: sigma first order"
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
    print(f"wrote {out / 'inverse.json'}")
    return {"solved": 0, "unreachable": 3}.get(result.status, 1)


def cmd_tolerance(args) -> int:
    """First-order (and Monte Carlo) scatter of the design factors and SPPs under hardpoint tolerances."""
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
    problem = load_problem(args.problem)
    tol = load_tolerances(args.tolerances, problem.suspension)
    out = output_dir(args.out, "--out")  # every input read; the computation not yet started
    try:
        result = tolerance(problem, tol, offsets=_parse_offsets(args.offset), monte_carlo=args.monte_carlo,
                           seed=args.seed, convention=args.convention, scheduler=args.scheduler)  # fmt: skip
    except ModelFailure as exc:
        print(f"FAILED: {exc}")
        return 1
    paths = write_outputs(result, out)
    print(f"{problem.name}  ({problem.source}), tolerances {args.tolerances}")
    print(result.table())
    if result.samples is not None:
        print(f"Monte Carlo: {len(result.samples)} samples, seed {args.seed}, {result.failed_samples} failed")
    if not result.agree:
        print("WARNING: the linearised chain does not reproduce the forward model's values")
    print("wrote " + ", ".join(map(str, paths)))
    return 0


def cmd_pareto(args) -> int:
    """Pareto front between two quantities by epsilon-constraint IPOPT solves: pareto.csv, pareto.png."""
    from suspopt.io.problem import load_problem
    from suspopt.studies.optimise.pareto import (
        MAX_POINTS,
        ModelFailure,
        pareto,
        parse_objectives,
        write_outputs,
    )
    from suspopt.studies.optimise.targets import load_targets

    objectives = parse_objectives(args.objectives)
    check_int("--points", args.points, 2, MAX_POINTS)
    check_int("--starts", args.starts, 1)
    check_int("--seed", args.seed, 0)
    check_int("--cloud", args.cloud, 0)
    problem = load_problem(args.problem).with_offsets(_parse_offsets(args.offset))
    targets = load_targets(args.targets, require_targets=False) if args.targets else None
    out = output_dir(args.out, "--out")  # every input read; the computation not yet started
    try:
        result = pareto(problem, objectives, targets, points=args.points, starts=args.starts, seed=args.seed,
                        convention=args.convention, cloud=args.cloud)  # fmt: skip
    except ModelFailure as exc:
        print(f"FAILED: {exc}")
        return 1
    paths = write_outputs(result, out, title=f"{problem.name}: Pareto front")
    o1, o2 = objectives
    heads = [f"{o.name} ({o.sense})" for o in objectives]
    print(f"{'point':>5s} {heads[0]:>34s} {heads[1]:>34s}  status")
    for _, r in result.points.iterrows():
        a, b = r[o1.name], r[o2.name]
        shown = [("failed" if not math.isfinite(v) else f"{v:.4f}") for v in (a, b)]
        verdict = "on the front" if r["on_front"] else f"NOT ON THE FRONT: {r['reason']}"
        print(f"{int(r['point']):>5d} {shown[0]:>34s} {shown[1]:>34s}  {verdict}")
    n_on = int(result.points["on_front"].sum())
    print(f"{n_on} of {len(result.points)} points on the front, {result.iterations} IPOPT iterations, "
          f"{result.wall_time_s:.2f} s")  # fmt: skip
    print("wrote " + ", ".join(map(str, paths)))
    return 0 if n_on == len(result.points) else 1


def build_parser() -> argparse.ArgumentParser:
    from suspopt._version import __version__

    p = argparse.ArgumentParser(
        prog="suspopt", description=__doc__.splitlines()[0], epilog=EXIT_CODES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )  # fmt: skip
    p.add_argument("--version", action="version", version=f"suspopt {__version__}")
    p.add_argument("-v", "--verbose", action="store_true", help="log progress to stderr")
    sub = p.add_subparsers(dest="command", required=True)

    def problem_arg(sp):
        sp.add_argument(
            "problem",
            nargs="?",
            default=None,
            help="problem TOML (default: embedded thesis problem)",
        )
        sp.add_argument(
            "--offset",
            action="append",
            metavar="NAME=MM",
            help="hardpoint offset, e.g. h3_dz_mm=10 (repeatable)",
        )

    e = sub.add_parser("evaluate", help="design factors and steering performance of one configuration")
    problem_arg(e)
    e.add_argument("--convention", choices=["iso", "thesis"], default="iso")
    e.add_argument("--json", action="store_true", help="print JSON instead of a table")
    e.add_argument("--plot", metavar="DIR", help="write rack force vs ay and vs slip as PNG")
    e.set_defaults(func=cmd_evaluate)

    s = sub.add_parser("sweep", help="design of experiments over hardpoint offsets, to disk")
    problem_arg(s)
    s.add_argument("--design", choices=["thesis512", "factorial", "lhs", "sobol"], default="thesis512")
    s.add_argument("--levels", type=int, default=3, help="factorial levels per factor")
    s.add_argument("--samples", type=int, default=512, help="configurations of lhs and sobol")
    s.add_argument("--range", type=float, default=None, metavar="MM", help="offsets span +-MM (default 10)")
    s.add_argument("--factors", default=None, help="comma-separated offset names (default: thesis' eight)")
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--convention", choices=["iso", "thesis"], default="iso")
    s.add_argument(
        "--workers",
        type=int,
        default=None,
        help="threads of the mapped graph (per chunk with --scheduler, default 1)",
    )
    s.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="run the chunks on Dask: local:N (N worker processes here) or a scheduler, tcp://host:8786",
    )
    s.add_argument("--format", choices=["parquet", "csv"], default="parquet")
    s.add_argument("--out", default=None, metavar="DIR", help="default results/DESIGN")
    s.add_argument("--resume", action="store_true", help="keep finished chunks in DIR, compute the rest")
    s.add_argument("--chunk-size", type=int, default=256, help="configurations per chunk")
    s.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    s.add_argument("--analyze", action="store_true", help="then run suspopt analyze on DIR")
    s.set_defaults(func=cmd_sweep)

    an = sub.add_parser("analyze", help="statistics and report of a sweep's results, or across types")
    an.add_argument("results", metavar="RESULTS_DIR", nargs="+",
                    help="a sweep directory; several (e.g. a McPherson and a double wishbone sweep): "
                         "the pooled study with the type as a factor, each type's models predicting the "
                         "other's")  # fmt: skip
    an.add_argument("--responses", default=None, help="comma-separated performance names (default all)")
    an.add_argument("--factors", default=None, help="comma-separated design factors (default the six)")
    an.add_argument("--degree", type=int, default=None,
                    help="polynomial degree of the thesis' models (default 4); across types the highest "
                         "degree, 1 or 2 (default 2)")  # fmt: skip
    an.add_argument("--out", default=None, metavar="DIR",
                    help="default RESULTS_DIR/analysis; required with several directories")  # fmt: skip
    an.add_argument("--with-model", action="store_true",
                    help="also run the model on RESULTS_DIR/problem.toml: local and Sobol sensitivities, "
                         "extended factors, a +-20 mm Latin hypercube, both conventions; across types: "
                         "camber gain and bump steer of every row as extra factors")  # fmt: skip
    an.set_defaults(func=cmd_analyze)

    inv = sub.add_parser("inverse", help="IPOPT finds hardpoint offsets that meet target performance")
    problem_arg(inv)
    inv.add_argument("--targets", metavar="TARGETS.toml", help="targets, constraints and design space")
    inv.add_argument("--starts", type=int, default=8, help="multi-start count")
    inv.add_argument("--seed", type=int, default=0)
    inv.add_argument("--convention", choices=["iso", "thesis"], default="iso")
    inv.add_argument(
        "--tolerances",
        metavar="T.toml",
        help="hardpoint tolerances for scatter requirements (sigmas, sigma_max) and the sigma report",
    )
    inv.add_argument(
        "--monte-carlo",
        type=int,
        default=200,
        metavar="N",
        help="samples of the Monte Carlo check at the solution (with --tolerances; 0: none)",
    )
    inv.add_argument("--out", default="results/inverse", metavar="DIR")
    inv.set_defaults(func=cmd_inverse)

    k = sub.add_parser("kinematics", help="bump, rack and roll sweeps as Lotus prints them, CSV and PNG")
    problem_arg(k)
    k.add_argument("--out", default="results/kinematics", metavar="DIR")
    k.add_argument("--travel", type=float, default=100.0, help="bump travel (contact point) each way [mm]")
    k.add_argument("--step", type=float, default=2.0, help="travel step [mm]")
    k.add_argument("--rack", type=float, default=0.0, help="rack travel held [mm]")
    k.add_argument(
        "--steer", type=float, default=None, metavar="MM", help="rack sweep each way [mm]: steering.csv"
    )
    k.add_argument("--steer-step", type=float, default=2.0, metavar="MM", help="rack sweep step [mm]")
    k.add_argument(
        "--roll", type=float, default=None, metavar="DEG", help="body roll each way [deg]: roll.csv"
    )
    k.add_argument("--roll-step", type=float, default=0.5, metavar="DEG", help="roll step [deg]")
    k.set_defaults(func=cmd_kinematics)

    ty = sub.add_parser("tyre", help="Fy and Mz of a .tir tyre file against slip, CSV and PNG (ISO-W)")
    ty.add_argument("file", metavar="FILE.tir", help="TYDEX property file, Magic Formula 6.1 or 6.2")
    ty.add_argument("--fz", default=None, metavar="N,...", help="loads [N] (default FNOMIN x 0.5, 1, 1.5)")
    ty.add_argument(
        "--slip",
        default="-15:15:0.5",
        metavar="DEG,... | A:B:STEP",
        help="slip angles [deg]; a value starting with '-' needs '=', e.g. --slip=-15:15:0.5",
    )
    ty.add_argument(
        "--camber", default="0", metavar="DEG,...", help="inclination angles [deg], e.g. --camber=-2,0,2"
    )
    ty.add_argument("--pressure", type=float, default=None, metavar="PA", help="pressure (default INFLPRES)")
    ty.add_argument("--out", default="results/tyre", metavar="DIR")
    ty.set_defaults(func=cmd_tyre)

    tol = sub.add_parser("tolerance", help="scatter of design factors and SPPs under hardpoint tolerances")
    problem_arg(tol)
    tol.add_argument("--tolerances", metavar="T.toml", help="one standard deviation per coordinate [mm]")
    tol.add_argument("--monte-carlo", type=int, default=0, metavar="N", help="also N normal samples")
    tol.add_argument("--seed", type=int, default=0, help="seed of the Monte Carlo samples")
    tol.add_argument("--convention", choices=["iso", "thesis"], default="iso")
    tol.add_argument("--out", default="results/tolerance", metavar="DIR")
    tol.add_argument("--scheduler", default=None, metavar="ADDRESS",
                     help="run the Monte Carlo samples on Dask: local:N or tcp://host:8786")  # fmt: skip
    tol.set_defaults(func=cmd_tolerance)

    par = sub.add_parser("pareto", help="Pareto front between two SPPs or design factors (IPOPT)")
    problem_arg(par)
    par.add_argument("--objectives", required=True, metavar="NAME:min,NAME:max", help="the two objectives")
    par.add_argument("--targets", metavar="T.toml", help="constraints and design space (ranges only)")
    par.add_argument("--points", type=int, default=10, help="points on the front, both ends included")
    par.add_argument("--starts", type=int, default=4, help="multi-start count of each end of the front")
    par.add_argument("--cloud", type=int, default=500, help="random designs drawn under the front")
    par.add_argument("--seed", type=int, default=0)
    par.add_argument("--convention", choices=["iso", "thesis"], default="iso")
    par.add_argument("--out", default="results/pareto", metavar="DIR")
    par.set_defaults(func=cmd_pareto)
    return p


def main(argv=None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse: 2 for usage errors, 0 for --help
        return int(exc.code or 0)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING, format="%(message)s")
    try:
        return args.func(args)
    except ProblemError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


def main_exit():
    """The ``suspopt`` command: :func:`main`, its exit code, and a quick exit."""
    try:
        code = main()
        sys.stdout.flush()
    except BrokenPipeError:  # the reader closed the pipe (suspopt ... | head): not an error of ours
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        code = 0
    # Python's last garbage collection at exit walks every object pandas, CasADi and matplotlib
    # made (0.05-0.1 s); frozen objects are skipped, and the process ends anyway
    import gc

    gc.freeze()
    sys.exit(code)
