"""``suspopt sweep``: a design of experiments over hardpoint offsets, written to disk.

SIGINT/SIGTERM: the chunk in flight is finished, then exit 130/143 (128 + N). With ``--scheduler``
the chunks run on Dask; a chunk that fails on every attempt there is exit 1 (the finished chunks are
kept for ``--resume``). The figures are drawn by a helper process started first, which imports
matplotlib while this one imports and computes.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from suspopt.cli.analyze import analyze_dir
from suspopt.cli.common import add_convention_arg, add_problem_args, offset_problem
from suspopt.core.validate import printable
from suspopt.errors import ChunkFailed, ProblemError

# suspopt.studies.designs.DESIGNS, written out: that module loads numpy and pandas
# (tests/test_cli_defaults.py checks that the two agree, and the defaults with the library's)
DESIGNS = ("thesis512", "factorial", "lhs", "sobol")
MAX_RANGE_MM = 50.0  # as targets.py holds a design space: beyond it the offsets leave the model's validity
# the library names its keyword arguments in its messages; the command says the options instead
OPTIONS = {"design": "--design", "factors": "--factors", "levels": "--levels", "samples": "--samples",
           "range_mm": "--range", "seed": "--seed", "convention": "--convention", "workers": "--workers",
           "out": "--out", "fmt": "--format", "chunk_size": "--chunk-size",
           "scheduler": "--scheduler"}  # fmt: skip


def add_parser(subparsers):
    p = subparsers.add_parser("sweep", help="design of experiments over hardpoint offsets, to disk")
    add_problem_args(p)
    p.add_argument("--design", choices=DESIGNS, default=DESIGNS[0],
                   help="the design of experiments: the thesis' 512, a full factorial, a Latin hypercube "
                        "or a Sobol sequence")  # fmt: skip
    p.add_argument("--levels", type=int, default=3, help="levels per factor of the factorial design")
    p.add_argument("--samples", type=int, default=512, help="configurations of the lhs and sobol designs")
    p.add_argument(
        "--range", type=float, default=None, metavar="MM", help="offsets span +-MM [mm] (default: 10)"
    )
    p.add_argument("--factors", default=None, help="comma-separated offset names (default: thesis' eight)")
    p.add_argument("--seed", type=int, default=0, help="seed of the lhs and sobol designs, an integer >= 0")
    add_convention_arg(p)
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        help="threads of the mapped graph (per chunk with --scheduler, default 1)",
    )
    p.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="run the chunks on Dask: local:N (N worker processes here) or a scheduler, tcp://host:8786",
    )
    p.add_argument("--format", choices=["parquet", "csv"], default="parquet", help="format of the table")
    p.add_argument("--out", default=None, metavar="DIR", help="output directory (default: results/DESIGN)")
    p.add_argument("--resume", action="store_true", help="keep finished chunks in DIR, compute the rest")
    # the default is suspopt.studies.sweep.run.CHUNK_SIZE (VEHICLE_CHUNK_SIZE for a whole car)
    p.add_argument(
        "--chunk-size", type=int, default=None,
        help="configurations per chunk, the unit of --resume (default 256; 16 for a whole car)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    p.add_argument("--analyze", action="store_true", help="then run suspopt analyze on DIR")
    return p


def run(args) -> int:
    """The sweep, then with ``--analyze`` its analysis."""
    from suspopt.figures.process import FigureProcess

    with FigureProcess() as figures:  # stopped before an analysis, which draws its own figures
        code = _sweep(args, figures)
    if code != 0 or not args.analyze:
        return code
    out = _out(args)
    try:
        return analyze_dir(out, None, quiet=args.quiet)
    except KeyboardInterrupt:
        print(f"interrupted during the analysis; the sweep in {out} is complete", file=sys.stderr)
        return 130


def _out(args) -> Path:
    return Path(args.out or f"results/{args.design}")


def _quiet_dask():
    """Silence Dask's own log (its tracebacks of a lost scheduler among it): suspopt reports what
    matters, in one line. Dask's loggers carry their own handlers, set when it is imported."""
    import logging
    import os

    os.environ.setdefault("DASK_LOGGING__DISTRIBUTED", "error")  # read when Dask is imported
    try:
        import distributed  # noqa: F401 - imported to set up its loggers, then quieted
    except ImportError:  # the sweep says so, naming --scheduler
        return
    for name in [*logging.root.manager.loggerDict, "asyncio", "tornado"]:
        if name.split(".")[0] in ("distributed", "asyncio", "tornado"):
            logging.getLogger(name).setLevel(logging.CRITICAL + 1)


def _sweep(args, figures) -> int:
    from suspopt.core.interrupts import DeferredInterrupts
    from suspopt.io.problem import load_problem
    from suspopt.studies.sweep.run import sweep

    out = _out(args)
    if args.range is not None and args.range > MAX_RANGE_MM:  # NaN and <= 0: the library's message
        raise ProblemError(
            f"--range: +-{args.range:g} mm is beyond +-{MAX_RANGE_MM:g} mm, where the model is no longer "
            "valid (an inverse design's space is held to the same)"
        )
    if args.factors is not None and not any(f.strip() for f in args.factors.split(",")):
        raise ProblemError("--factors: no names given; leave the option out for the design's default factors")
    if args.scheduler and not args.verbose:  # Dask's own log is chatty; suspopt says what matters
        _quiet_dask()
    try:
        with DeferredInterrupts():  # no signal may land inside a CasADi call
            problem = offset_problem(load_problem(args.problem), args.offset)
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
        if sep and key in OPTIONS:
            raise ProblemError(f"{OPTIONS[key]}:{rest}") from None
        raise
    except ChunkFailed as exc:  # only a sweep on Dask raises it: a chunk failed for good
        print(printable(f"error: {exc}"), file=sys.stderr)
        return 1
    return 0
