"""The load cases: a registry of :class:`~suspopt.loadcases.base.LoadCase` classes by ``kind``.

``[load_case] type = "axle"`` is the front axle's steady turn of the thesis, and the default;
``"vehicle"`` is the whole car in a steady turn.
Built-in load cases are imported on first use; another package adds one through the entry-point
group ``suspopt.loadcases`` (``name = "package.module:Class"``).
"""

from __future__ import annotations

from suspopt.core.registry import Registry

BUILTIN = {
    "axle": "suspopt.loadcases.steady_turn:AxleSteadyTurn",
    "vehicle": "suspopt.loadcases.vehicle_turn:VehicleTurn",
}
DEFAULT = "axle"

REGISTRY = Registry("suspopt.loadcases", BUILTIN, lambda case: case.kind, "load_case.type")
names, get, register, every = REGISTRY.names, REGISTRY.get, REGISTRY.register, REGISTRY.every
