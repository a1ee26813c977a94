"""Where a run's toolpath comes from: a toolpath JSON document, a built-in example, or a CL
file to fit (the fitter stage)."""
from __future__ import annotations

from pathlib import Path

from nurbs_cnc.core.errors import InputError
from nurbs_cnc.io.toolpath_document import ToolpathDocument

__all__ = ["fit_cl_text", "load_toolpath"]


def fit_cl_text(text: str, source_id: str, fmt: str | None = None) -> tuple[ToolpathDocument, dict]:
    """Fit CL data (CSV / APT / G-code text) -> (toolpath document, JSON-able fit report).

    Uses the fitting core (nurbs_cnc.core.fitting.fit_toolpath) and the CL readers
    (nurbs_cnc.io.cl_files)."""
    try:
        from nurbs_cnc.core.fitting import fit_toolpath
        from nurbs_cnc.io import cl_files
    except ImportError as error:
        raise InputError(f"fitting CL data needs the fitting core, which is not available here: {error}") from None
    cl = cl_files.parse_cl(text, fmt=fmt, source=source_id) if hasattr(cl_files, "parse_cl") else \
        cl_files.read_cl_text(text, source_id)
    result = fit_toolpath(cl)
    document = result.to_document() if hasattr(result, "to_document") else \
        ToolpathDocument.from_spline(result.spline, source={"id": source_id})
    report = result.report.to_dict() if hasattr(result.report, "to_dict") else dict(result.report)
    return document, report


def load_toolpath(spec: str) -> ToolpathDocument:
    """A toolpath from ``spec``: a .json toolpath document, an example name (nurbs-cnc example),
    or a CL file (fitted)."""
    path = Path(spec)
    if path.suffix.lower() == ".json":
        return ToolpathDocument.from_file(path)
    if path.is_file():
        document, _ = fit_cl_text(path.read_text(encoding="utf-8"), path.name)
        return document
    try:
        from nurbs_cnc import examples
    except ImportError:
        examples = None
    if examples is not None and spec in examples.available():
        built = examples.build(spec)
        if isinstance(built, ToolpathDocument):
            return built
        document, _ = fit_cl_text(built, spec)
        return document
    known = ", ".join(examples.available()) if examples is not None else "none"
    raise InputError(f"toolpath {spec!r} is neither a file nor a built-in example (examples: {known})")
