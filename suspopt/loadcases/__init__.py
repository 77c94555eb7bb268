"""The load cases: a registry of :class:`~suspopt.loadcases.base.LoadCase` classes by ``kind``.

``[load_case] type = "axle"`` is the front axle's steady turn of the thesis, and the default.
Built-in load cases are imported on first use; another package adds one through the entry-point
group ``suspopt.loadcases`` (``name = "package.module:Class"``).
"""

from __future__ import annotations

from importlib import import_module

from suspopt.errors import ProblemError

ENTRY_POINT_GROUP = "suspopt.loadcases"
BUILTIN = {"axle": "suspopt.loadcases.steady_turn:AxleSteadyTurn"}
DEFAULT = "axle"

_loaded: dict = {}
_plugins: dict | None = None


def _plugin_paths() -> dict:
    global _plugins
    if _plugins is None:
        from importlib.metadata import entry_points

        _plugins = {e.name: e.value for e in entry_points(group=ENTRY_POINT_GROUP) if e.name not in BUILTIN}
    return _plugins


def names() -> tuple[str, ...]:
    """Every known load case: the built-in ones, then those of installed plug-ins."""
    return tuple(dict.fromkeys((*BUILTIN, *_plugin_paths(), *_loaded)))


def get(kind: str, key: str = "load_case.type"):
    """The :class:`LoadCase` class called ``kind``; an unknown one lists the known load cases."""
    case = _loaded.get(kind)
    if case is not None:
        return case
    path = (BUILTIN.get(kind) or _plugin_paths().get(kind)) if isinstance(kind, str) else None
    if path is None:
        raise ProblemError(f"{key}: {kind!r} is not one of {', '.join(names())}")
    module, _, attr = path.partition(":")
    case = getattr(import_module(module), attr)
    _loaded[kind] = case
    return case


def register(case) -> None:
    """Register a :class:`LoadCase` class made at run time (a test, a notebook)."""
    _loaded[case.kind] = case
