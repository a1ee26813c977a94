"""feed_scheduler: plans the feed profile of every toolpath it receives (Sec. 4.4-4.5).

Subscribes ``toolpath`` (latched JSON document), publishes ``feed_profile`` (std_msgs/String,
latched): the versioned feed-profile document (nurbs_cnc.io.feed_document) whose
``source.toolpath`` is the digest of the toolpath text it was planned for. A program document
(version 2) gets the program's feed schedule (feed-profile document version 2: one profile over
all segments, rapids and junctions; nurbs_cnc.pipeline.part_run.schedule_part_program).

Parameters: machine and branch (start-up only), v_max, a_max, j_max, chord_error, k_star,
profile, thesis_curve (see the README's run settings). A new value of a live one re-plans the
last toolpath, so ``ros2 param set /cnc/feed_scheduler v_max 100`` publishes a new profile.
"""
from __future__ import annotations

from rclpy.node import Node
from std_msgs.msg import String

from nurbs_cnc.bag import cdr
from nurbs_cnc.core.errors import NurbsCncError
from nurbs_cnc.core.machine import Machine, load_machine
from nurbs_cnc.pipeline.config import RunConfig
from nurbs_cnc.ros import qos
from nurbs_cnc.ros.diagnostics import ERROR, OK, Diagnostics, Updater
from nurbs_cnc.ros.nodes import common
from nurbs_cnc.ros.nodes.parameters import parameters_of
from nurbs_cnc.ros.params import declare

# Start-up time: the modules that import scipy (the documents and the schedule) are imported
# in the callbacks that need them, so the node reaches its executor without them
# (nurbs_cnc.core._lazy).

PARAMS = parameters_of("feed_scheduler")


class FeedSchedulerNode(Node):
    """The feed scheduler node; ``machine``: the Machine its process loaded already (compose)."""

    def __init__(self, machine: Machine | None = None, **kwargs):
        super().__init__("feed_scheduler", namespace=cdr.NAMESPACE, **kwargs)
        self.params = declare(self, PARAMS)
        self.machine = load_machine(self.params["machine"], reuse=machine)
        self.diagnostics = Diagnostics(self)
        self.publisher = self.create_publisher(String, common.FEED_PROFILE, qos.LATCHED)
        self.create_subscription(String, common.TOOLPATH, self._on_toolpath, qos.LATCHED)
        self.last_toolpath: str | None = None
        self.add_post_set_parameters_callback(self._on_parameters)
        self.schedules = 0
        self.last_schedule: dict = {}
        self.updater = Updater(self.diagnostics, self)
        self.updater.add("schedule", common.hardware_id(self.params["machine"], "feed_scheduler"), self._status)

    def _on_parameters(self, changed) -> None:
        if self.last_toolpath is not None and any(p.name in self.params for p in changed):
            self._schedule(self.last_toolpath)

    def _status(self) -> tuple:
        if not self.schedules:
            return OK, "no feed profile yet", {"schedules": 0}
        return OK, "ok", {"schedules": self.schedules, **self.last_schedule}

    def _on_toolpath(self, msg: String) -> None:
        self.last_toolpath = msg.data
        self._schedule(msg.data)

    def _schedule(self, text: str) -> None:
        from nurbs_cnc.io.feed_document import FeedDocument
        from nurbs_cnc.io.program_document import ProgramDocument, toolpath_or_program
        from nurbs_cnc.pipeline.part_run import schedule_part_program
        from nurbs_cnc.pipeline.program import feed_limits, schedule_feed

        try:
            config = RunConfig.from_parameters({p.name: self.get_parameter(p.name).value for p in PARAMS})
            toolpath = toolpath_or_program(text)
            source = {"id": toolpath.source.get("id", "toolpath"), "toolpath": common.digest(text),
                      "machine": self.machine.name}
            if isinstance(toolpath, ProgramDocument):
                document = schedule_part_program(toolpath, self.machine, config, source=source)
            else:
                result = schedule_feed(toolpath, self.machine, config)
                document = FeedDocument.from_result(result, feed_limits(self.machine, config), source=source)
            self.publisher.publish(String(data=document.to_json()))
            self.schedules += 1
            self.last_schedule = {"duration_s": document.duration, "status": document.status}
            self.diagnostics.publish(OK, "schedule", f"feed profile of {toolpath.source.get('id')!r}: "
                                     f"{document.duration:.4f} s ({document.status})",
                                     duration_s=document.duration,
                                     compute_time_s=(document.schedule or {}).get("compute_time_s", 0.0))
        except (NurbsCncError, ValueError) as error:
            self.diagnostics.publish(ERROR, "schedule", f"cannot schedule the toolpath: {error}")


def main(argv=None) -> int:
    return common.node_main(FeedSchedulerNode, argv)


if __name__ == "__main__":
    raise SystemExit(main())
