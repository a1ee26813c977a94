"""Machine kinematics: X-Y identity and the table-tilting A/C machine (thesis Sec. 4.3-4.4).

    kin = kinematics_for(load_machine("five_axis_trt"))
    ik = kin.inverse(C, O, branch="negative")            # ik.Q (N, 5): x, y, z, a, c
    ik = kin.inverse_derivatives(C_derivs, O_derivs)     # ik.derivatives (4, N, 5) in u
    Qs = to_arc_length(ik.derivatives, C_derivs)         # Q, Q_s, Q_ss, Q_sss
    C, O = kin.forward(ik.Q)

Names are exported lazily (nurbs_cnc.core._lazy), for start-up time: the run settings take the
branch names from the light ``branches`` module without importing the models.
"""
from __future__ import annotations

from nurbs_cnc.core._lazy import lazy_exports

__all__ = lazy_exports(globals(), {
    "arclength_chain": ("parameter_rates", "reparametrize", "to_arc_length"),
    "base": ("KinematicModel",),
    "branches": ("BRANCHES",),
    "factory": ("kinematics_for", "kinematics_for_path"),
    "results": ("IKStatus", "InverseResult", "ToolPose"),
    "rotations": ("orientation_from_rotary",),
    "table_tilting_ac": ("OFFSET_KEYS", "PROGRAM_SIGNS", "TableTiltingAC"),
    "xy_table": ("XYTable",),
})
