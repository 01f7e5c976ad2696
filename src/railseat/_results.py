"""Read access by key for railseat's result objects.

The studies, the model builds, the atlas and the case study returned dicts before they
returned frozen dataclasses; :class:`ByKey` keeps ``result["table"]`` (and ``in``,
``keys()``, ``get()``) working on the dataclass: each key is one of its fields.
"""

from __future__ import annotations

import dataclasses

__all__ = ["ByKey"]


class ByKey:
    """Mixin for a dataclass: its fields read by key, as a mapping (read only)."""

    def keys(self) -> list[str]:
        return [f.name for f in dataclasses.fields(self)]

    def __getitem__(self, key: str):
        if key in self.keys():
            return getattr(self, key)
        raise KeyError(key)

    def __contains__(self, key) -> bool:
        return key in self.keys()

    def get(self, key: str, default=None):
        return getattr(self, key) if key in self.keys() else default
