"""Pacejka '87 Magic Formula, pure slip, no shifts (thesis eq. 2.3-2.8, Table 2.2).

Units are the formula's own: vertical load Fz in kN, slip angle in degrees, lateral force in N
and aligning moment in N·m. The functions take an array namespace ``xp`` (numpy by default, or
:mod:`suspopt.core.maths` for CasADi symbols), so the same lines serve the graph and the tests.

:class:`Pacejka87` is the tyre model of a problem whose ``[tyre]`` holds the two tables
``[tyre.lateral]`` and ``[tyre.aligning]`` (the thesis' default). The tables take neither camber
nor side, and their lateral force acts along the body's lateral on the ground.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from suspopt.core.validate import check_keys, finite, sub_table
from suspopt.errors import ProblemError
from suspopt.tyres.base import TyreModel, magic


@dataclass(frozen=True)
class MagicFormula:
    """Pacejka '87 pure-slip coefficients a1..a8 and the shape factor C."""

    shape_factor: float
    coefficients: tuple[float, ...]

    def __post_init__(self):
        if len(self.coefficients) != 8:
            raise ProblemError(f"coefficients: expected 8 numbers a1..a8, got {len(self.coefficients)}")


def lateral_force(fz_kn, alpha_deg, mf, xp=np):
    """Lateral force Fy [N] of a tyre at load ``fz_kn`` [kN] and slip ``alpha_deg`` [deg]."""
    a1, a2, a3, a4, a5, a6, a7, a8 = mf.coefficients
    c = mf.shape_factor
    d = a1 * fz_kn**2 + a2 * fz_kn
    bcd = a3 * xp.sin(a4 * xp.atan(a5 * fz_kn))
    e = a6 * fz_kn**2 + a7 * fz_kn + a8
    return magic(bcd / (c * d), c, d, e, alpha_deg, xp)


def aligning_moment(fz_kn, alpha_deg, mf, xp=np):
    """Aligning moment Mz [N·m]; negative at small positive slip (it steers out of the turn)."""
    a1, a2, a3, a4, a5, a6, a7, a8 = mf.coefficients
    c = mf.shape_factor
    d = a1 * fz_kn**2 + a2 * fz_kn
    bcd = (a3 * fz_kn**2 + a4 * fz_kn) / xp.exp(a5 * fz_kn)
    e = a6 * fz_kn**2 + a7 * fz_kn + a8
    return magic(bcd / (c * d), c, d, e, alpha_deg, xp)


def _table(tyre: dict, key: str) -> MagicFormula:
    where = f"tyre.{key}"
    t = sub_table(tyre, key, where)
    check_keys(t, {"shape_factor", "coefficients"}, where)
    for req in ("shape_factor", "coefficients"):
        if req not in t:
            raise ProblemError(f"{where}.{req}: missing")
    coeffs = t["coefficients"]
    if not isinstance(coeffs, list) or len(coeffs) != 8:
        raise ProblemError(f"{where}.coefficients: expected a list of 8 numbers a1..a8")
    return MagicFormula(
        shape_factor=finite(f"{where}.shape_factor", t["shape_factor"], low=0, low_open=True, high=5),
        coefficients=tuple(finite(f"{where}.coefficients[{i}]", c) for i, c in enumerate(coeffs)),
    )


def _num(v) -> str:
    return repr(float(v))


@dataclass(frozen=True)
class Pacejka87(TyreModel):
    """The thesis' tyre: one Pacejka '87 table for Fy and one for Mz."""

    kind: ClassVar[str] = "pacejka87"
    label: ClassVar[str] = "Pacejka '87"
    keys: ClassVar[frozenset] = frozenset({"lateral", "aligning"})
    camber_input: ClassVar[bool] = False
    lateral_axis: ClassVar[str] = "body"

    lateral: MagicFormula
    aligning: MagicFormula

    def loads(self, fz_n, slip_deg, gamma_rad, wheel: str, xp=np, moment: bool = True):
        fy = lateral_force(fz_n / 1e3, slip_deg, self.lateral, xp)
        return fy, aligning_moment(fz_n / 1e3, slip_deg, self.aligning, xp) if moment else None

    def source_key(self) -> str:
        return "tyre.lateral"

    def to_toml(self) -> list[str]:
        lines = []
        for key, mf in (("lateral", self.lateral), ("aligning", self.aligning)):
            lines += [
                "",
                f"[tyre.{key}]",
                f"shape_factor = {_num(mf.shape_factor)}",
                f"coefficients = [{', '.join(_num(c) for c in mf.coefficients)}]",
            ]
        return lines

    @classmethod
    def from_toml(cls, table: dict, source: str) -> Pacejka87:
        for key in ("file", "inflation_pressure_pa"):
            if key in table:
                raise ProblemError(f'tyre.{key}: only an MF 6.1 tyre (model = "mf61") takes {key}')
        if "inclination" in table:
            raise ProblemError("tyre.inclination: the Pacejka '87 tables have no camber input")
        for req in ("lateral", "aligning"):
            if req not in table:
                raise ProblemError(f'tyre.{req}: missing (or give file = "NAME.tir" for an MF 6.1 tyre)')
        return cls(lateral=_table(table, "lateral"), aligning=_table(table, "aligning"))
