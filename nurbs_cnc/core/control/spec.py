"""What a controller spec names (nurbs_cnc.core.control.factory): the controller types, the
parameters of each and the options every type takes.

Light on purpose (no numpy, no scipy): the run settings declare their choices from it
(nurbs_cnc.pipeline.config), and a node declares its parameters before it builds a controller.
"""
from __future__ import annotations

__all__ = ["CONTROLLER_TYPES", "OPTIONS", "PARAMETERS"]

OPTIONS = ("feedforward", "discretization", "anti_windup", "zoh_compensation")
PARAMETERS = {
    "pid": ("kp", "ki", "kd", "derivative_filter_s"),
    "lead_lag": ("kc", "alpha", "tc_s", "ki", "crossover_rad_s", "bandwidth_hz", "phase_margin_deg", "ki_ratio"),
    "loop_shaping": ("kc", "alpha", "crossover_rad_s", "ki", "bandwidth_hz", "phase_margin_deg", "ki_ratio"),
    "pole_placement": ("natural_frequency_rad_s", "bandwidth_hz", "damping", "cancel_zeros",
                       "observer_frequency_rad_s"),
    "sliding_mode": ("lambda", "ks", "rho", "d_min", "d_max"),
}
CONTROLLER_TYPES = tuple(PARAMETERS)
