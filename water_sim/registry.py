"""Named extension points: ocean models, spectra, spreading functions, particle solvers.

Each is a ``Registry``: adding one is a new module that defines it plus one ``register`` line where its kind's
registry lives (see ARCHITECTURE.md, "Extension points"). Entries may be given as ``"module:attribute"`` strings,
imported on first use, so that listing the names (for parameter choices) imports no solver code.
"""
from __future__ import annotations

import importlib


class Registry:
    """Name -> entry, in registration order; unknown names raise ValueError naming the known ones."""

    def __init__(self, kind: str):
        self.kind = kind
        self._entries: dict[str, object] = {}

    def register(self, name: str, entry) -> None:
        if name in self._entries:
            raise ValueError(f"{self.kind} {name!r} is registered already")
        self._entries[name] = entry

    def names(self) -> tuple[str, ...]:
        return tuple(self._entries)

    def __iter__(self):
        return iter(self.names())

    def __contains__(self, name) -> bool:
        return name in self._entries

    def __getitem__(self, name: str):
        try:
            entry = self._entries[name]
        except (KeyError, TypeError):
            raise self._unknown(name) from None
        if isinstance(entry, str):
            module, _, attribute = entry.partition(":")
            entry = getattr(importlib.import_module(module), attribute)
            self._entries[name] = entry
        return entry

    def check(self, name: str) -> str:
        """``name`` if it is registered (without importing its entry), else ValueError."""
        if name not in self._entries:
            raise self._unknown(name)
        return name

    def _unknown(self, name) -> ValueError:
        return ValueError(f"unknown {self.kind} {name!r}; known: {', '.join(self._entries)}")
