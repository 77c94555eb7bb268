"""Command line: ``suspopt COMMAND [PROBLEM] [options]`` (also ``python cli.py ...``).

One module per command, each with ``add_parser(subparsers)`` (returns its parser) and
``run(args) -> int`` (the exit code); :mod:`suspopt.cli.common` holds what they share. The
command modules import the library inside ``run``, so building the parser stays cheap.

Exit codes: 0 success, 1 the model failed for this geometry or load case, 2 bad input,
3 inverse design: targets unreachable inside the design space, 130 interrupted (Ctrl-C),
143 terminated (SIGTERM).
"""

from __future__ import annotations

import argparse
import logging
import sys

from suspopt.cli import analyze, evaluate, inverse, kinematics, pareto, sweep, tolerance, tyre
from suspopt.errors import ProblemError

COMMANDS = (evaluate, sweep, analyze, inverse, kinematics, tyre, tolerance, pareto)  # in --help's order
EXIT_CODES = """exit codes:
  0    success
  1    the model failed for this geometry or load case (the cause is printed)
  2    bad input (the message names the file or option and the key)
  3    inverse design: the targets cannot be met inside the design space
  130  interrupted (Ctrl-C); a sweep keeps its finished chunks for --resume
  143  terminated (SIGTERM); the same"""


def build_parser() -> argparse.ArgumentParser:
    """The ``suspopt`` parser: the global options and one sub-parser per command of COMMANDS."""
    from suspopt._version import __version__

    p = argparse.ArgumentParser(
        prog="suspopt", description=__doc__.splitlines()[0], epilog=EXIT_CODES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )  # fmt: skip
    p.add_argument("--version", action="version", version=f"suspopt {__version__}")
    p.add_argument("-v", "--verbose", action="store_true", help="log progress to stderr")
    sub = p.add_subparsers(dest="command", required=True)
    for command in COMMANDS:
        command.add_parser(sub).set_defaults(func=command.run)
    return p


def main(argv=None) -> int:
    """Parse ``argv`` (default sys.argv), run the command and return its exit code."""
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
    except KeyboardInterrupt as exc:  # SweepInterrupted names its signal: 130 for SIGINT, 143 for SIGTERM
        import signal

        signum = getattr(exc, "signum", signal.SIGINT)
        print(f"interrupted ({signal.Signals(signum).name})", file=sys.stderr)
        return 128 + signum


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
