"""What several commands share: the problem and offset options, the convention option, input checks.

Importing this module must stay cheap (no numpy, pandas or CasADi): every command's parser uses it.
"""

from __future__ import annotations

import math
from pathlib import Path

from suspopt.errors import ProblemError

# suspopt.core.geometry.CONVENTIONS, written out: that module loads CasADi (tests/test_cli_defaults.py)
CONVENTIONS = ("iso", "thesis")


def add_problem_args(parser) -> None:
    """The optional problem file and the repeatable ``--offset NAME=MM``."""
    parser.add_argument(
        "problem",
        nargs="?",
        default=None,
        help="problem TOML (default: embedded thesis problem)",
    )
    parser.add_argument(
        "--offset",
        action="append",
        metavar="NAME=MM",
        help="hardpoint offset [mm], e.g. h3_dz_mm=10, or a bushing rate's change [%%], e.g. "
        "h1_radial_pct=20 (repeatable; default: none)",
    )


def add_convention_arg(parser) -> None:
    """``--convention``, the design-factor sign convention."""
    parser.add_argument(
        "--convention", choices=CONVENTIONS, default=CONVENTIONS[0],
        help="sign convention of the design factors: iso (ISO 8855) or thesis (the thesis' signs)",
    )  # fmt: skip


def output_dir(path, key: str) -> Path:
    """:func:`suspopt.io.problem.output_dir`, imported when a command runs: ``suspopt sweep`` starts
    its figure process before numpy loads."""
    from suspopt.io.files import output_dir as checked

    return checked(path, key)


def parse_offsets(items, problem=None) -> dict:
    """The ``--offset NAME=VALUE`` options as ``{name: millimetres}`` (a bushing rate's
    ``JOINT_radial_pct`` or ``JOINT_axial_pct``: percent), each name checked (and, given the
    ``problem``, checked to move a point of its corner type or to be one of its rates); messages
    name ``--offset``."""
    from suspopt.corners.hardpoints import check_offsets_fit, parse_offset_name, parse_rate_name

    offsets = {}
    for item in items or []:
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep:
            raise ProblemError(f"--offset {item!r}: expected NAME=VALUE, e.g. h3_dz_mm=10")
        rate = parse_rate_name(name) is not None
        unit = "percent" if rate else "millimetres"
        if not rate:
            try:
                parse_offset_name(name)
            except ProblemError as exc:
                raise ProblemError(f"--offset {exc}") from None
        if name in offsets:
            raise ProblemError(f"--offset {name}: given twice; give each offset once")
        try:
            offsets[name] = float(value)
        except ValueError:
            raise ProblemError(f"--offset {name}: {value!r} is not a number of {unit}") from None
        if not math.isfinite(offsets[name]):
            raise ProblemError(f"--offset {name}: must be a finite number of {unit}, got {value}")
    if problem is not None:
        moves, _ = problem.split_offsets(offsets, "--offset ")
        check_offsets_fit(moves, problem.suspension, "--offset")
    return offsets


def finite_option(option: str, value: float, *, positive: bool = False) -> float:
    """``value`` of ``option`` if finite (and, with ``positive``, above zero millimetres)."""
    if not math.isfinite(value):
        raise ProblemError(f"{option}: must be a finite number, got {value}")
    if positive and value <= 0:
        raise ProblemError(f"{option}: must be a positive number of millimetres, got {value:g}")
    return value


def offset_problem(problem, items):
    """The problem moved by the ``--offset`` options, checked against its corner type and the
    problem's own bounds (a message from the moved problem says it came from --offset)."""
    offsets = parse_offsets(items, problem)
    try:
        return problem.with_offsets(offsets)
    except ProblemError as exc:
        given = " ".join(f"--offset {k}={v:g}" for k, v in offsets.items())
        raise ProblemError(f"{exc} (the problem moved by {given})") from None


class named_as_options:
    """Within it, a :class:`ProblemError` whose message starts with a library keyword of
    ``options`` (``scheduler: ...``) is raised again under the option's name (``--scheduler: ...``):
    a command's messages speak of its options, not of the Python arguments behind them."""

    def __init__(self, options: dict):
        self.options = options

    def __enter__(self):
        return self

    def __exit__(self, kind, exc, tb):
        if kind is not None and issubclass(kind, ProblemError):
            key, sep, rest = str(exc).partition(":")
            if sep and key in self.options:
                raise ProblemError(f"{self.options[key]}:{rest}") from None
        return False
