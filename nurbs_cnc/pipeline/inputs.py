"""Where a run's toolpath comes from: a toolpath JSON document, a built-in example, or CL data
to fit (the fitter stage: nurbs_cnc.io.cl_files + nurbs_cnc.core.fitting)."""
from __future__ import annotations

from pathlib import Path

from nurbs_cnc.core.errors import InputError
from nurbs_cnc.io.toolpath_document import ToolpathDocument, from_fit

__all__ = ["fit_cl", "load_toolpath"]


def fit_cl(cl, *, fcp_eps: float = 1e-12, source: str | None = None, options=None) -> ToolpathDocument:
    """Fit CL data (CLData or (positions, tool_axes)) with ``options`` (FitOptions, default the
    thesis') -> toolpath document with the arc-length table, fit report and FCP. A fit that
    misses its tolerances raises ConvergenceError (the best fit travels as ``error.best``)."""
    from nurbs_cnc.core.fitting import fit_toolpath

    result = fit_toolpath(cl, options).raise_for_status()
    return from_fit(result, fcp_eps=fcp_eps, **({"source": {"id": source}} if source else {}))


def example_fit_options(spec: str):
    """The fit settings a built-in CL example ships (FitOptions), or None when ``spec`` is no
    such example. The fan, for one, needs alpha = 1e-13 where the thesis' 1e-8 cannot hold its
    turns (nurbs_cnc/examples/fan.py)."""
    import importlib

    from nurbs_cnc import examples

    if spec not in examples.available():
        return None
    module = importlib.import_module(examples.get(spec).module)
    return module.fit_options() if hasattr(module, "fit_options") else None


def load_toolpath(spec: str, *, fcp_eps: float = 1e-12, machine=None, options=None) -> ToolpathDocument:
    """A toolpath from ``spec``: a .json toolpath document, a CL file (CSV / APT / G-code,
    fitted with ``options``), or a built-in example name (see ``nurbs-cnc example``; a CL
    example is fitted with its own ``fit_options()`` unless ``options`` are given)."""
    path = Path(spec)
    if path.suffix.lower() == ".json":
        return ToolpathDocument.from_file(path)
    if path.is_file():
        from nurbs_cnc.io.cl_files import read_cl

        return fit_cl(read_cl(path, machine=machine), fcp_eps=fcp_eps, options=options)
    from nurbs_cnc import examples

    if spec in examples.available():
        if options is None:
            options = example_fit_options(spec)
        built = examples.build(spec)
        if isinstance(built, ToolpathDocument):
            return built
        from nurbs_cnc.io.cl_files import detect_format, parse_cl

        fmt = detect_format(Path(spec), built)
        return fit_cl(parse_cl(built, fmt, source=spec, machine=machine), fcp_eps=fcp_eps, source=spec,
                      options=options)
    raise InputError(f"toolpath {spec!r} is not a file or a built-in example "
                     f"(examples: {', '.join(examples.available()) or 'none'})")
