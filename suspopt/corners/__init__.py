"""The corner types: a registry of :class:`~suspopt.corners.base.CornerType` specs by name.

The built-in types are listed by dotted path and imported on first use, so ``import suspopt``
loads none of them. Another package adds a type without editing suspopt through the entry-point
group ``suspopt.corners`` (``name = "package.module:SPEC"``); docs/architecture.md gives the steps.
"""

from __future__ import annotations

from suspopt.core.registry import Registry
from suspopt.errors import ProblemError

BUILTIN = {
    "mcpherson": "suspopt.corners.mcpherson:SPEC",
    "double_wishbone": "suspopt.corners.double_wishbone:SPEC",
}
DEFAULT = "mcpherson"  # a problem file without [suspension] type is the thesis' McPherson

REGISTRY = Registry("suspopt.corners", BUILTIN, lambda spec: spec.name, "suspension.type")
names, get, register, every = REGISTRY.names, REGISTRY.get, REGISTRY.register, REGISTRY.every
find = REGISTRY.find


def type_of_points(point_names) -> str:
    """The name of the corner type whose points these are (by the first name)."""
    first = next(iter(point_names))
    spec = find(lambda s: first in s.points)
    if spec is not None:
        return spec.name
    raise ProblemError(
        f"hardpoints: {first!r} is a point of no corner type (known: "
        + "; ".join(f"{s.name}: {', '.join(s.points)}" for s in every())
        + ")"
    )
