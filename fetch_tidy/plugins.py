"""Named extension points: one registry per kind of thing users add (agents, imaginers, estimators).

A registry maps a name to an entry. Built-in entries are registered where the
registry is defined, as ``"module:attribute"`` strings imported on first use
(so listing the names imports nothing heavy). Other packages add entries
without touching this one through Python entry points: a package that declares

.. code-block:: toml

    [project.entry-points."fetch_tidy.agents"]
    still = "my_package.still_agent:ENTRY"

makes ``still`` a name of :data:`fetch_tidy.agents.registry.AGENTS` in every
process, benchmark workers included.
"""

from __future__ import annotations

import importlib
from importlib import metadata
from typing import Generic, TypeVar

from fetch_tidy.errors import ConfigError, UnknownNameError

T = TypeVar("T")


class Registry(Generic[T]):
    """Names of one kind of extension and their entries.

    Args:
        kind: what the names name, for messages (``"agent"``).
        group: the entry-point group other packages register under (None: built-ins only).
        entry_type: the class every entry must be an instance of, checked when a ``"module:attribute"``
            entry is first loaded (None: any).
    """

    def __init__(self, kind: str, group: str | None = None, entry_type: type | None = None) -> None:
        self.kind = kind
        self.group = group
        self.entry_type = entry_type
        self._entries: dict[str, T | str] = {}
        self._plugins_read = False

    def register(self, name: str, entry: T | str) -> None:
        """Add ``name``: its entry, or the ``"module:attribute"`` path of it."""
        if not name or not isinstance(name, str):
            raise ConfigError(f"a {self.kind} name must be a non-empty string, not {name!r}")
        if name in self._entries:
            raise ConfigError(f"{self.kind} {name!r} is registered already")
        self._entries[name] = entry

    def names(self) -> tuple[str, ...]:
        """Every registered name, built-ins first, in registration order."""
        self._read_plugins()
        return tuple(self._entries)

    def get(self, name: str) -> T:
        """The entry of ``name``; an unknown name is an error listing the known ones."""
        self._read_plugins()
        if name not in self._entries:
            raise UnknownNameError(f"unknown {self.kind} {name!r}; known: {', '.join(self._entries)}")
        entry = self._entries[name]
        if isinstance(entry, str):
            module, _, attribute = entry.partition(":")
            loaded = getattr(importlib.import_module(module), attribute)
            if self.entry_type is not None and not isinstance(loaded, self.entry_type):
                kind, cls = self.kind, self.entry_type.__name__
                raise ConfigError(
                    f"{_a(kind)} {kind} registration must be {_a(cls)} {cls}, not {type(loaded).__name__}"
                )
            self._entries[name] = entry = loaded
        return entry

    def _read_plugins(self) -> None:
        if self._plugins_read or self.group is None:
            return
        self._plugins_read = True
        for point in metadata.entry_points(group=self.group):
            if point.name not in self._entries:
                self._entries[point.name] = point.value


def _a(word: str) -> str:
    """The indefinite article of ``word``."""
    return "an" if word[:1].lower() in "aeiou" else "a"
