"""The rounded_square CL example fitted with the default options, as ``nurbs-cnc fit`` fits any CL file."""
from __future__ import annotations

from nurbs_cnc.examples._cache import default_fit

NAME, CASE, DESCRIPTION, options, document, build = default_fit("rounded_square")
