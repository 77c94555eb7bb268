"""The tyre models: a registry of :class:`~suspopt.tyres.base.TyreModel` classes by ``kind``.

``[tyre] model = "pacejka87"`` (the thesis' tables, the default) or ``"mf61"`` (a ``.tir`` file,
the default when the table names a ``file``). Built-in models are imported on first use; another
package adds one through the entry-point group ``suspopt.tyres`` (``name = "package.module:Class"``).
"""

from __future__ import annotations

from importlib import import_module

from suspopt.errors import ProblemError

ENTRY_POINT_GROUP = "suspopt.tyres"
BUILTIN = {
    "pacejka87": "suspopt.tyres.pacejka87:Pacejka87",
    "mf61": "suspopt.tyres.mf61:MF61",
}

_loaded: dict = {}
_plugins: dict | None = None


def _plugin_paths() -> dict:
    global _plugins
    if _plugins is None:
        from importlib.metadata import entry_points

        _plugins = {e.name: e.value for e in entry_points(group=ENTRY_POINT_GROUP) if e.name not in BUILTIN}
    return _plugins


def names() -> tuple[str, ...]:
    """Every known tyre model: the built-in ones, then those of installed plug-ins."""
    return tuple(dict.fromkeys((*BUILTIN, *_plugin_paths(), *_loaded)))


def get(kind: str, key: str = "tyre.model"):
    """The :class:`TyreModel` class called ``kind``; an unknown one lists the known models."""
    model = _loaded.get(kind)
    if model is not None:
        return model
    path = (BUILTIN.get(kind) or _plugin_paths().get(kind)) if isinstance(kind, str) else None
    if path is None:
        raise ProblemError(f"{key}: {kind!r} is not one of {', '.join(names())}")
    module, _, attr = path.partition(":")
    model = getattr(import_module(module), attr)
    _loaded[kind] = model
    return model


def register(model) -> None:
    """Register a :class:`TyreModel` class made at run time (a test, a notebook)."""
    _loaded[model.kind] = model


def table_keys() -> set:
    """Every key a ``[tyre]`` table may hold, over all known models."""
    return {"model"}.union(*(get(kind).keys for kind in names()))


def from_toml(table: dict, source: str):
    """The tyre of a problem file's ``[tyre]`` table."""
    kind = table.get("model", "mf61" if "file" in table else "pacejka87")
    return get(kind).from_toml(table, source)
