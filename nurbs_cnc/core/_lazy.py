"""Lazy package exports (PEP 562), for start-up time.

A package whose modules import scipy exports its names through :func:`lazy_exports`: ``from
nurbs_cnc.core.control import build_axes`` imports ``factory`` on first use, and importing a
light submodule (``nurbs_cnc.core.feed.constraints``, where the settings of a node's parameters
are declared) does not import the rest of the package. A node then reaches its executor without
scipy, and imports it when its first request needs it.
"""
from __future__ import annotations

import importlib
from typing import Mapping, Sequence

__all__ = ["lazy_exports"]


def lazy_exports(namespace: dict, table: Mapping[str, Sequence[str]]) -> list[str]:
    """Install ``__getattr__`` / ``__dir__`` in a package's ``namespace`` (its ``globals()``) for
    ``table`` (submodule -> names it exports); returns the sorted names for ``__all__``."""
    where = {name: module for module, names in table.items() for name in names}
    package = namespace["__name__"]

    def __getattr__(name: str):
        module = where.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(f"{package}.{module}"), name)
        namespace[name] = value
        return value

    def __dir__():
        return sorted(set(namespace) | set(where))

    namespace["__getattr__"] = __getattr__
    namespace["__dir__"] = __dir__
    return sorted(where)
