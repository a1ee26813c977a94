"""Executor choice and the spin loop every nurbs_cnc executable uses.

Neither of rclpy's executors suits both ways the graph runs, so ``executor`` (a parameter of
every node) is ``auto`` by default: the EventsExecutor for a process holding one node, the
wait-set executor below for the composed graph. Measured with the 5-axis spiral at Ts = 1 ms
(interleaved runs of test/benchmarks/bench_graph.py's configurations, medians, 2 shared vCPUs):

=====================  ========  ================  ==================  ==========
graph                  executor  real-time factor  servo CPU per step  runs, load
=====================  ========  ================  ==================  ==========
separate processes     events    1.38              127 us              3, ~4
separate processes     waitset   1.18              163 us              3, ~4
one process            waitset   6.0               -                   5, ~2.7
one process            events    5.7               -                   5, ~2.7
=====================  ========  ================  ==================  ==========

* Across processes every sample wakes its subscriber's thread, and rmw_fastrtps attaches and
  detaches every entity's condition on each wait; the EventsExecutor (``rclpy.experimental``,
  driven by ``spin_once(timeout)`` - its ``spin()`` never delivered a message from another
  process here) is told of each message by the middleware instead.
* In one process a publish lands in the subscriber's history at once; the wait-set executor
  takes everything ready per wait, where the EventsExecutor queues and dispatches one event
  per message.
* ``single`` is rclpy's SingleThreadedExecutor (~430 lockstep steps/s across processes).

:func:`spin` ends on SIGINT/SIGTERM without shutting rclpy down first, so that the nodes can
hand their last samples to a recorder (:func:`flush_streams`) before they exit.
"""
from __future__ import annotations

import inspect
import time
from typing import Callable, Iterable

from rclpy.exceptions import InvalidHandle
from rclpy.executors import Executor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

from nurbs_cnc.ros.signals import StopOnSignal

EXECUTORS = ("auto", "waitset", "events", "single")
DEFAULT_EXECUTOR = "auto"


class WaitSetExecutor(Executor):
    """A single-threaded executor on one static rcl wait set, for nodes whose entities are
    created up front (all nurbs_cnc nodes).

    Subscriptions and timers are the fast set: the wait set is built from their handles (and
    the wake / Ctrl-C guard conditions) without any per-entity Python, and a ready
    subscription is drained - every message it holds goes to its callback before the next
    wait, so a burst (100 tool references, 5 axis efforts) costs one wake-up. Services,
    clients and QoS event handlers (parameter services, cycle start, emergency stop) are the
    slow set: polled every ``slow_period`` s while messages flow, and waited on together with
    the fast set once the fast set has been quiet for ``idle_after`` s, so an idle node sleeps
    until something arrives. A slow entity thus answers within ``slow_period`` s.

    Entities created or destroyed later wake the executor (``Node._wake_executor``) and the
    sets are rebuilt. Callbacks run synchronously; a coroutine callback must not suspend
    (no node here awaits anything).
    """

    def __init__(self, *, context=None, slow_period: float = 0.005, idle_after: float = 0.05):
        super().__init__(context=context)
        self.slow_period_ns = int(slow_period * 1e9)
        self.idle_after_ns = int(idle_after * 1e9)
        self._dirty = True
        self._next_slow = 0
        self._last_fast = 0
        self.wake_ups = 0                     # waits that returned (a cost figure for benchmarks)

    # -- entity sets --------------------------------------------------------------------------
    def add_node(self, node) -> bool:
        added = super().add_node(node)
        self._dirty = True
        return added

    def remove_node(self, node) -> None:
        super().remove_node(node)
        self._dirty = True

    def wake(self) -> None:
        self._dirty = True
        super().wake()

    def _rebuild(self) -> None:
        nodes = self.get_nodes()
        subscriptions = [s for n in nodes for s in n.subscriptions]
        self._timers = [t for n in nodes for t in n.timers]
        self._services = [s for n in nodes for s in n.services]
        self._clients = [c for n in nodes for c in n.clients]
        self._waitables = [w for n in nodes for w in n.waitables]
        self._guards = [g for n in nodes for g in n.guards]
        own = [g.handle for g in (self._guard, self._sigint_gc) if g is not None]
        self._sub_handles = [s.handle for s in subscriptions]
        self._subscriptions = [(s.handle.pointer, s.handle, s.msg_type, s.raw, s.callback,
                                s._callback_type is not s.CallbackType.MessageOnly) for s in subscriptions]
        self._timer_handles = [t.handle for t in self._timers]
        self._timer_entries = [(t.handle.pointer, t.handle, t.callback) for t in self._timers]
        self._slow_guards = own + [g.handle for g in self._guards]
        sizes = {"subscriptions": len(subscriptions), "guards": len(self._slow_guards), "timers": len(self._timers),
                 "clients": len(self._clients), "services": len(self._services), "events": 0}
        for w in self._waitables:
            count = w.get_num_entities()
            for key, attr in (("subscriptions", "num_subscriptions"), ("guards", "num_guard_conditions"),
                              ("timers", "num_timers"), ("clients", "num_clients"),
                              ("services", "num_services"), ("events", "num_events")):
                sizes[key] += getattr(count, attr)
        handle = self._context.handle
        # no guard condition in the fast set: waiting on one costs more than the whole step of a
        # servo here; entity changes are seen through ``wake`` (same thread) and Ctrl-C through
        # the fast wait's timeout (at most ``slow_period``)
        self._fast = _rclpy.WaitSet(len(subscriptions), 0, len(self._timers), 0, 0, 0, handle)
        self._full = _rclpy.WaitSet(sizes["subscriptions"], sizes["guards"], sizes["timers"], sizes["clients"],
                                    sizes["services"], sizes["events"], handle)
        self._dirty = False

    # -- waiting ------------------------------------------------------------------------------
    def _fill_fast(self, wait_set) -> None:
        wait_set.clear_entities()
        add = wait_set.add_subscription
        for h in self._sub_handles:
            add(h)
        for h in self._timer_handles:
            wait_set.add_timer(h)

    def _fill_slow(self, wait_set) -> None:
        for s in self._services:
            wait_set.add_service(s.handle)
        for c in self._clients:
            wait_set.add_client(c.handle)
        for g in self._slow_guards:
            wait_set.add_guard_condition(g)
        for w in self._waitables:
            w.add_to_wait_set(wait_set)

    def spin_once(self, timeout_sec: float | None = None) -> None:
        """Wait up to ``timeout_sec`` (None: forever) and run everything that became ready."""
        if self._is_shutdown:
            return
        if self._dirty:
            self._rebuild()
        now = time.monotonic_ns()
        timeout_ns = -1 if timeout_sec is None or timeout_sec < 0 else int(timeout_sec * 1e9)
        busy = now - self._last_fast < self.idle_after_ns
        full = not busy or now >= self._next_slow
        if full:
            wait_set = self._full
            self._fill_fast(wait_set)
            self._fill_slow(wait_set)
            self._next_slow = now + self.slow_period_ns
            if busy:
                timeout_ns = 0                 # a poll while the fast set is busy
        else:
            wait_set = self._fast
            self._fill_fast(wait_set)
            left = self._next_slow - now
            timeout_ns = left if timeout_ns < 0 else min(timeout_ns, left)
        wait_set.wait(timeout_ns)
        self.wake_ups += 1
        if self._is_shutdown or not self._context.ok():
            return
        if self._dispatch_fast(wait_set):
            self._last_fast = time.monotonic_ns()
        if full:
            self._dispatch_slow(wait_set)
        if self._tasks:
            self._run_tasks()

    def _dispatch_fast(self, wait_set) -> bool:
        ready = wait_set.get_ready_entities("subscription")
        timers = wait_set.get_ready_entities("timer") if self._timer_entries else ()
        if not ready and not timers:
            return False
        for pointer, handle, callback in self._timer_entries:
            if pointer in timers:
                try:
                    handle.call_timer()
                except InvalidHandle:
                    self._dirty = True
                    continue
                _call(callback)
        for pointer, handle, msg_type, raw, callback, with_info in self._subscriptions:
            if pointer not in ready:
                continue
            try:
                while (taken := handle.take_message(msg_type, raw)) is not None:
                    _call(callback, *(taken if with_info else taken[:1]))
            except InvalidHandle:                 # destroyed by a callback of this round
                self._dirty = True
        return True

    def _dispatch_slow(self, wait_set) -> None:
        services = wait_set.get_ready_entities("service")
        clients = wait_set.get_ready_entities("client")
        guards = wait_set.get_ready_entities("guard_condition")
        for srv in self._services:
            if srv.handle.pointer in services:
                try:
                    request, header = srv.handle.service_take_request(srv.srv_type.Request)
                except InvalidHandle:
                    self._dirty = True
                    continue
                if header is not None:
                    srv.send_response(_call(srv.callback, request, srv.srv_type.Response()), header)
        for client in self._clients:
            if client.handle.pointer in clients:
                header, response = client.handle.take_response(client.srv_type.Response)
                if header is None:
                    continue
                try:
                    future = client.get_pending_request(header.request_id.sequence_number)
                except KeyError:                  # cancelled
                    continue
                future._set_executor(self)
                future.set_result(response)
        for g in self._guards:
            if g.handle.pointer in guards and g.callback is not None:
                _call(g.callback)
        for w in self._waitables:
            if w.is_ready(wait_set):
                _call(w.execute, w.take_data())

    def _run_tasks(self) -> None:
        with self._tasks_lock:
            tasks, self._tasks = self._tasks, []
        pending = []
        for entry in tasks:
            task = entry[0]
            if not task.done():
                task()
            if not task.done():
                pending.append(entry)
        if pending:
            with self._tasks_lock:
                self._tasks[:0] = pending


def _call(callback, *args):
    """Run a callback; a coroutine is driven to its end, and must not suspend."""
    result = callback(*args)
    if inspect.iscoroutine(result):
        try:
            result.send(None)
        except StopIteration as stop:
            return stop.value
        result.close()
        raise RuntimeError(f"{callback!r}: a coroutine callback suspended; the wait-set executor "
                           "runs callbacks to their end (use executor:=single)")
    return result


def resolve(kind: str, n_nodes: int) -> str:
    """The executor ``auto`` stands for: events for one node per process, waitset for several."""
    if kind not in EXECUTORS:
        raise ValueError(f"executor must be one of {EXECUTORS}, got {kind!r}")
    if kind == "auto":
        return "events" if n_nodes == 1 else "waitset"
    return kind


def make_executor(kind: str = "waitset", context=None):
    if kind == "waitset":
        return WaitSetExecutor(context=context)
    if kind == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor(context=context)
    if kind == "single":
        from rclpy.executors import SingleThreadedExecutor

        return SingleThreadedExecutor(context=context)
    raise ValueError(f"executor must be one of {EXECUTORS}, got {kind!r}")


def flush_streams(nodes: Iterable, timeout: float = 4.0) -> list[str]:
    """Wait (up to ``timeout`` s in all) until every sample of the nodes' stream publishers is
    acknowledged, for the streams a transient-local subscriber (a recorder) reads; returns the
    topics that timed out.

    A sample a recorder lost on a loaded machine (a full shared-memory queue) is repaired from
    the writer's history when the writer next sends a heartbeat; a writer that exits before
    then leaves a hole in the bag. The wait lasts until that heartbeat (Fast DDS's default
    period is 3 s; a shorter one in the DDS profile shortens it). Streams nobody records are
    not waited for: the lockstep nodes subscribe volatile and are stopping too.
    """
    from rclpy.duration import Duration
    from rclpy.qos import DurabilityPolicy

    deadline = time.monotonic() + timeout
    late = []
    for node in nodes:
        for pub in node.publishers:
            profile = pub.qos_profile
            if profile.durability != DurabilityPolicy.TRANSIENT_LOCAL or profile.depth <= 1:
                continue                       # a latched document: nothing accumulates
            try:
                readers = node.get_subscriptions_info_by_topic(pub.topic_name)
                if not any(r.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for r in readers):
                    continue
                left = max(0.0, deadline - time.monotonic())
                if not pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))):
                    late.append(pub.topic_name)
            except Exception:  # noqa: BLE001 - a context already shut down: nothing left to hand over
                return late
    return late


def spin(nodes: Iterable, kind: str = DEFAULT_EXECUTOR, until: Callable[[], bool] | None = None,
         period: float = 0.1, flush_timeout: float = 4.0) -> None:
    """Spin ``nodes`` on one executor until ``until()`` is true, SIGINT/SIGTERM or rclpy shuts
    down; then :func:`flush_streams`, destroy the nodes and shut rclpy down."""
    import rclpy
    from rclpy.executors import ExternalShutdownException

    nodes = list(nodes)
    executor = make_executor(resolve(kind, len(nodes)))
    stop = StopOnSignal()              # after the executor: the EventsExecutor installs handlers of its own
    for node in nodes:
        executor.add_node(node)
    try:
        while not stop.requested and rclpy.ok() and not (until and until()):
            executor.spin_once(timeout_sec=period)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        stop.restore()
        if rclpy.ok():
            late = flush_streams(nodes, flush_timeout)
            if late:
                nodes[0].get_logger().warning(f"a recorder may lack the last samples of {', '.join(late)}")
        for node in nodes:
            executor.remove_node(node)
            node.destroy_node()
        executor.shutdown()
        if rclpy.ok():
            rclpy.shutdown()
