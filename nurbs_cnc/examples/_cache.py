"""Committed fits of the example toolpaths (``data/<name>.json``) and how to regenerate them.

A fitted example is loaded from its JSON document instead of being refitted on every use: it is
then identical on every machine (a refit could take another path through the tolerance loop on a
different BLAS or SuperLU build) and costs a file read. The document holds the fit report (with
the iteration history, without the wall-clock time) and the arc-length table at eps 1e-12.

Two kinds: ``<case>_fit`` is a CL example fitted with the default options, as any CL file is;
``toolpath1_toolpath``, ``spiral_toolpath`` and ``fan_toolpath`` are the thesis' reproductions
(their modules give the settings and why), which the interpolation, feed and servo figures use.

Regenerate after changing the fitter or a case (a test compares each file with a fresh fit)::

    python -m nurbs_cnc.examples._cache            # all cases
    python -m nurbs_cnc.examples._cache fan_toolpath
"""
from __future__ import annotations

import dataclasses
import importlib
import sys
from functools import lru_cache
from pathlib import Path

DATA = Path(__file__).resolve().parent / "data"
ARC_EPS = 1e-12
THESIS = ("toolpath1_toolpath", "spiral_toolpath", "fan_toolpath")
DEFAULT = ("toolpath1_fit", "spiral_fit", "fan_fit", "fan_half_fit", "rounded_square_fit")
CASES = THESIS + DEFAULT


def path(name: str) -> Path:
    return DATA / f"{name}.json"


def default_fit(case: str):
    """NAME, CASE, DESCRIPTION, options, document, build of the default fit of CL example ``case``."""
    name = f"{case}_fit"

    def options():
        from nurbs_cnc.core.fitting import FitOptions

        return FitOptions()

    def document():
        """The fitted toolpath document (cached in nurbs_cnc/examples/data)."""
        return load(name)

    description = f"{case} CL example fitted with the default options (FitOptions()); with arc-length table"
    return name, case, description, options, document, document


def fresh_document(name: str):
    """Fit the case now and return its document (what :func:`load` must equal)."""
    from nurbs_cnc.core.fitting import fit_toolpath
    from nurbs_cnc.io.toolpath_document import from_fit

    if name not in CASES:
        from nurbs_cnc.core.errors import InputError

        raise InputError(f"no cached fit {name!r}; cases: {', '.join(CASES)}")
    fitted = importlib.import_module(f"nurbs_cnc.examples.{name}")
    case = importlib.import_module(f"nurbs_cnc.examples.{fitted.CASE}")
    result = fit_toolpath(case.cl_data(), fitted.options()).raise_for_status()
    document = from_fit(result, arc_eps=ARC_EPS,
                        source={"id": name, "cl_example": fitted.CASE, "generator": "nurbs_cnc.fit"})
    report = dict(document.fit_report)
    report.pop("elapsed_s", None)  # wall-clock time would make every regeneration differ
    return dataclasses.replace(document, fit_report=report)


@lru_cache(maxsize=None)
def load(name: str):
    """The committed document of a fitted example, with its arc-length table (ToolpathDocument;
    immutable, shared)."""
    from nurbs_cnc.io.toolpath_document import ToolpathDocument

    return ToolpathDocument.from_file(path(name)).with_arc_length(ARC_EPS)


def regenerate(names=None) -> list[Path]:
    written = []
    for name in names or CASES:
        document = dataclasses.replace(fresh_document(name), arc_length=None)
        written.append(document.to_file(path(name)))
        load.cache_clear()
    return written


if __name__ == "__main__":
    for p in regenerate(sys.argv[1:] or None):
        print(f"wrote {p}")
