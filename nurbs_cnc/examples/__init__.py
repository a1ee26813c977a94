"""Built-in seed cases, one module per case, discovered automatically.

A case module defines ``NAME`` (defaults to the module name), ``DESCRIPTION`` (one line) and
``build()``, which returns either a :class:`~nurbs_cnc.io.toolpath_document.ToolpathDocument`
(a ready toolpath) or the text of a CL file (data to fit). Modules whose name starts with ``_``
are skipped.

Start-up time: listing the cases imports every case module, so a case imports the fitter, io
and scipy inside the functions that need them (``nurbs-cnc example --list`` stays fast).
"""
from __future__ import annotations

import importlib
import pkgutil
from dataclasses import dataclass
from functools import lru_cache
from typing import Callable

from nurbs_cnc.core.errors import InputError

__all__ = ["Example", "available", "get", "build"]


@dataclass(frozen=True)
class Example:
    """One seed case: ``build()`` -> ToolpathDocument or CL-file text."""

    name: str
    description: str
    build: Callable[[], object]
    module: str


@lru_cache(maxsize=None)
def _registry() -> dict[str, Example]:
    found: dict[str, Example] = {}
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"{__name__}.{info.name}")
        name = getattr(module, "NAME", info.name)
        description = getattr(module, "DESCRIPTION", None)
        builder = getattr(module, "build", None)
        if not isinstance(description, str) or not callable(builder):
            raise RuntimeError(f"example module {module.__name__} must define DESCRIPTION (str) and build()")
        if name in found:
            raise RuntimeError(f"example name {name!r} is defined by both {found[name].module} and {module.__name__}")
        found[name] = Example(name=name, description=description.strip(), build=builder, module=module.__name__)
    return found


def available() -> dict[str, Example]:
    """All built-in cases by name, sorted."""
    return dict(_registry())


def get(name: str) -> Example:
    """The case called ``name``; InputError listing the known names otherwise."""
    registry = _registry()
    if name not in registry:
        raise InputError(f"unknown example {name!r}; available: {', '.join(registry) or 'none'}")
    return registry[name]


def build(name: str):
    """Build the case called ``name``: a ToolpathDocument or CL-file text."""
    return get(name).build()
