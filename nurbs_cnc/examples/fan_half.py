"""The fit study's fan (Sec. 3.4.4, Figs. 3.13-3.15): the first half of ``fan``, 45 points, 370 x 183 mm.

The thesis fitted it with 20 control points (first three and the last fixed, one node per pass at
the worst point) for several beta and alpha; see test/core/fitting/test_objectives_fan.py.
"""
from __future__ import annotations

NAME = "fan_half"
DESCRIPTION = "Fit-study fan CL data (Sec. 3.4.4): first half of the fan, 45 points, 370 x 183 mm (CSV, z = 0)"


def cl_data():
    from nurbs_cnc.examples.fan import half_positions
    from nurbs_cnc.io.cl_files import CLData

    return CLData(positions=half_positions(), source_id=NAME)


def build() -> str:
    from nurbs_cnc.io.cl_files import format_csv

    return format_csv(cl_data(), header=DESCRIPTION + "\nx y z: tool tip [mm]")
