"""The tyre models: a registry of :class:`~suspopt.tyres.base.TyreModel` classes by ``kind``.

``[tyre] model = "pacejka87"`` (the thesis' tables, the default) or ``"mf61"`` (a ``.tir`` file,
the default when the table names a ``file``). Built-in models are imported on first use; another
package adds one through the entry-point group ``suspopt.tyres`` (``name = "package.module:Class"``).
"""

from __future__ import annotations

from suspopt.core.registry import Registry

BUILTIN = {
    "pacejka87": "suspopt.tyres.pacejka87:Pacejka87",
    "mf61": "suspopt.tyres.mf61:MF61",
    "linear": "suspopt.tyres.linear:LinearTyre",
}

REGISTRY = Registry("suspopt.tyres", BUILTIN, lambda model: model.kind, "tyre.model")
names, get, register, every = REGISTRY.names, REGISTRY.get, REGISTRY.register, REGISTRY.every


def table_keys(table: dict | None = None) -> set:
    """Every key a ``[tyre]`` table may hold: over the built-in models, and over every installed
    model when ``table`` holds a key none of those knows."""
    keys = {"model"}.union(*(model.keys for model in REGISTRY.builtins()))
    if table is None or not set(table) <= keys:
        keys = keys.union(*(model.keys for model in every()))
    return keys


def from_toml(table: dict, source: str):
    """The tyre of a problem file's ``[tyre]`` table (a table naming a ``file`` is MF 6.1)."""
    kind = table.get("model", "mf61" if "file" in table else "pacejka87")
    return get(kind).from_toml(table, source)
