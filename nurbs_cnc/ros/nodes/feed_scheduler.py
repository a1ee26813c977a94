"""feed_scheduler: plans the feed profile of every toolpath it receives (Sec. 4.4-4.5).

Subscribes ``toolpath`` (latched JSON document), publishes ``feed_profile`` (std_msgs/String,
latched): the versioned feed-profile document (nurbs_cnc.io.feed_document) whose
``source.toolpath`` is the digest of the toolpath text it was planned for.

Parameters: machine, branch, v_max, a_max, j_max, chord_error, k_star, profile, thesis_curve (see README).
"""
from __future__ import annotations

from rclpy.node import Node
from std_msgs.msg import String

from nurbs_cnc.bag import cdr
from nurbs_cnc.core.errors import NurbsCncError
from nurbs_cnc.ros import qos
from nurbs_cnc.ros.diagnostics import ERROR, OK, Diagnostics
from nurbs_cnc.ros.nodes import common
from nurbs_cnc.ros.params import declare

PARAMS = common.run_params("machine", "branch", "v_max", "a_max", "j_max", "chord_error", "k_star",
                           "profile", "thesis_curve") + (common.EXECUTOR,)


class FeedScheduler(Node):
    def __init__(self, **kwargs):
        super().__init__("feed_scheduler", namespace=cdr.NAMESPACE, **kwargs)
        self.params = declare(self, PARAMS)
        self.diagnostics = Diagnostics(self)
        self.publisher = self.create_publisher(String, common.FEED_PROFILE, qos.LATCHED)
        self.create_subscription(String, common.TOOLPATH, self._on_toolpath, qos.LATCHED)

    def _on_toolpath(self, msg: String) -> None:
        from nurbs_cnc.io.feed_document import FeedDocument
        from nurbs_cnc.io.toolpath_document import ToolpathDocument
        from nurbs_cnc.pipeline.program import feed_limits, schedule_feed

        try:
            values = {p.name: self.get_parameter(p.name).value for p in PARAMS}
            config = common.run_config(values)
            toolpath = ToolpathDocument.from_json(msg.data)
            from nurbs_cnc.core.machine import load_machine

            machine = load_machine(config.machine)
            result = schedule_feed(toolpath, machine, config)
            document = FeedDocument.from_result(result, feed_limits(machine, config), source={
                "id": toolpath.source.get("id", "toolpath"), "toolpath": common.digest(msg.data),
                "machine": machine.name})
            self.publisher.publish(String(data=document.to_json()))
            self.diagnostics.publish(OK, "schedule", f"feed profile of {toolpath.source.get('id')!r}: "
                                     f"{result.duration:.4f} s ({result.status.value})",
                                     duration_s=result.duration, compute_time_s=result.compute_time)
        except (NurbsCncError, ValueError) as error:
            self.diagnostics.publish(ERROR, "schedule", f"cannot schedule the toolpath: {error}")


def main(argv=None) -> int:
    return common.node_main(FeedScheduler, argv)


if __name__ == "__main__":
    raise SystemExit(main())
