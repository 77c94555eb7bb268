"""The textbook tyre: a lateral force proportional to the slip angle, ``[tyre] model = "linear"``.

Fy = C alpha toward the turn centre, C = ``cornering_stiffness_N_per_deg`` per wheel; no aligning
moment, no camber thrust, no load sensitivity, no peak (the car then has no grip limit of its own).
The force acts along the wheel's own lateral axis on the ground (ISO-W).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from suspopt.core.validate import check_keys, finite
from suspopt.errors import ProblemError
from suspopt.tyres.base import TyreModel

KEY = "cornering_stiffness_N_per_deg"


@dataclass(frozen=True)
class LinearTyre(TyreModel):
    """Fy = C alpha, Mz = 0, the same on every wheel."""

    kind: ClassVar[str] = "linear"
    label: ClassVar[str] = "linear"
    keys: ClassVar[frozenset] = frozenset({KEY})
    camber_input: ClassVar[bool] = False
    lateral_axis: ClassVar[str] = "wheel"

    cornering_stiffness_N_per_deg: float

    def __post_init__(self):
        finite(f"tyre.{KEY}", self.cornering_stiffness_N_per_deg, low=0, low_open=True, high=1e7)

    def loads(self, fz_n, slip_deg, gamma_rad, wheel: str, xp=np, moment: bool = True):
        fy = self.cornering_stiffness_N_per_deg * slip_deg
        return fy, (0.0 * slip_deg if moment else None)

    def source_key(self) -> str:
        return f"tyre.{KEY}"

    def to_toml(self) -> list[str]:
        return ["", "[tyre]", 'model = "linear"', f"{KEY} = {float(self.cornering_stiffness_N_per_deg)!r}"]

    @classmethod
    def from_toml(cls, table: dict, source: str) -> LinearTyre:
        check_keys(table, {"model", KEY}, "tyre")
        if KEY not in table:
            raise ProblemError(f'tyre.{KEY}: missing (model = "linear" needs it, per wheel)')
        return cls(finite(f"tyre.{KEY}", table[KEY]))
