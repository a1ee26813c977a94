"""Servo control of the feed drives (thesis Ch. 5, Sec. 4.7): discrete drive plants, per-axis
controllers with a per-sample ``step``, their design helpers, loop analysis, batch closed-loop
simulation on the same step objects, and the X-Y contour error."""
from __future__ import annotations

from nurbs_cnc.core.control.analysis import (LoopAnalysis, UnstableDesignError, analyze_loop, bandwidth,
                                             check_stability, closed_loop_tf, loop_tf)
from nurbs_cnc.core.control.base import AxisController, Reference
from nurbs_cnc.core.control.closed_loop import ClosedLoopResult, simulate
from nurbs_cnc.core.control.contour import contour_error, path_distance
from nurbs_cnc.core.control.design import (LeadLagDesign, LoopShapingDesign, PolePlacementDesign, design_lead_lag,
                                           design_loop_shaping, design_pole_placement, drive_gain_from_loop_shaping)
from nurbs_cnc.core.control.factory import (CONTROLLER_TYPES, ServoAxis, build_axes, build_controller,
                                            build_controllers, build_plant, build_plants, drive_dynamics,
                                            resolve_spec)
from nurbs_cnc.core.control.feedforward import InversePlantFeedforward
from nurbs_cnc.core.control.lead_lag import LeadLag
from nurbs_cnc.core.control.loop_shaping import LoopShaping
from nurbs_cnc.core.control.pid import PID
from nurbs_cnc.core.control.plant import DriveDynamics, DrivePlant, Measurement
from nurbs_cnc.core.control.pole_placement import PolePlacement, RSTDesign, design_rst
from nurbs_cnc.core.control.sliding_mode import SlidingMode

__all__ = [
    "AxisController", "CONTROLLER_TYPES", "ClosedLoopResult", "DriveDynamics", "DrivePlant",
    "InversePlantFeedforward", "LeadLag", "LeadLagDesign", "LoopAnalysis", "LoopShaping", "LoopShapingDesign",
    "Measurement", "PID", "PolePlacement", "PolePlacementDesign", "RSTDesign", "Reference", "ServoAxis",
    "SlidingMode", "UnstableDesignError", "analyze_loop", "bandwidth", "build_axes", "build_controller",
    "build_controllers", "build_plant", "build_plants", "check_stability", "closed_loop_tf", "contour_error",
    "design_lead_lag", "design_loop_shaping", "design_pole_placement", "design_rst", "drive_dynamics",
    "drive_gain_from_loop_shaping", "loop_tf", "path_distance", "resolve_spec", "simulate",
]
