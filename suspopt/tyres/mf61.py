"""Steady-state Magic Formula 6.1: lateral force Fy and aligning moment Mz at zero longitudinal slip.

The equations are those of Pacejka, *Tire and Vehicle Dynamics*, 3rd ed. (2012), §4.3.2
(numbers 4.E1-4.E78), with the departures from the book that TNO MF-Tyre 6.1 makes and MFeval
(validated against MF-Tyre 6.1.2) documents, taken from Besselink, Schmeitz and Pacejka (2010),
"An improved Magic Formula/Swift tyre model that can handle inflation pressure changes",
Vehicle System Dynamics 48 (numbers A..):

- no alpha*/gamma* corrections: the slip angle and the inclination enter as they are (MF-Tyre
  does not use alpha* = tan(alpha) or gamma* = sin(gamma)), and the low-speed reductions are off;
- the digressive friction factor with A_mu = 1, so lambda'_mu = lambda*_mu (4.E8);
- Bt with QBZ4·gamma + QBZ5·|gamma| (A58, not 4.E40), Dt with QDZ3·gamma, no absolute value
  (A60, not 4.E43), s with the unscaled FNOMIN (A56), the trail t multiplied by LFZO;
- the pneumatic-trail moment Mz' = -t·Fy' uses Fy' = Fy0 at gamma = 0 (4.E74 with Gyk = 1);
- epsilon = 1e-6 wherever the book adds it against division by zero, with the sign of the
  quantity it protects (sign 0 taken as +1);
- turn slip off (all zeta = 1), curvature factors capped at E <= 1 as MF-Tyre does.

Fy and Mz are the combined-slip results (4.E58, 4.E71) evaluated at kappa = 0, as MF-Tyre
reports them for a free-rolling wheel. At kappa = 0 the combined equations reduce exactly:
Gyk = 1 and SVyk = 0, so Fy = Fy0; the equivalent slips alpha_r,eq and alpha_t,eq equal
alpha_r and alpha_t; but Mz keeps the residual moment Mzr and the moment s·Fx of the
longitudinal force, where Fx = Gxa·Fx0 at kappa = 0 is non-zero when the file has longitudinal
shifts (SHx, SVx). ``tests/mf61_reference.py`` evaluates the unreduced equations at kappa = 0.

Inputs are not saturated to the file's ranges (FZMIN..FZMAX, ALPMIN..ALPMAX, CAMMIN..CAMMAX,
PRESMIN..PRESMAX): the functions stay smooth for a Newton solver, and the caller keeps its
inputs inside the ranges. The wheel rolls forward (Vx > 0) at the file's LONGVL unless given;
the speed enters only through cos(alpha') (4.E6, 4.E6a) and the slip speed of the LMUV decay.

Axes are ISO-W (x forward in the wheel plane, y left, z up, origin at the contact point); the
tyre is the one the file describes, on the side its TYRESIDE names. Units: N, N·m, rad, Pa, m/s.
Every function takes an array namespace ``xp``: numpy (the default) or :mod:`suspopt.core.maths` for
CasADi symbols; no Python branch depends on a value, so one code serves the graph and the tests.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from suspopt.core.validate import finite
from suspopt.errors import ProblemError
from suspopt.tyres.base import TyreModel, magic

if TYPE_CHECKING:  # the reader is imported where a file is read, not by every problem
    from suspopt.tyres.tir import TyreFile

EPSILON = 1e-6  # MF-Tyre's guard against division by zero (MFeval: epsilon = 1e-6)


@dataclass
class SteadyState:
    """Forces and moments of one evaluation, ISO-W axes."""

    fy: object  # lateral force Fy [N]
    mz: object  # aligning moment Mz [N·m]
    fx: object  # longitudinal force at kappa = 0 [N] (from the shifts; enters Mz through s)
    kya: object  # cornering stiffness Kya = dFy0/dalpha_y at alpha_y = 0 [N/rad]
    trail: object  # pneumatic trail t [m]
    mzr: object  # residual aligning moment Mzr [N·m]


INCLINATIONS = ("kinematics", "zero")  # camber from the wheel's pose, or forced to zero to compare


@dataclass(frozen=True)
class MF61(TyreModel):
    """A tyre of a TNO/TYDEX property file (FITTYP 61 or 62), in ISO-W axes (docs/model.md §4.2).

    The file describes the tyre on the side its TYRESIDE names; the other wheel runs its mirror
    image, Fy(a, g) = -Fy_file(-a, -g), Mz(a, g) = -Mz_file(-a, -g). The ISO slip angle is minus
    suspopt's slip, and Fy along +y_W points toward the centre of a left turn on both wheels.
    """

    kind: ClassVar[str] = "mf61"
    label: ClassVar[str] = "MF 6.1"
    keys: ClassVar[frozenset] = frozenset({"file", "inflation_pressure_pa", "inclination"})
    camber_input: ClassVar[bool] = True
    lateral_axis: ClassVar[str] = "wheel"

    file: TyreFile
    inflation_pressure_pa: float | None = None  # default the file's INFLPRES
    inclination: str = "kinematics"

    def __post_init__(self):
        if not isinstance(self.inclination, str) or self.inclination not in INCLINATIONS:
            raise ProblemError(
                f"tyre.inclination: {self.inclination!r} is not one of {', '.join(INCLINATIONS)}"
            )
        if self.inflation_pressure_pa is not None:
            finite("tyre.inflation_pressure_pa", self.inflation_pressure_pa, low=1e4, high=1e7)

    @property
    def feels_inclination(self) -> bool:
        return self.inclination == "kinematics"

    def loads(self, fz_n, slip_deg, gamma_rad, wheel: str, xp=np, moment: bool = True):
        alpha = -slip_deg * (np.pi / 180.0)
        side = "inner" if self.file.tyreside == "LEFT" else "outer"
        pressure = self.inflation_pressure_pa
        if wheel == side:
            out = steady_state(self.file, fz_n, alpha, gamma_rad, pressure, xp=xp)
            return out.fy, out.mz
        out = steady_state(self.file, fz_n, -alpha, -gamma_rad, pressure, xp=xp)
        return -out.fy, -out.mz

    def source_key(self) -> str:
        return f"tyre.file ({self.file.source})"

    def to_toml(self) -> list[str]:
        import json

        path = json.dumps(str(Path(self.file.source).resolve()))  # JSON strings are TOML basic strings
        lines = ["", "[tyre]", 'model = "mf61"', f"file = {path}"]
        if self.inflation_pressure_pa is not None:
            lines.append(f"inflation_pressure_pa = {float(self.inflation_pressure_pa)!r}")
        if self.inclination != "kinematics":
            lines.append(f'inclination = "{self.inclination}"')
        return lines

    @classmethod
    def from_toml(cls, table: dict, source: str) -> MF61:
        for key in ("lateral", "aligning"):
            if key in table:
                raise ProblemError(f"tyre.{key}: an MF 6.1 tyre takes its coefficients from its file")
        if "file" not in table:
            raise ProblemError('tyre.file: missing (model = "mf61" needs a .tir property file)')
        if not isinstance(table["file"], str) or not table["file"]:
            raise ProblemError(f"tyre.file: expected a file name, got {table['file']!r}")
        from suspopt.tyres.tir import read_tir

        pressure = table.get("inflation_pressure_pa")
        if pressure is not None:
            pressure = finite("tyre.inflation_pressure_pa", pressure)
        return cls(
            file=read_tir(tyre_path(table["file"], source)),
            inflation_pressure_pa=pressure,
            inclination=table.get("inclination", "kinematics"),
        )


def tyre_path(name: str, source: str, key: str | None = "tyre.file") -> Path:
    """A tyre file named in a problem file (or on the command line): beside it, else, for a
    relative name, the shipped tyre of its file name (``tyres/PacejkaBook_Defaults.tir``,
    ``PacejkaBook_Defaults.tir`` or ``PacejkaBook_Defaults``). An absolute path is that file or
    none: it never falls back to a shipped tyre of the same name. ``key`` names the setting in
    messages (None: the name alone)."""
    from importlib import resources

    prefix = f"{key}: " if key else ""
    if Path(name).is_absolute():
        if Path(name).is_file():
            return Path(name)
        what = "is not a file" if Path(name).exists() else "no such file"
        raise ProblemError(f"{prefix}{name}: {what} (an absolute path is used as it is)")
    here = Path(source).parent if not source.startswith("<") else Path(".")
    path = here / name
    if path.exists():
        return path
    tyres = resources.files("suspopt").joinpath("data", "tyres")
    base = Path(name).name
    for candidate in (base, f"{base}.tir"):
        shipped = tyres.joinpath(candidate)
        if shipped.is_file():
            return Path(str(shipped))
    known = sorted(Path(str(f)).name for f in tyres.iterdir() if str(f).endswith(".tir"))
    raise ProblemError(
        f"{prefix}{name}: no such file (looked in {here} and among suspopt's tyres: {', '.join(known)})"
    )


def _ops(xp):
    if_else = getattr(xp, "if_else", None) or np.where

    def sign_nz(x):  # sign with sign(0) = +1, for the epsilon guards and sgn(alpha_y)
        return if_else(x < 0, -1.0, 1.0)

    def cap(e):  # curvature factors are limited to E <= 1
        return xp.fmin(e, 1.0)

    return sign_nz, cap


def steady_state(tyre: TyreFile, fz, alpha, gamma, pressure=None, *, vx=None, xp=np) -> SteadyState:
    """Fy, Mz (and Fx, Kya, t, Mzr) at load ``fz`` [N], slip angle ``alpha`` [rad],
    inclination ``gamma`` [rad], inflation pressure ``pressure`` [Pa] (default the file's
    INFLPRES) and forward speed ``vx`` [m/s] (default LONGVL), kappa = 0, no turn slip."""
    q = SimpleNamespace(**tyre.coefficients)  # q.PKY1 reads like the book's p_Ky1
    sign_nz, cap = _ops(xp)
    p = q.INFLPRES if pressure is None else pressure
    vx = q.LONGVL if vx is None else vx
    r0, fz0 = q.UNLOADED_RADIUS, q.FNOMIN

    # basic quantities (4.E1, 4.E2a/b); slip speed at kappa = 0 is the lateral one (4.E3, 4.E5)
    fz0p = q.LFZO * fz0
    dfz = (fz - fz0p) / fz0p
    dpi = (p - q.NOMPRES) / q.NOMPRES
    tan_a = xp.tan(alpha)
    vs_over_v0 = xp.fabs(tan_a) * vx / q.LONGVL
    lmux = q.LMUX / (1 + q.LMUV * vs_over_v0)  # lambda*_mu (4.E7); A_mu = 1: lambda' = lambda*
    lmuy = q.LMUY / (1 + q.LMUV * vs_over_v0)
    # cos(alpha') = Vcx / (Vc + eps) with Vc = Vx sqrt(1 + tan^2 alpha) (4.E6, 4.E6a)
    cos_ap = vx / (vx * xp.sqrt(1 + tan_a**2) + EPSILON)

    # pure lateral force (4.E19-4.E30)
    def fy0(g):
        kya = (
            q.PKY1 * fz0p * (1 + q.PPY1 * dpi) * (1 - q.PKY3 * xp.fabs(g))
            * xp.sin(q.PKY4 * xp.atan((fz / fz0p) / ((q.PKY2 + q.PKY5 * g**2) * (1 + q.PPY2 * dpi))))
            * q.LKY
        )  # fmt: skip
        svyg = fz * (q.PVY3 + q.PVY4 * dfz) * g * q.LKYC * lmuy
        kyg0 = fz * (q.PKY6 + q.PKY7 * dfz) * (1 + q.PPY5 * dpi) * q.LKYC
        shy = (q.PHY1 + q.PHY2 * dfz) * q.LHY + (kyg0 * g - svyg) / (kya + EPSILON * sign_nz(kya))
        svy = fz * (q.PVY1 + q.PVY2 * dfz) * q.LVY * lmuy + svyg
        alpha_y = alpha + shy
        cy = q.PCY1 * q.LCY
        muy = (q.PDY1 + q.PDY2 * dfz) * (1 + q.PPY3 * dpi + q.PPY4 * dpi**2) * (1 - q.PDY3 * g**2) * lmuy
        dy = muy * fz
        ey = (q.PEY1 + q.PEY2 * dfz) * (1 + q.PEY5 * g**2 - (q.PEY3 + q.PEY4 * g) * sign_nz(alpha_y))
        ey = cap(ey * q.LEY)
        by = kya / (cy * dy + EPSILON * sign_nz(dy))
        return magic(by, cy, dy, ey, alpha_y, xp) + svy, kya, shy, svy, by, cy

    fy, kya, shy, svy, by, cy = fy0(gamma)
    fy_g0 = fy0(0.0 * gamma)[0]  # Fy0 at gamma = 0, for the trail's moment (4.E74 with Gyk = 1)

    # longitudinal force at kappa = 0: pure (4.E9-4.E18) times the alpha reduction (4.E50-4.E57)
    cx = q.PCX1 * q.LCX
    mux = (q.PDX1 + q.PDX2 * dfz) * (1 + q.PPX3 * dpi + q.PPX4 * dpi**2) * (1 - q.PDX3 * gamma**2) * lmux
    dx = mux * fz
    kxk = fz * (q.PKX1 + q.PKX2 * dfz) * xp.exp(q.PKX3 * dfz) * (1 + q.PPX1 * dpi + q.PPX2 * dpi**2)
    kxk = kxk * q.LKX
    bx = kxk / (cx * dx + EPSILON * sign_nz(dx))
    kappa_x = (q.PHX1 + q.PHX2 * dfz) * q.LHX  # kappa + SHx with kappa = 0
    svx = fz * (q.PVX1 + q.PVX2 * dfz) * q.LVX * lmux
    ex = cap((q.PEX1 + q.PEX2 * dfz + q.PEX3 * dfz**2) * (1 - q.PEX4 * xp.sign(kappa_x)) * q.LEX)
    fx0 = magic(bx, cx, dx, ex, kappa_x, xp) + svx
    exa = cap(q.REX1 + q.REX2 * dfz)
    bxa = (q.RBX1 + q.RBX3 * gamma**2) * q.LXAL  # cos(atan(RBX2 kappa)) = 1
    shxa = q.RHX1
    gxa0 = xp.cos(q.RCX1 * xp.atan(bxa * shxa - exa * (bxa * shxa - xp.atan(bxa * shxa))))
    alpha_s = alpha + shxa
    gxa = xp.cos(q.RCX1 * xp.atan(bxa * alpha_s - exa * (bxa * alpha_s - xp.atan(bxa * alpha_s)))) / gxa0
    fx = gxa * fx0

    # aligning moment (4.E31-4.E47, A56, A58, A60; combined 4.E71-4.E78 at kappa = 0)
    sht = q.QHZ1 + q.QHZ2 * dfz + (q.QHZ3 + q.QHZ4 * dfz) * gamma
    alpha_t = alpha + sht
    alpha_r = alpha + shy + svy / (kya + EPSILON * sign_nz(kya))
    dt = (
        (q.QDZ1 + q.QDZ2 * dfz) * (1 - q.PPZ1 * dpi) * (1 + q.QDZ3 * gamma + q.QDZ4 * gamma**2)
        * fz * (r0 / fz0p) * q.LTR
    )  # fmt: skip
    bt = (q.QBZ1 + q.QBZ2 * dfz + q.QBZ3 * dfz**2) * (1 + q.QBZ4 * gamma + q.QBZ5 * xp.fabs(gamma))
    bt = bt * q.LKY / lmuy
    ct = q.QCZ1
    et = (q.QEZ1 + q.QEZ2 * dfz + q.QEZ3 * dfz**2) * (
        1 + (q.QEZ4 + q.QEZ5 * gamma) * (2 / np.pi) * xp.atan(bt * ct * alpha_t)
    )
    et = cap(et)
    bta = bt * alpha_t
    trail = dt * xp.cos(ct * xp.atan(bta - et * (bta - xp.atan(bta)))) * cos_ap * q.LFZO
    dr = (
        fz * r0
        * ((q.QDZ6 + q.QDZ7 * dfz) * q.LRES
           + ((q.QDZ8 + q.QDZ9 * dfz) * (1 + q.PPZ2 * dpi) + (q.QDZ10 + q.QDZ11 * dfz) * xp.fabs(gamma))
           * gamma * q.LKZC)
        * lmuy * xp.cos(alpha)
    )  # fmt: skip
    br = q.QBZ9 * q.LKY / lmuy + q.QBZ10 * by * cy
    mzr = dr * xp.cos(xp.atan(br * alpha_r))  # Cr = 1 without turn slip
    s = r0 * (q.SSZ1 + q.SSZ2 * (fy / fz0) + (q.SSZ3 + q.SSZ4 * dfz) * gamma) * q.LS
    mz = -trail * fy_g0 + mzr + s * fx
    return SteadyState(fy=fy, mz=mz, fx=fx, kya=kya, trail=trail, mzr=mzr)


def lateral_force(tyre: TyreFile, fz, alpha, gamma, pressure=None, *, xp=np):
    """Fy [N] (ISO-W) at load [N], slip angle [rad], inclination [rad], pressure [Pa]."""
    return steady_state(tyre, fz, alpha, gamma, pressure, xp=xp).fy


def aligning_moment(tyre: TyreFile, fz, alpha, gamma, pressure=None, *, xp=np):
    """Mz [N·m] (ISO-W) at load [N], slip angle [rad], inclination [rad], pressure [Pa]."""
    return steady_state(tyre, fz, alpha, gamma, pressure, xp=xp).mz


# Bounds of a sensible curve: no road or race tyre has a friction coefficient above this, and the
# aligning moment is a trail of at most the radius times the force.
MAX_FRICTION = 5.0


def implausible_curves(df, tyre: TyreFile) -> str | None:
    """Why the table of :func:`curve_table` cannot be a tyre's (a text naming the first bad point),
    or None: a non-finite force or moment, |Fy| above MAX_FRICTION x Fz, |Mz| above
    MAX_FRICTION x Fz x UNLOADED_RADIUS."""
    fz, fy, mz = (df[c].to_numpy() for c in ("fz_N", "fy_N", "mz_Nm"))
    with np.errstate(invalid="ignore"):
        bad = ~(np.isfinite(fy) & np.isfinite(mz))
        bad |= np.abs(fy) > MAX_FRICTION * fz
        bad |= np.abs(mz) > MAX_FRICTION * fz * tyre.unloaded_radius_m
    if not bad.any():
        return None
    i = int(np.flatnonzero(bad)[0])
    row = df.iloc[i]
    return (
        f"{int(bad.sum())} of {len(df)} points give no plausible force, the first at Fz = {row.fz_N:g} N, "
        f"slip {row.slip_deg:g} deg, camber {row.camber_deg:g} deg: Fy = {row.fy_N:.4g} N, "
        f"Mz = {row.mz_Nm:.4g} N·m (a friction above {MAX_FRICTION:g} or a non-finite value: check the "
        f"file's coefficients)"
    )


def curve_table(tyre: TyreFile, fz_n, slip_deg, camber_deg, pressure_pa=None):
    """Fy and Mz (ISO-W) at every load [N], inclination [deg] and slip angle [deg], the slip varying
    fastest: a pandas DataFrame of fz_N, slip_deg, camber_deg, fy_N, mz_Nm."""
    import pandas as pd  # here: the rest of the module needs numpy only

    grid = np.array([(f, s, g) for f in fz_n for g in camber_deg for s in slip_deg])
    with np.errstate(all="ignore"):  # a bad value is a NaN in the table: implausible_curves names it
        r = steady_state(tyre, grid[:, 0], np.radians(grid[:, 1]), np.radians(grid[:, 2]), pressure_pa)
    return pd.DataFrame({"fz_N": grid[:, 0], "slip_deg": grid[:, 1], "camber_deg": grid[:, 2],
                         "fy_N": r.fy, "mz_Nm": r.mz})  # fmt: skip
