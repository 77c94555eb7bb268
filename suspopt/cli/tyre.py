"""``suspopt tyre``: Fy and Mz of a .tir file against slip, per load and camber: tyre.csv and tyre.png
(ISO-W axes)."""

from __future__ import annotations

import math

from suspopt.cli.common import output_dir
from suspopt.errors import ProblemError

MAX_POINTS = 100_000  # a grid larger than this is a typo, not a tyre check


# Plausible ranges of the command's inputs: beyond them the Magic Formula extrapolates into
# numbers no tyre makes (Fy = 4e54 N at Fz = 1e30 N)
MAX_LOAD_FNOMIN = 10.0  # loads up to 10 x FNOMIN
MAX_SLIP_DEG = 89.0  # the wheel still rolls forward
MAX_CAMBER_DEG = 45.0
PRESSURE_PA = (1e4, 1e7)


def add_parser(subparsers):
    p = subparsers.add_parser("tyre", help="Fy and Mz of a .tir tyre file against slip, CSV and PNG (ISO-W)")
    p.add_argument(
        "file", metavar="FILE.tir",
        help="TYDEX property file, Magic Formula 6.1 or 6.2; a bare name such as PacejkaBook_Defaults "
             "is also looked for among the tyres shipped with suspopt",
    )  # fmt: skip
    p.add_argument(
        "--fz", default=None, metavar="N,...",
        help=f"vertical loads [N], each in (0, {MAX_LOAD_FNOMIN:g} x FNOMIN] (default: FNOMIN x 0.5, 1, 1.5)",
    )  # fmt: skip
    p.add_argument(
        "--slip",
        default="-15:15:0.5",
        metavar="DEG,... | A:B:STEP",
        help=f"slip angles [deg] within +-{MAX_SLIP_DEG:g}, a list or FROM:TO:STEP (default: %(default)s); "
        "a value starting with '-' needs '=', e.g. --slip=-15:15:0.5",
    )
    p.add_argument(
        "--camber", default="0", metavar="DEG,...",
        help=f"inclination angles [deg] within +-{MAX_CAMBER_DEG:g} (default: %(default)s), "
             "e.g. --camber=-2,0,2",
    )  # fmt: skip
    p.add_argument(
        "--pressure", type=float, default=None, metavar="PA",
        help=f"inflation pressure [Pa], {PRESSURE_PA[0]:g}..{PRESSURE_PA[1]:g} "
             "(default: the file's INFLPRES)",
    )  # fmt: skip
    p.add_argument("--out", default="results/tyre", metavar="DIR",
                   help="output directory for tyre.csv and tyre.png (default: %(default)s)")  # fmt: skip
    return p


def _numbers(text: str, option: str) -> list:
    """The comma-separated finite numbers of ``option``."""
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


def _slips(text: str) -> list:
    """``--slip``: a list of angles, or FROM:TO:STEP with both ends included."""
    import numpy as np

    if ":" not in text:
        return _numbers(text, "--slip")
    parts = text.split(":")
    if len(parts) != 3:
        raise ProblemError(f"--slip {text!r}: a range is FROM:TO:STEP in degrees, e.g. -15:15:0.5")
    a, b, step = _numbers(",".join(parts), "--slip")
    if step <= 0 or b < a:
        raise ProblemError(f"--slip {text!r}: needs FROM <= TO and a positive STEP")
    n = int(math.floor((b - a) / step * (1 + 1e-12) + 1e-9))
    if n + 1 > MAX_POINTS:
        raise ProblemError(f"--slip {text!r}: more than {MAX_POINTS} slip angles")
    return list(np.round(a + step * np.arange(n + 1), 12))


def _within(option: str, values: list, limit: float, unit: str) -> list:
    for v in values:
        if abs(v) > limit:
            raise ProblemError(f"{option}: {v:g} {unit} is outside the plausible range +-{limit:g} {unit}")
    return values


def run(args) -> int:

    from suspopt.figures.tyre import tyre_curves
    from suspopt.io.files import write_csv_atomic
    from suspopt.tyres.mf61 import curve_table, implausible_curves, tyre_path
    from suspopt.tyres.tir import read_tir

    tyre = read_tir(tyre_path(args.file, "<command line>", key=None))
    fz = _numbers(args.fz, "--fz") if args.fz else [tyre.fnomin_n * k for k in (0.5, 1.0, 1.5)]
    if min(fz) <= 0:
        raise ProblemError(f"--fz: loads must be positive newtons, got {min(fz):g}")
    fz_max = MAX_LOAD_FNOMIN * tyre.fnomin_n
    if max(fz) > fz_max:
        raise ProblemError(
            f"--fz: {max(fz):g} N is beyond the plausible {fz_max:g} N ({MAX_LOAD_FNOMIN:g} x the file's "
            f"FNOMIN = {tyre.fnomin_n:g} N)"
        )
    slip = _within("--slip", _slips(args.slip), MAX_SLIP_DEG, "deg")
    camber = _within("--camber", _numbers(args.camber, "--camber"), MAX_CAMBER_DEG, "deg")
    pressure = tyre.inflation_pressure_pa if args.pressure is None else args.pressure
    if not (math.isfinite(pressure) and pressure > 0):
        raise ProblemError(f"--pressure: must be a positive number of pascals, got {pressure:g}")
    if not PRESSURE_PA[0] <= pressure <= PRESSURE_PA[1]:
        raise ProblemError(
            f"--pressure: {pressure:g} Pa is outside the plausible range "
            f"{PRESSURE_PA[0]:g}..{PRESSURE_PA[1]:g} Pa (in pascals: 220 kPa is --pressure 220000)"
        )
    if len(fz) * len(slip) * len(camber) > MAX_POINTS:
        raise ProblemError(f"--fz/--slip/--camber: more than {MAX_POINTS} points")
    out = output_dir(args.out, "--out")

    df = curve_table(tyre, fz, slip, camber, pressure)
    why = implausible_curves(df, tyre)
    if why:
        print(f"FAILED: {tyre.source.name}: {why}; nothing written")
        return 1
    write_csv_atomic(df, out / "tyre.csv")
    name = tyre.source.name
    title = f"{name}: FITTYP {tyre.fittyp}, TYRESIDE {tyre.tyreside}, {pressure / 1e3:g} kPa, ISO-W axes"
    tyre_curves(df, out / "tyre.png", title=title)
    print(f"wrote {out / 'tyre.csv'} and {out / 'tyre.png'} ({len(df)} points)")
    return 0
