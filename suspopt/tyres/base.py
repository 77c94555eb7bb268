"""What every tyre model offers the load case: forces of one wheel, and its own [tyre] table.

A tyre model is one module (``tyres/pacejka87.py``, ``tyres/mf61.py``) defining a frozen,
hashable subclass of :class:`TyreModel`; the registry (:mod:`suspopt.tyres`) finds it by the
``model`` key of the ``[tyre]`` table. The load case asks it for forces through :meth:`loads` and
never looks at which model it is; the flags say how the graph must feed it.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar

import numpy as np


def magic(b, c, d, e, x, xp):
    """The Magic Formula's sine: D sin(C atan(Bx - E (Bx - atan(Bx)))), in array namespace ``xp``."""
    bx = b * x
    return d * xp.sin(c * xp.atan(bx - e * (bx - xp.atan(bx))))


class TyreModel(ABC):
    """A tyre of the front axle, the same on both wheels (mirrored where the model has a side).

    Class attributes a model sets:

    - ``kind``: its name in ``[tyre] model = ...``; ``label`` how reports name it; ``keys`` the
      keys of its ``[tyre]`` table;
    - ``camber_input``: the model takes an inclination argument (the graph then hands the slip
      solve both wheels' inclinations, zero or not);
    - ``lateral_axis``: ``"body"`` if its lateral force acts along the body's lateral on the
      ground (the thesis' tables), ``"wheel"`` if along the wheel's own y axis (ISO-W).
    """

    kind: ClassVar[str]
    label: ClassVar[str]  # how reports name the model ("Pacejka '87")
    keys: ClassVar[frozenset]  # the keys of its [tyre] table
    camber_input: ClassVar[bool]
    lateral_axis: ClassVar[str]

    @property
    def feels_inclination(self) -> bool:
        """True where the wheels' kinematic inclination is fed to the tyre (else zero)."""
        return False

    @abstractmethod
    def loads(self, fz_n, slip_deg, gamma_rad, wheel: str, xp=np, moment: bool = True):
        """(Fy toward the turn centre [N], Mz about the ground normal, up [N m]) of one wheel.

        ``slip_deg`` is the axle's slip angle as suspopt reports it, positive in the left turn;
        ``wheel`` is ``"inner"`` (left) or ``"outer"`` (right); ``xp`` numpy or
        :mod:`suspopt.core.maths`. With ``moment=False`` a model may leave Mz out (None).
        """

    @abstractmethod
    def source_key(self) -> str:
        """Where the model's numbers come from, for messages (``tyre.lateral``, a file)."""

    @abstractmethod
    def to_toml(self) -> list[str]:
        """The lines of its ``[tyre]`` tables, readable by :meth:`from_toml`."""

    @classmethod
    @abstractmethod
    def from_toml(cls, table: dict, source: str) -> TyreModel:
        """The model of a ``[tyre]`` table; errors name ``tyre.KEY`` (the caller adds the file)."""
