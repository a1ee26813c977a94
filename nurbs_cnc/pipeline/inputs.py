"""Where a run's toolpath comes from: a toolpath JSON document, a built-in example, or CL data
to fit (the fitter stage: nurbs_cnc.io.cl_files + nurbs_cnc.core.fitting)."""
from __future__ import annotations

from pathlib import Path

from nurbs_cnc.core.errors import ConvergenceError, InputError
from nurbs_cnc.io.toolpath_document import ToolpathDocument, attach_feed_correction, from_fit

__all__ = ["check_runnable", "fit_cl", "load_toolpath"]


def fit_cl(cl, *, fcp_eps: float = 1e-12, source: str | None = None, options=None) -> ToolpathDocument:
    """Fit CL data (CLData or (positions, tool_axes)) with ``options`` (FitOptions, default the
    defaults) -> toolpath document with the arc-length table, fit report and FCP. A fit that
    misses its tolerances raises ConvergenceError (the best fit travels as ``error.best``); an
    FCP that cannot meet ``fcp_eps`` takes the tightest eps the table supports (the document's
    ``feed_correction.eps_mse`` says which)."""
    from nurbs_cnc.core.fitting import fit_toolpath

    result = fit_toolpath(cl, options).raise_for_status()
    document = from_fit(result, **({"source": {"id": source}} if source else {}))
    return document if fcp_eps is None else attach_feed_correction(document, fcp_eps, loosen=True)


def check_runnable(document: ToolpathDocument, where: str) -> ToolpathDocument:
    """A document whose fit missed its tolerances (written by ``fit --keep-best`` for inspection)
    is not run: a tool on it would leave the program. Documents without a fit report (exact
    curves) pass."""
    report = document.fit_report or {}
    status = report.get("status", "converged")
    if status != "converged":
        raise ConvergenceError(f"{where}: the toolpath's fit did not meet its tolerances (status {status}: "
                               f"{report.get('message', 'no message')}); it was written for inspection "
                               f"(fit --keep-best) and is not run - refit the CL data")
    return document


def load_toolpath(spec: str, *, fcp_eps: float = 1e-12, machine=None, options=None) -> ToolpathDocument:
    """A toolpath from ``spec``: a .json toolpath document, a CL file (CSV / APT / G-code,
    fitted with ``options``, default FitOptions()), or a built-in example name (see
    ``nurbs-cnc example``; a CL example is fitted like any CL file)."""
    path = Path(spec)
    if path.suffix.lower() == ".json":
        return check_runnable(ToolpathDocument.from_file(path), str(path))
    if path.is_file():
        from nurbs_cnc.io.cl_files import read_cl

        return fit_cl(read_cl(path, machine=machine), fcp_eps=fcp_eps, options=options)
    from nurbs_cnc import examples

    if spec in examples.available():
        built = examples.build(spec)
        if isinstance(built, ToolpathDocument):
            return built
        from nurbs_cnc.io.cl_files import detect_format, parse_cl

        fmt = detect_format(Path(spec), built)
        return fit_cl(parse_cl(built, fmt, source=spec, machine=machine), fcp_eps=fcp_eps, source=spec,
                      options=options)
    raise InputError(f"toolpath {spec!r} is not a file or a built-in example "
                     f"(examples: {', '.join(examples.available()) or 'none'})")
