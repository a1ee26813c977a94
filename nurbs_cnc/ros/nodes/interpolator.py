"""interpolator: the tool reference of every sample (Sec. 4.2.2), running ahead of the plant.

Subscribes ``toolpath`` and ``feed_profile`` (latched; paired by the toolpath digest) and
``/clock``. Service ``~/cycle_start`` (Trigger) starts a run: ``run_state`` goes to running with
the run's sample count N (refused while the drive plant still runs or waits to start a run:
the new references would overtake the ones it executes), and ``tool_reference`` (geometry_msgs/PoseStamped, stamp t_k = k Ts,
position = tool tip [m], orientation z-axis = tool axis) is published in aligned blocks of the
ReferenceStage while k < clock + lookahead.

``~/feed_hold`` (SetBool): true stops the tool along the path - from the first sample not yet
sent, at the next instant of zero tangential acceleration, a limited-jerk stop with the
gentlest transition bounds the schedule used (so the drives can follow it) - and the run
becomes open-ended (``run_state`` steps = OPEN_STEPS, hold = holding / held) while the tool
rests; false re-plans the rest of the path from rest with the feed core and publishes the new
N. See nurbs_cnc.pipeline.feed_hold.

A part program (a program document on ``toolpath`` with its version-2 feed profile) runs all its
segments in this one cycle start (nurbs_cnc.pipeline.ProgramReferenceStage), and ``run_state``
says where the tool is whenever it enters another segment: ``segment`` (index), ``line`` (its
first source line) and ``lines`` (first, last), ``kind``, ``percent`` (of the program's length)
and ``program`` (running / held / done).

Parameters: machine (for Ts) and branch (for the re-plan's constraint curve), both start-up
only; settle_time [s] (a new value re-prepares the program for the next run), lookahead
(samples ahead of /clock).
"""
from __future__ import annotations

import threading

from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String
from std_srvs.srv import SetBool, Trigger

from nurbs_cnc.bag import cdr, units
from nurbs_cnc.core.errors import NurbsCncError
from nurbs_cnc.core.feed import FeedLimits
from nurbs_cnc.core.machine import Machine, load_machine
from nurbs_cnc.ros import convert, qos
from nurbs_cnc.ros.bag_bridge import check_layout
from nurbs_cnc.ros.diagnostics import ERROR, OK, Diagnostics, Updater
from nurbs_cnc.ros.nodes import common
from nurbs_cnc.ros.nodes.parameters import parameters_of
from nurbs_cnc.ros.params import declare

# Start-up time: the modules that import scipy (the documents, the reference stage, the feed
# hold's re-plans) are imported in the callbacks that need them, so the node reaches its executor
# without them (nurbs_cnc.core._lazy).

OPEN_STEPS = 2**31 - 1          # the sample count of a held (open-ended) run

PARAMS = parameters_of("interpolator")
NAME = "interpolator"


class InterpolatorNode(Node):
    """The interpolator node; ``machine``: the Machine its process loaded already (compose)."""

    def __init__(self, machine: Machine | None = None, **kwargs):
        super().__init__(NAME, namespace=cdr.NAMESPACE, **kwargs)
        self.params = declare(self, PARAMS)
        self.machine = load_machine(self.params["machine"], reuse=machine)
        self.ts_ns = cdr.sample_period_ns(self.machine.sample_time)
        self.diagnostics = Diagnostics(self)
        self.reference_pub = self.create_publisher(PoseStamped, common.TOOL_REFERENCE, qos.STREAM)
        self.state_pub = self.create_publisher(String, common.RUN_STATE, qos.LATCHED)
        self.create_subscription(String, common.TOOLPATH, self._on_toolpath, qos.LATCHED)
        self.create_subscription(String, common.FEED_PROFILE, self._on_feed, qos.LATCHED)
        self.create_subscription(Clock, common.CLOCK, self._on_clock, qos.STREAM_LIVE)
        self.create_subscription(String, common.RUN_STATE, self._on_run_state, common.RUN_STATE_SUBSCRIPTION)
        self.create_service(Trigger, "~/cycle_start", self._on_cycle_start)
        self.create_service(SetBool, "~/feed_hold", self._on_feed_hold)
        self.toolpath = self.toolpath_digest = self.feed = None
        self.stage = None
        self.part = None                # PartProgramRun of a part program
        self.segment = None             # the segment /clock is in (part programs)
        self.run = 0
        self.next_block = 0
        self.clock_k = 0
        self.running = False
        self.hold = None                # None | HoldPlan of the current hold
        self.curve = None               # constraint curve for re-plans (computed in a thread)
        self._layout = check_layout(cdr.PoseStampedLayout("workpiece"))
        self.plant_state: dict = {}
        self._state("idle")
        self.add_post_set_parameters_callback(self._on_parameters)
        self.updater = Updater(self.diagnostics, self)
        self.updater.add("reference", common.hardware_id(self.params["machine"], NAME), self._status)

    def _on_parameters(self, changed) -> None:
        """A new settle_time applies to the prepared program at once (and so to the next run)."""
        if any(p.name == "settle_time" for p in changed):
            try:
                self._prepare()
            except NurbsCncError as error:
                self.diagnostics.publish(ERROR, "settle_time", f"cannot prepare the program: {error}")

    def _status(self) -> tuple:
        stage = self.stage
        if stage is None:
            return OK, "no program", {"run": self.run}
        sent = min(self.next_block * stage.block_size, stage.n_samples)
        values = {"run": self.run, "running": self.running, "samples_sent": sent, "samples": stage.n_samples,
                  "lookahead_margin_samples": sent - self.clock_k if self.running else 0,
                  "hold": "" if self.hold is None else "held"}
        return OK, "held" if self.hold is not None else ("running" if self.running else "ok"), values

    # -- documents ------------------------------------------------------------------------------
    def _state(self, state: str, **fields) -> None:
        self.state_pub.publish(String(data=common.state_message(NAME, state, run=self.run, **fields)))

    def _on_run_state(self, msg: String) -> None:
        state = common.parse_state(msg.data)
        if state.get("node") == "drive_plant":
            self.plant_state = state

    def _on_toolpath(self, msg: String) -> None:
        from nurbs_cnc.io.program_document import toolpath_or_program

        try:
            self.toolpath = toolpath_or_program(msg.data)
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
        from nurbs_cnc.io.program_document import ProgramDocument
        from nurbs_cnc.pipeline.part_run import part_program_run
        from nurbs_cnc.pipeline.program import check_lengths, feed_correction_of
        from nurbs_cnc.pipeline.reference import ProgramReferenceStage, ReferenceStage

        if self.running or self.toolpath is None or self.feed is None:
            return
        if self.feed.source.get("toolpath") != self.toolpath_digest:
            return                      # the profile of another (older or newer) toolpath
        settle = self.get_parameter("settle_time").value
        if isinstance(self.toolpath, ProgramDocument):
            self.part = part_program_run(self.toolpath, self.feed, self.machine)
            self.stage = ProgramReferenceStage(self.part.interpolator(), self.feed.profile, self.machine.sample_time,
                                               settle_time=settle)
        else:
            self.part = None
            fcp = feed_correction_of(self.toolpath)
            check_lengths(self.feed.profile, fcp)
            self.stage = ReferenceStage(self.toolpath, fcp, self.feed.profile, self.machine.sample_time,
                                        settle_time=settle)
        self.settle_samples = self.stage.n_samples - self.stage.n_motion
        self.curve = None
        self._state("ready", steps=self.stage.n_samples, toolpath=self.toolpath_digest,
                    duration_s=self.feed.profile.duration)

    # -- the run --------------------------------------------------------------------------------
    def _on_cycle_start(self, request, response):
        if self.running:
            response.success, response.message = False, f"run {self.run} is still running"
        elif self.stage is None:
            response.success, response.message = False, "not ready: no toolpath with a matching feed profile yet"
        elif self.plant_state.get("state") in ("armed", "running"):
            # a new run's references would overtake the ones the plant still executes
            response.success, response.message = False, (f"the drive plant is still {self.plant_state['state']} "
                                                         f"(run {self.plant_state.get('run')})")
        elif self.reference_pub.get_subscription_count() == 0:
            response.success, response.message = False, "nobody subscribes tool_reference (inverse_kinematics?)"
        else:
            from nurbs_cnc.pipeline.feed_hold import FeedTimeline

            self.run += 1
            self.next_block, self.clock_k, self.running, self.hold, self.segment = 0, 0, True, None, None
            self.timeline = FeedTimeline.of(self.feed.profile)
            self.stage.replan(self.feed.profile, self.stage.n_motion + self.settle_samples)  # a held run's reset
            self._state("running", steps=self.stage.n_samples, toolpath=self.toolpath_digest)
            self._produce()
            response.success, response.message = True, f"run {self.run}: {self.stage.n_samples} samples"
        return response

    def _on_feed_hold(self, request, response):
        try:
            response.success, response.message = (self._hold() if request.data else self._resume())
        except NurbsCncError as error:
            response.success, response.message = False, f"feed hold failed: {error}"
        return response

    def _next_time(self) -> float:
        """Time of the first sample not sent yet: a re-plan starts there."""
        return self.next_block * self.stage.block_size * self.machine.sample_time

    def _hold(self) -> tuple[bool, str]:
        from nurbs_cnc.pipeline.feed_hold import plan_hold

        if not self.running:
            return False, "no run is producing references (the last ones of a run are sent already)"
        if self.hold is not None:
            return False, "the feed is already held"
        schedule = self.feed.schedule or {}
        limits = self.feed.limits or {}
        A = schedule.get("min_transition_A") or limits.get("A_max")
        J = schedule.get("min_transition_J") or limits.get("J_max")
        plan = plan_hold(self.timeline, self._next_time(), float(A), float(J), self.feed.profile.shape)
        if plan.timeline is None:
            return False, plan.reason
        self.hold, self.timeline = plan, plan.timeline
        self.stage.replan(plan.timeline, OPEN_STEPS)
        self._start_curve()
        self._state("running", steps=OPEN_STEPS, toolpath=self.toolpath_digest, hold="holding",
                    s_stop=plan.s_stop, t_stop=plan.t_stop, **self._program_state("held"))
        self.diagnostics.publish(OK, "feed_hold", f"feed hold: stopping from t = {plan.t_start:.3f} s, at rest "
                                 f"from t = {plan.t_stop:.3f} s at s = {plan.s_stop:.3f} mm")
        return True, f"stopping at s = {plan.s_stop:.6g} mm, at rest from t = {plan.t_stop:.6g} s"

    def _start_curve(self) -> None:
        from nurbs_cnc.pipeline.part_run import program_constraint_curve
        from nurbs_cnc.pipeline.program import feed_constraint_curve

        if self.curve is not None:
            return
        limits = dict(self.feed.limits or {})
        limits["scales"] = tuple(limits.get("scales", (1.0,)))

        def compute():
            if self.part is not None:
                self.curve = program_constraint_curve(self.part, self.machine, FeedLimits(**limits),
                                                      branch=self.get_parameter("branch").value)
                return
            self.curve = feed_constraint_curve(self.toolpath, self.machine, FeedLimits(**limits),
                                               branch=self.get_parameter("branch").value)

        threading.Thread(target=compute, name="constraint-curve", daemon=True).start()

    def _resume(self) -> tuple[bool, str]:
        from nurbs_cnc.pipeline.feed_hold import plan_resume, sample_count

        if self.hold is None:
            return False, "the feed is not held"
        if self.curve is None:
            return False, "the re-plan is still being prepared; try again in a moment"
        plan = plan_resume(self.timeline, self._next_time(), self.curve, self.hold.s_stop, self.feed.profile.shape)
        if plan.timeline is None:
            return False, plan.reason
        self.hold, self.timeline = None, plan.timeline
        n = sample_count(plan.timeline, self.machine.sample_time, self.settle_samples)
        self.stage.replan(plan.timeline, n)
        self._state("running", steps=n, toolpath=self.toolpath_digest, hold="resumed",
                    **self._program_state("running"))
        self.diagnostics.publish(OK, "feed_hold", f"resumed at t = {plan.t_start:.3f} s: {n} samples in all")
        return True, f"resumed: the run now has {n} samples"

    def _on_clock(self, msg: Clock) -> None:
        if self.running:
            # floor, not step_index: a /clock from elsewhere (a bag player) need not sit on the grid
            self.clock_k = convert.stamp_ns(msg.clock) // self.ts_ns
            self._produce()
            if self.running and self.part is not None:
                self._progress()

    def _program_state(self, program: str) -> dict:
        """The part-program fields of run_state ({} for a single toolpath)."""
        return {} if self.part is None else {"program": program}

    def _progress(self) -> None:
        """run_state with the segment and source line /clock is in, when it changes."""
        from nurbs_cnc.pipeline.part_run import program_position

        where = program_position(self.part, self.timeline.s(self.clock_k * self.machine.sample_time))
        if where["segment"] == self.segment:
            return
        self.segment = where["segment"]
        held = self.hold is not None
        self._state("running", steps=self.stage.n_samples, toolpath=self.toolpath_digest,
                    **self._program_state("held" if held else "running"), **({"hold": "holding"} if held else {}),
                    **where)

    def _produce(self) -> None:
        stage, lookahead = self.stage, self.get_parameter("lookahead").value
        pub, ts_ns, encode = self.reference_pub, self.ts_ns, self._layout.encode
        while self.next_block < stage.n_blocks and self.next_block * stage.block_size < self.clock_k + lookahead:
            block = stage.block(self.next_block)
            for i, (p, q) in enumerate(zip(units.to_si(block.position).tolist(), block.quaternion.tolist())):
                sec, nsec = cdr.step_stamp(block.k0 + i, ts_ns)
                pub.publish(encode(sec, nsec, p + q))          # pre-serialized PoseStamped (bag/cdr.py)
            self.next_block += 1
        if self.hold is not None or self.next_block < stage.n_blocks:
            return
        if self.next_block >= stage.n_blocks:
            self.running = False
            done = {} if self.part is None else {"program": "done", "percent": 100.0,
                                                 "segments": len(self.part.program)}
            self._state("done", steps=stage.n_samples, toolpath=self.toolpath_digest, **done)
            self.diagnostics.publish(OK, "reference", f"run {self.run}: all {stage.n_samples} references sent")


def main(argv=None) -> int:
    return common.node_main(InterpolatorNode, argv)


if __name__ == "__main__":
    raise SystemExit(main())
