"""One registry of named plug-ins, the shape of the three families (corners, tyres, load cases).

A registry lists its built-in members by dotted path (``"package.module:attribute"``) and imports
one when it is first asked for, so importing a family costs nothing. Other packages add members
through an entry-point group, read once per process; :meth:`Registry.register` adds one made at
run time. An unknown name is a :class:`~suspopt.errors.ProblemError` that lists the known ones.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import cache
from importlib import import_module

from suspopt.errors import ProblemError


@cache
def _entry_points() -> dict:
    """Every installed package's suspopt entry points by group: one scan per process (about
    25 ms), made only when a name is not a built-in one or every member is asked for."""
    from importlib.metadata import entry_points

    return {
        group: {e.name: e.value for e in entry_points(group=group)}
        for group in ("suspopt.corners", "suspopt.tyres", "suspopt.loadcases")
    }


class Registry:
    """Members of one family by name.

    ``name_of`` reads a loaded member's own name, which must equal the name it is registered
    under; ``key`` is the problem-file key that names a member (``suspension.type``).
    """

    def __init__(self, group: str, builtin: dict, name_of: Callable, key: str):
        self.group, self.builtin, self.name_of, self.key = group, dict(builtin), name_of, key
        self._loaded: dict = {}
        self._plugins: dict | None = None

    def _plugin_paths(self) -> dict:
        if self._plugins is None:
            found = _entry_points().get(self.group, {})
            self._plugins = {name: path for name, path in found.items() if name not in self.builtin}
        return self._plugins

    def names(self) -> tuple[str, ...]:
        """Every known name: the built-in ones, then installed plug-ins, then registered ones."""
        return tuple(dict.fromkeys((*self.builtin, *self._plugin_paths(), *self._loaded)))

    def get(self, name, key: str | None = None):
        """The member called ``name``; an unknown one is an error naming ``key`` (default the
        family's problem-file key) and listing the known names."""
        key = self.key if key is None else key
        if not isinstance(name, str):
            raise ProblemError(f"{key}: {name!r} is not one of {', '.join(self.names())}")
        member = self._loaded.get(name)
        if member is not None:
            return member
        path = self.builtin.get(name) or self._plugin_paths().get(name)
        if path is None:
            raise ProblemError(f"{key}: {name!r} is not one of {', '.join(self.names())}")
        module, _, attr = path.partition(":")
        member = getattr(import_module(module), attr)
        if self.name_of(member) != name:
            own = self.name_of(member)
            raise ProblemError(f"{key}: the plug-in registered as {name!r} calls itself {own!r}")
        self._loaded[name] = member
        return member

    def register(self, member) -> None:
        """Add a member made at run time (a test, a notebook) under its own name."""
        self._loaded[self.name_of(member)] = member

    def every(self) -> tuple:
        """Every known member (imports them all)."""
        return tuple(self.get(name) for name in self.names())

    def builtins(self) -> tuple:
        """The built-in members and those registered at run time: no scan of installed packages."""
        return tuple(self.get(name) for name in dict.fromkeys((*self.builtin, *self._loaded)))

    def find(self, accepts: Callable):
        """The first member that ``accepts``: the built-in ones first, plug-ins only when none
        of those does (so the common case scans no installed packages); None if none does."""
        for member in self.builtins():
            if accepts(member):
                return member
        return next((member for member in self.every() if accepts(member)), None)
