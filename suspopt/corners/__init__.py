"""The corner types: a registry of :class:`~suspopt.corners.base.CornerType` specs by name.

The built-in types are listed by dotted path and imported on first use, so ``import suspopt``
loads none of them. Another package adds a type without editing suspopt through the entry-point
group ``suspopt.corners`` (``name = "package.module:SPEC"``); docs/architecture.md gives the steps.
"""

from __future__ import annotations

from importlib import import_module

from suspopt.errors import ProblemError

ENTRY_POINT_GROUP = "suspopt.corners"
BUILTIN = {
    "mcpherson": "suspopt.corners.mcpherson:SPEC",
    "double_wishbone": "suspopt.corners.double_wishbone:SPEC",
}
DEFAULT = "mcpherson"  # a problem file without [suspension] type is the thesis' McPherson

_loaded: dict = {}
_plugins: dict | None = None
_registered: list = []  # names given to register(), in order


def _plugin_paths() -> dict:
    """The entry points of other packages (read once per process)."""
    global _plugins
    if _plugins is None:
        from importlib.metadata import entry_points

        _plugins = {e.name: e.value for e in entry_points(group=ENTRY_POINT_GROUP) if e.name not in BUILTIN}
    return _plugins


def names() -> tuple[str, ...]:
    """Every known corner type: the built-in ones, then those of installed plug-ins."""
    return tuple(dict.fromkeys((*BUILTIN, *_plugin_paths(), *_registered)))


def get(name: str, key: str = "suspension.type"):
    """The :class:`CornerType` called ``name``; an unknown name is a :class:`ProblemError` that
    names ``key`` and lists the known types."""
    spec = _loaded.get(name)
    if spec is not None:
        return spec
    path = BUILTIN.get(name) if isinstance(name, str) else None
    if path is None and isinstance(name, str):
        path = _plugin_paths().get(name)
    if path is None:
        raise ProblemError(f"{key}: {name!r} is not a corner type (known: {', '.join(names())})")
    module, _, attr = path.partition(":")
    spec = getattr(import_module(module), attr or "SPEC")
    if spec.name != name:
        raise ProblemError(f"{key}: the corner type registered as {name!r} calls itself {spec.name!r}")
    _loaded[name] = spec
    return spec


def register(spec) -> None:
    """Register a :class:`CornerType` made at run time (a test, a notebook)."""
    _loaded[spec.name] = spec
    _registered.append(spec.name)


def every():
    """The specs of every known type (imports them all)."""
    return tuple(get(name) for name in names())


def type_of_points(point_names) -> str:
    """The name of the corner type whose points these are (by the first name)."""
    first = next(iter(point_names))
    for spec in every():
        if first in spec.points:
            return spec.name
    raise ProblemError(
        f"hardpoints: {first!r} is a point of no corner type (known: "
        + "; ".join(f"{s.name}: {', '.join(s.points)}" for s in every())
        + ")"
    )
