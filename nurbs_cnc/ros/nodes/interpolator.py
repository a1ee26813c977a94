"""interpolator: the tool reference of every sample (Sec. 4.2.2), running ahead of the plant.

Subscribes ``toolpath`` and ``feed_profile`` (latched; paired by the toolpath digest) and
``/clock``. Service ``~/cycle_start`` (Trigger) starts a run: ``run_state`` goes to running with
the run's sample count N, and ``tool_reference`` (geometry_msgs/PoseStamped, stamp t_k = k Ts,
position = tool tip [mm], orientation z-axis = tool axis) is published in aligned blocks of the
ReferenceStage while k < clock + lookahead. ``~/feed_hold`` (SetBool) is not implemented: it
answers success=false (see README).

Parameters: machine (for Ts), settle_time [s], lookahead (samples ahead of /clock).
"""
from __future__ import annotations

from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String
from std_srvs.srv import SetBool, Trigger

from nurbs_cnc.core.errors import NurbsCncError
from nurbs_cnc.ros import convert, qos
from nurbs_cnc.ros.diagnostics import ERROR, OK, Diagnostics
from nurbs_cnc.ros.nodes import common
from nurbs_cnc.ros.params import Param, declare

PARAMS = common.run_params("machine", "settle_time") + (
    Param("lookahead", 300, "samples the reference runs ahead of /clock", 1, 100000),
    common.EXECUTOR,
)
NAME = "interpolator"


class Interpolator(Node):
    def __init__(self, **kwargs):
        super().__init__(NAME, namespace=common.NAMESPACE, **kwargs)
        self.params = declare(self, PARAMS)
        from nurbs_cnc.core.machine import load_machine

        self.machine = load_machine(self.params["machine"])
        self.ts_ns = int(round(self.machine.sample_time * 1e9))
        self.diagnostics = Diagnostics(self)
        self.reference_pub = self.create_publisher(PoseStamped, common.TOOL_REFERENCE, qos.STREAM)
        self.state_pub = self.create_publisher(String, common.RUN_STATE, qos.LATCHED)
        self.create_subscription(String, common.TOOLPATH, self._on_toolpath, qos.LATCHED)
        self.create_subscription(String, common.FEED_PROFILE, self._on_feed, qos.LATCHED)
        self.create_subscription(Clock, common.CLOCK, self._on_clock, qos.STREAM)
        self.create_service(Trigger, "~/cycle_start", self._on_cycle_start)
        self.create_service(SetBool, "~/feed_hold", self._on_feed_hold)
        self.toolpath = self.toolpath_digest = self.feed = None
        self.stage = None
        self.run = 0
        self.next_block = 0
        self.clock_k = 0
        self.running = False
        self._msg = PoseStamped()
        self._msg.header.frame_id = "workpiece"
        self._state("idle")

    # -- documents ------------------------------------------------------------------------------
    def _state(self, state: str, **fields) -> None:
        self.state_pub.publish(String(data=common.state_message(NAME, state, run=self.run, **fields)))

    def _on_toolpath(self, msg: String) -> None:
        from nurbs_cnc.io.toolpath_document import ToolpathDocument

        try:
            self.toolpath = ToolpathDocument.from_json(msg.data)
            self.toolpath_digest = common.digest(msg.data)
            self._prepare()
        except NurbsCncError as error:
            self.diagnostics.publish(ERROR, "toolpath", f"toolpath rejected: {error}")

    def _on_feed(self, msg: String) -> None:
        from nurbs_cnc.io.feed_document import FeedDocument

        try:
            self.feed = FeedDocument.from_json(msg.data)
            self._prepare()
        except NurbsCncError as error:
            self.diagnostics.publish(ERROR, "feed_profile", f"feed profile rejected: {error}")

    def _prepare(self) -> None:
        from nurbs_cnc.pipeline.program import check_lengths, feed_correction_of
        from nurbs_cnc.pipeline.reference import ReferenceStage

        if self.running or self.toolpath is None or self.feed is None:
            return
        if self.feed.source.get("toolpath") != self.toolpath_digest:
            return                      # the profile of another (older or newer) toolpath
        fcp = feed_correction_of(self.toolpath)
        check_lengths(self.feed.profile, fcp)
        self.stage = ReferenceStage(self.toolpath, fcp, self.feed.profile, self.machine.sample_time,
                                    settle_time=self.get_parameter("settle_time").value)
        self._state("ready", steps=self.stage.n_samples, toolpath=self.toolpath_digest,
                    duration_s=self.feed.profile.duration)

    # -- the run --------------------------------------------------------------------------------
    def _on_cycle_start(self, request, response):
        if self.running:
            response.success, response.message = False, f"run {self.run} is still running"
        elif self.stage is None:
            response.success, response.message = False, "not ready: no toolpath with a matching feed profile yet"
        elif self.reference_pub.get_subscription_count() == 0:
            response.success, response.message = False, "nobody subscribes tool_reference (inverse_kinematics?)"
        else:
            self.run += 1
            self.next_block, self.clock_k, self.running = 0, 0, True
            self._state("running", steps=self.stage.n_samples, toolpath=self.toolpath_digest)
            self._produce()
            response.success, response.message = True, f"run {self.run}: {self.stage.n_samples} samples"
        return response

    def _on_feed_hold(self, request, response):
        response.success = False
        response.message = ("feed hold is not implemented: the reference is planned ahead in blocks and a "
                            "jerk-limited stop and re-plan from rest are not built yet; use drive_plant/emergency_stop")
        return response

    def _on_clock(self, msg: Clock) -> None:
        if self.running:
            self.clock_k = convert.stamp_ns(msg.clock) // self.ts_ns
            self._produce()

    def _produce(self) -> None:
        stage, lookahead = self.stage, self.get_parameter("lookahead").value
        msg, pub, ts_ns = self._msg, self.reference_pub, self.ts_ns
        header, pose = msg.header, msg.pose
        while self.next_block < stage.n_blocks and self.next_block * stage.block_size < self.clock_k + lookahead:
            block = stage.block(self.next_block)
            for i, (p, q) in enumerate(zip(block.position.tolist(), block.quaternion.tolist())):
                t = (block.k0 + i) * ts_ns
                header.stamp.sec, header.stamp.nanosec = divmod(t, convert.NANOSECONDS)
                pose.position.x, pose.position.y, pose.position.z = p
                o = pose.orientation
                o.x, o.y, o.z, o.w = q
                pub.publish(msg)
            self.next_block += 1
        if self.next_block >= stage.n_blocks:
            self.running = False
            self._state("done", steps=stage.n_samples, toolpath=self.toolpath_digest)
            self.diagnostics.publish(OK, "reference", f"run {self.run}: all {stage.n_samples} references sent")


def main(argv=None) -> int:
    return common.node_main(Interpolator, argv)


if __name__ == "__main__":
    raise SystemExit(main())
