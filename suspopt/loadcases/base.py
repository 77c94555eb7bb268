"""What a load case is: the operating points of a study and the axle's equations at one of them.

A load case is one module (``loadcases/steady_turn.py`` today) defining a frozen, hashable
subclass of :class:`LoadCase`; the registry (:mod:`suspopt.loadcases`) finds it by the ``type``
of the problem file's ``[load_case]`` table. The model (:mod:`suspopt.model.axle`) builds the
corner functions (poses on a rolled ground, the generalised force of the tyre loads on the rack)
and hands itself to the load case, which writes the quantities of the ``POINT`` layout at one
operating point; the engine maps that over batches, and everything above it reads the outputs by
name. A new load case therefore touches neither the corners, the tyres nor the studies.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar

import numpy as np


class LoadCase(ABC):
    """A load case. Class attributes: ``kind`` (its ``[load_case] type``), ``vehicle_type`` (the
    dataclass its ``[vehicle]`` table is read into) and ``KEYS`` (the keys of its table)."""

    kind: ClassVar[str]
    vehicle_type: ClassVar[type]
    KEYS: ClassVar[frozenset]

    @abstractmethod
    def grid_mps2(self) -> np.ndarray:
        """The lateral accelerations of the curve [m/s²]."""

    @abstractmethod
    def start_table(self, vehicle, tyre, source: str = "<memory>"):
        """The numeric pre-solve of a problem: an object with ``start(ay)`` (the slip angle Newton
        starts from) and ``grip_limit_mps2``; errors name ``source``."""

    @abstractmethod
    def slip_solver(self, axle):
        """(residual Function, rootfinder) of the slip angle at one operating point."""

    @abstractmethod
    def point_expression(self, axle, hp, ay, alpha0) -> dict:
        """The quantities of the ``POINT`` layout at lateral acceleration ``ay``, symbolic."""

    @abstractmethod
    def to_toml(self) -> list[str]:
        """The lines of its ``[load_case]`` table, readable by :meth:`from_toml`."""

    @classmethod
    @abstractmethod
    def from_toml(cls, table: dict) -> LoadCase:
        """The load case of a ``[load_case]`` table (its keys checked by the caller)."""
