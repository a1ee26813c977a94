"""Replay a bag: republish its serialized messages with the recorded timing and QoS.

``nurbs-cnc bag play BAG`` runs :func:`play`. Messages go out in receive-time order, the gap
between two of them being the recorded gap divided by ``rate``; each topic's publisher offers
the QoS its recorded publishers offered (reliability, durability; see
:func:`nurbs_cnc.bag.qos.adapt_offer_to_recorded`), so latched topics are latched again.

Pause and resume (node ``bag_player`` by default):

* ``/bag_player/set_paused`` (std_srvs/srv/SetBool): ``data: true`` pauses, ``false`` resumes;
* ``/bag_player/toggle_paused`` (std_srvs/srv/Trigger);

the response ``message`` is the new state, ``paused`` or ``playing``. Time stands still while
paused: playback continues where it stopped, with the recorded gaps.
"""
from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

from builtin_interfaces.msg import Time
from rclpy.duration import Duration
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock
from std_srvs.srv import SetBool, Trigger

from nurbs_cnc.bag import units
from nurbs_cnc.bag.qos import adapt_offer_to_recorded
from nurbs_cnc.bag.reader import BagReader
from nurbs_cnc.core.errors import InputError
from nurbs_cnc.ros import environment
from nurbs_cnc.ros.bag_bridge import message_class, qos_to_rclpy
from nurbs_cnc.ros.signals import StopOnSignal

CLOCK_TOPIC = "/clock"
# Below this much time to go the player stops sleeping and spins: time.sleep overshoots by
# 50-100 us idle and more under load; the spin keeps the schedule error well under a ms.
_SPIN_NS = 2_000_000


# -- playback -------------------------------------------------------------------------------
@dataclass(frozen=True)
class PlayOptions:
    """What to play and how.

    rate: speed factor (> 0). clock_hz: publish the bag time on /clock at this rate (None: off).
    delay: seconds between creating the publishers and the first message.
    wait_for_subscribers: wait (at most this many seconds) until every played topic has a
        subscriber before starting (None: do not wait).
    qos_depth: history depth of the publishers.
    """

    bag: Path | str
    rate: float = 1.0
    loop: bool = False
    topics: Sequence[str] | None = None
    clock_hz: float | None = None
    delay: float = 0.0
    wait_for_subscribers: float | None = None
    start_paused: bool = False
    qos_depth: int = 1000
    node_name: str = "bag_player"

    def __post_init__(self):
        if not self.rate > 0:
            raise InputError(f"rate must be > 0, got {self.rate}")
        if self.clock_hz is not None and not self.clock_hz > 0:
            raise InputError(f"clock rate must be > 0 Hz, got {self.clock_hz}")
        if self.delay < 0:
            raise InputError(f"delay must be >= 0 s, got {self.delay}")
        if self.qos_depth < 1:
            raise InputError(f"qos_depth must be >= 1, got {self.qos_depth}")


@dataclass
class PlayResult:
    """What a playback did; lateness is publish time minus scheduled time [ns]."""

    messages: int = 0
    passes: int = 0
    clock_messages: int = 0
    wall_time_s: float = 0.0
    paused_time_s: float = 0.0
    max_lateness_ns: int = 0
    late_messages: int = 0
    topic_counts: dict[str, int] = field(default_factory=dict)
    interrupted: bool = False

    def summary(self) -> str:
        state = "interrupted after" if self.interrupted else "played"
        return (f"{state} {self.messages} messages in {self.passes} pass(es), {self.wall_time_s:.3f} s "
                f"(paused {self.paused_time_s:.3f} s); {self.late_messages} published more than 1 ms "
                f"late, the latest {self.max_lateness_ns / 1e6:.3f} ms; {self.clock_messages} /clock messages")


class BagPlayer:
    """Publishes one bag on ``node``: publishers per topic, the schedule, pause state."""

    def __init__(self, node, options: PlayOptions):
        self.node = node
        self.options = options
        self.reader = BagReader(options.bag)
        if units.bag_units(self.reader.metadata.custom_data, str(self.reader.bag_dir)) == units.MM:
            node.get_logger().warning(f"{self.reader.bag_dir} was recorded before the messages went SI: its "
                                      "positions are mm and play as they were recorded (a viewer that expects "
                                      "REP 103 metres shows them 1000 times too large)")
        topics = list(self.reader.topics) if options.topics is None else [
            t if t.startswith("/") else "/" + t for t in options.topics]
        unknown = [t for t in topics if t not in self.reader.topics]
        if unknown:
            raise InputError(f"{self.reader.bag_dir} has no topic {unknown}; it has {sorted(self.reader.topics)}")
        if options.clock_hz is not None and CLOCK_TOPIC in topics:
            node.get_logger().warning("--clock given: the recorded /clock topic is not replayed")
            topics.remove(CLOCK_TOPIC)
        missing = []
        self.publishers = {}
        for name in topics:
            topic = self.reader.topics[name]
            try:
                cls = message_class(topic.type)
            except InputError:
                missing.append(f"{name} ({topic.type})")
                continue
            qos = adapt_offer_to_recorded(list(topic.offered_qos_profiles), options.qos_depth)
            self.publishers[name] = node.create_publisher(cls, name, qos_to_rclpy(qos))
        if missing and options.topics is not None:
            raise InputError(f"cannot play {', '.join(missing)}: message type not installed; "
                             "leave them out with --topics")
        if missing:     # e.g. the recorder's /tf: no tf2_msgs wheel here, a ROS install plays it
            node.get_logger().warning(f"not playing {', '.join(missing)}: message type not installed")
        self.clock_publisher = None
        if options.clock_hz is not None:
            self._clock_class = Clock
            self.clock_publisher = node.create_publisher(Clock, CLOCK_TOPIC, QoSProfile(depth=100))
        self._paused = threading.Event()
        if options.start_paused:
            self._paused.set()
        self._changed = threading.Condition()
        self.result = PlayResult(topic_counts={name: 0 for name in self.publishers})

    # -- pause state (called from service callbacks in another thread) -------------------
    @property
    def paused(self) -> bool:
        return self._paused.is_set()

    def set_paused(self, paused: bool) -> None:
        with self._changed:
            if paused:
                self._paused.set()
            else:
                self._paused.clear()
            self._changed.notify_all()

    def create_services(self) -> None:
        def set_paused(request, response):
            self.set_paused(bool(request.data))
            response.success = True
            response.message = "paused" if self.paused else "playing"
            return response

        def toggle(request, response):
            self.set_paused(not self.paused)
            response.success = True
            response.message = "paused" if self.paused else "playing"
            return response

        self.node.create_service(SetBool, "~/set_paused", set_paused)
        self.node.create_service(Trigger, "~/toggle_paused", toggle)

    # -- the schedule ---------------------------------------------------------------------
    def wait_for_subscribers(self, timeout: float, stop: threading.Event) -> None:
        deadline = time.monotonic() + timeout
        while not stop.is_set():
            lonely = [n for n, p in self.publishers.items() if p.get_subscription_count() == 0]
            if not lonely:
                return
            if time.monotonic() > deadline:
                raise InputError(f"no subscriber appeared within {timeout} s on {lonely}")
            time.sleep(0.01)

    def run(self, stop: threading.Event) -> PlayResult:
        """Play (and loop) until the end or until ``stop`` is set."""
        result = self.result
        started = time.perf_counter_ns()
        names = list(self.publishers)
        if not names and self.clock_publisher is None:
            return result
        while not stop.is_set():
            if not self._play_pass(names, stop):
                break
            result.passes += 1
            if not self.options.loop:
                break
        result.interrupted = stop.is_set()
        result.wall_time_s = (time.perf_counter_ns() - started) / 1e9
        return result

    def _play_pass(self, names: list[str], stop: threading.Event) -> bool:
        """One pass over the bag; False if stopped or the bag is empty."""
        rate = self.options.rate
        result = self.result
        clock_period = None if self.clock_publisher is None else int(1e9 / self.options.clock_hz)
        bag_start = None
        wall_start = 0
        next_clock = 0
        for message in self.reader.messages(topics=names):
            if bag_start is None:
                bag_start = message.log_time_ns
                wall_start = time.perf_counter_ns()
                next_clock = wall_start
            target = wall_start + int((message.log_time_ns - bag_start) / rate)
            while True:
                before = wall_start
                if clock_period is not None and next_clock < target:
                    wall_start, target = self._wait_until(next_clock, wall_start, target, stop)
                    next_clock += wall_start - before           # a pause shifts the ticks too
                    if stop.is_set():
                        return False
                    # The tick's scheduled bag time, not the wake-up's: a late tick must not run
                    # the clock ahead of the next message (or past the end of the bag).
                    self._publish_clock(bag_start + int((next_clock - wall_start) * rate))
                    next_clock += clock_period
                    continue
                wall_start, target = self._wait_until(target, wall_start, target, stop)
                next_clock += wall_start - before
                break
            if stop.is_set():
                return False
            self.publishers[message.topic].publish(message.data)
            lateness = time.perf_counter_ns() - target
            if lateness > result.max_lateness_ns:
                result.max_lateness_ns = lateness
            if lateness > 1_000_000:
                result.late_messages += 1
            result.messages += 1
            result.topic_counts[message.topic] += 1
        return bag_start is not None

    def _wait_until(self, when: int, wall_start: int, target: int, stop: threading.Event):
        """Sleep, then spin, until perf_counter_ns() >= when. A pause shifts the schedule by
        its length; returns the (possibly shifted) wall_start and target."""
        while True:
            if self._paused.is_set():
                paused_at = time.perf_counter_ns()
                with self._changed:
                    while self._paused.is_set() and not stop.is_set():
                        self._changed.wait(0.1)
                shift = time.perf_counter_ns() - paused_at
                self.result.paused_time_s += shift / 1e9
                wall_start, target, when = wall_start + shift, target + shift, when + shift
            if stop.is_set():
                return wall_start, target
            remaining = when - time.perf_counter_ns()
            if remaining <= 0:
                return wall_start, target
            if remaining > _SPIN_NS:
                # Wake early enough to spin the rest; a pause request wakes us at once.
                self._paused.wait(min((remaining - _SPIN_NS) / 1e9, 0.1))
                continue
            while time.perf_counter_ns() < when and not self._paused.is_set():
                pass

    def _publish_clock(self, bag_ns: int) -> None:
        sec, nanosec = divmod(int(bag_ns), 1_000_000_000)
        self.clock_publisher.publish(self._clock_class(clock=Time(sec=sec, nanosec=nanosec)))
        self.result.clock_messages += 1

    def drain(self, timeout: float = 5.0) -> None:
        """Wait until reliable subscribers acknowledged everything (so the tail is not lost)."""
        for publisher in self.publishers.values():
            publisher.wait_for_all_acked(Duration(nanoseconds=int(timeout * 1e9)))

    def close(self) -> None:
        self.reader.close()


def play(options: PlayOptions) -> PlayResult:
    """Start rclpy (through :mod:`nurbs_cnc.ros.environment`), play, shut down."""
    rclpy = environment.init(args=[])
    signals = StopOnSignal()
    stop = signals.event
    node = executor = spinner = player = None
    try:
        node = rclpy.create_node(options.node_name)
        player = BagPlayer(node, options)
        player.create_services()
        executor = rclpy.executors.SingleThreadedExecutor()
        executor.add_node(node)
        spinner = threading.Thread(target=executor.spin, name="bag_player_services", daemon=True)
        spinner.start()
        if options.wait_for_subscribers is not None:
            player.wait_for_subscribers(options.wait_for_subscribers, stop)
        if options.delay:
            stop.wait(options.delay)
        result = player.run(stop)
        if not stop.is_set():
            player.drain()
        return result
    finally:
        if executor is not None:
            executor.shutdown(timeout_sec=1.0)
        if spinner is not None:
            spinner.join(timeout=2.0)
        if player is not None:
            player.close()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        signals.restore()                      # after the shutdown: a signal during it only sets `stop`
