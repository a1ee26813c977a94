"""The run as plain Python stages (no rclpy), in the order the node graph runs them.

    program = load_program("part.nc")                               # an NC program -> Program (segments)
    program = prepare_program(toolpath, machine, config)          # FCP attached, feed scheduled
    run = prepare_part_program(ProgramDocument.from_program(load_program("part.nc")), config)
    result = run_offline(program, config)                         # reference -> IK -> servo/plant -> FK
    result.metrics                                                # tracking / contour / limit summary

Each ROS node wraps exactly one stage (interpolator: :class:`ReferenceStage`, or :class:`ProgramReferenceStage` for a part program, inverse_kinematics:
:class:`AxisReferenceStage`, servo_controller: :class:`ServoStage`, drive_plant:
:class:`PlantStage` + :class:`ToolStateStage`), and the offline chain calls them on the same
aligned blocks, so a graph run reproduces :func:`run_offline` bit for bit.

Names are exported lazily (nurbs_cnc.core._lazy), for start-up time: a node declares its
parameters from the light modules here (the settings) and imports scipy at its first request.
"""
from __future__ import annotations

from nurbs_cnc.core._lazy import lazy_exports

__all__ = lazy_exports(globals(), {
    "axis_reference": ("AxisReferenceChunk", "AxisReferenceStage"),
    "blocks": ("BLOCK", "block_count", "block_span"),
    "config": ("RunConfig",),
    "feed_hold": ("FeedTimeline", "HoldPlan", "plan_hold", "plan_resume"),
    "offline": ("OfflineResult", "run_offline"),
    "part_program": ("ProgramBuild", "ProgramOptions", "build_program", "load_program"),
    "part_run": ("PartProgramRun", "prepare_part_program", "schedule_part_program"),
    "plant": ("JointSample", "PlantStage", "ToolStateStage"),
    "program": ("RunProgram", "prepare_program", "schedule_feed"),
    "reference": ("ProgramReferenceStage", "ReferenceBlock", "ReferenceStage", "transport_poses"),
    "servo": ("ServoStage",),
})
