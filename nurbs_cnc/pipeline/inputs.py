"""Where a run's toolpath comes from: a toolpath JSON document, a built-in example, or CL data
to fit (the fitter stage: nurbs_cnc.io.cl_files + nurbs_cnc.core.fitting)."""
from __future__ import annotations

from pathlib import Path

from nurbs_cnc.core.errors import InputError
from nurbs_cnc.io.toolpath_document import ToolpathDocument

__all__ = ["fit_cl", "load_toolpath"]


def fit_cl(cl, *, fcp_eps: float = 1e-12, source: str | None = None, options=None) -> ToolpathDocument:
    """Fit CL data (CLData or (positions, tool_axes)) with ``options`` (FitOptions, default the
    thesis') -> toolpath document with the arc-length table, fit report and FCP. A fit that
    misses its tolerances raises ConvergenceError (the best fit travels as ``error.best``)."""
    from nurbs_cnc.core.fitting import fit_toolpath

    result = fit_toolpath(cl, options).raise_for_status()
    return result.to_document(fcp_eps=fcp_eps, **({"source": {"id": source}} if source else {}))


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
        if options is None:                     # a CL example ships the fit settings it needs
            import importlib

            module = importlib.import_module(examples.get(spec).module)
            options = module.fit_options() if hasattr(module, "fit_options") else None
        built = examples.build(spec)
        if isinstance(built, ToolpathDocument):
            return built
        from nurbs_cnc.io.cl_files import detect_format, parse_cl

        fmt = detect_format(Path(spec), built)
        return fit_cl(parse_cl(built, fmt, source=spec, machine=machine), fcp_eps=fcp_eps, source=spec,
                      options=options)
    raise InputError(f"toolpath {spec!r} is not a file or a built-in example "
                     f"(examples: {', '.join(examples.available()) or 'none'})")
