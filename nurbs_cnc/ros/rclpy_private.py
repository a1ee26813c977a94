"""Every use of rclpy's private API in nurbs_cnc, in one guarded module.

Two loops need what rclpy does not expose: the wait-set executor of the composed graph
(:class:`WaitSetExecutor`, measured faster than rclpy's executors there, see
nurbs_cnc.ros.spin) and the bag recorder's receive loop (:class:`RawInbox`: one wait on every
subscription, then each drained without a callback per message). Both rely on rclpy's C
extension (``rclpy.impl.implementation_singleton``: WaitSet and the entities' ``handle``
methods) and on private attributes of Executor, Future and Subscription. They were written
against rclpy :data:`WRITTEN_FOR` (ROS 2 Jazzy); :data:`PRIVATE_API` lists what they use.

:func:`usable` is the guard: on another rclpy version, or when a listed name is missing,
it warns once and the callers fall back to public rclpy (:func:`nurbs_cnc.ros.spin.make_executor`
gives the EventsExecutor instead of the wait-set executor; :class:`RawInbox` spins a
SingleThreadedExecutor over callbacks). :func:`problems` checks every listed name with the
kind it must have (test/ros/test_rclpy_private.py runs it on live objects).
"""
from __future__ import annotations

import collections
import functools
import importlib.metadata
import inspect
import threading
import time
import warnings

from rclpy.exceptions import InvalidHandle
from rclpy.executors import Executor, SingleThreadedExecutor
from rclpy.guard_condition import GuardCondition
from rclpy.subscription import Subscription
from rclpy.task import Future

try:
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
except ImportError:            # moved in another rclpy: usable() reports it and nothing here runs
    _rclpy = None

WRITTEN_FOR = "7.1.5"
SUPPORTED_SERIES = "7.1."      # Jazzy's rclpy: private names are kept within a series, not across

# (owner, name, kind): what this module touches that rclpy does not document. Owners are
# "_rclpy" (rclpy's C extension, rclpy.impl.implementation_singleton.rclpy_implementation) or
# its dotted classes, and rclpy classes. Kinds: "class", "method" (a callable attribute of the
# class), "attribute", or the type of an instance attribute (checked on a live object).
PRIVATE_API = (
    ("_rclpy", "WaitSet", "class"),
    ("_rclpy.WaitSet", "clear_entities", "method"),
    ("_rclpy.WaitSet", "add_subscription", "method"),
    ("_rclpy.WaitSet", "add_timer", "method"),
    ("_rclpy.WaitSet", "add_service", "method"),
    ("_rclpy.WaitSet", "add_client", "method"),
    ("_rclpy.WaitSet", "add_guard_condition", "method"),
    ("_rclpy.WaitSet", "wait", "method"),
    ("_rclpy.WaitSet", "get_ready_entities", "method"),
    ("_rclpy.Subscription", "take_message", "method"),
    ("_rclpy.Subscription", "pointer", "attribute"),
    ("_rclpy.Timer", "call_timer", "method"),
    ("_rclpy.Service", "service_take_request", "method"),
    ("_rclpy.Client", "take_response", "method"),
    ("Future", "_set_executor", "method"),
    ("Executor", "_guard", GuardCondition),
    ("Executor", "_sigint_gc", object),
    ("Executor", "_tasks", list),
    ("Executor", "_tasks_lock", type(threading.Lock())),
    ("Executor", "_is_shutdown", bool),
    ("Subscription", "_callback_type", Subscription.CallbackType),
)
_OWNERS = {"Executor": Executor, "Future": Future, "Subscription": Subscription}


def rclpy_version() -> str:
    try:
        return importlib.metadata.version("rclpy")
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


def _resolve(owner: str):
    root, _, rest = owner.partition(".")
    value = _rclpy if root == "_rclpy" else _OWNERS[root]
    for part in rest.split(".") if rest else ():
        value = getattr(value, part, None)
    return value


def problems(instances: dict | None = None) -> list[str]:
    """What of :data:`PRIVATE_API` is missing or of another kind in the installed rclpy; [] if
    everything is there. ``instances`` maps an owner name ("Executor", "Subscription") to a live
    object of it, for the instance attributes (without one, those are not checked)."""
    found = []
    for owner, name, kind in PRIVATE_API:
        where = f"{owner}.{name}"
        if isinstance(kind, type):
            instance = (instances or {}).get(owner)
            if instance is None:
                continue
            if not hasattr(instance, name):
                found.append(f"{where}: missing")
            elif getattr(instance, name) is not None and not isinstance(getattr(instance, name), kind):
                found.append(f"{where}: {type(getattr(instance, name)).__name__}, expected {kind.__name__}")
            continue
        target = _resolve(owner)
        if target is None or not hasattr(target, name):
            found.append(f"{where}: missing")
        elif kind == "class" and not inspect.isclass(getattr(target, name)):
            found.append(f"{where}: not a class")
        elif kind == "method" and not callable(getattr(target, name)):
            found.append(f"{where}: not callable")
    return found


@functools.lru_cache(maxsize=None)
def usable() -> bool:
    """Whether the private API may be used here: the rclpy series it was written for, with every
    listed class and method present. Warns once (naming the fallback) when not."""
    version = rclpy_version()
    missing = problems()
    if version.startswith(SUPPORTED_SERIES) and not missing:
        return True
    why = f"rclpy {version} is not the {SUPPORTED_SERIES}x series nurbs_cnc's fast loops were written for " \
          f"({WRITTEN_FOR})" if not version.startswith(SUPPORTED_SERIES) else f"rclpy {version} lacks {missing}"
    warnings.warn(f"{why}: using rclpy's public executors instead (the composed graph and the bag "
                  "recorder run slower, with the same results)", RuntimeWarning, stacklevel=2)
    return False


class WaitSetExecutor(Executor):
    """A single-threaded executor on one static rcl wait set, for nodes whose entities are
    created up front (all nurbs_cnc nodes).

    Subscriptions and timers are the fast set: the wait set is built from their handles without
    any per-entity Python, and a ready subscription is drained - every message it holds goes to
    its callback before the next wait, so a burst (100 tool references, 5 axis efforts) costs one
    wake-up. Services, clients, guard conditions and waitables (parameter services, cycle start,
    emergency stop) are the slow set: polled every ``slow_period`` s while messages flow, and
    waited on together with the fast set once the fast set has been quiet for ``idle_after`` s,
    so an idle node sleeps until something arrives. A slow entity thus answers within
    ``slow_period`` s.

    Entities created or destroyed later wake the executor (rclpy's Node calls ``wake``) and the
    sets are rebuilt. Callbacks run synchronously; a coroutine callback must not suspend (no
    node here awaits anything).
    """

    def __init__(self, *, context=None, slow_period: float = 0.005, idle_after: float = 0.05):
        super().__init__(context=context)
        missing = problems({"Executor": self})
        if missing:
            raise RuntimeError(f"rclpy {rclpy_version()} changed under the wait-set executor: {missing}")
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
        handle = self.context.handle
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
        if self._is_shutdown or not self.context.ok():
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


class RawInbox:
    """Serialized messages of many subscriptions of one node, taken in bulk (the bag recorder's
    loop): :meth:`subscribe`, then :meth:`wait` (the subscriptions with messages) and each one's
    :meth:`taker` (a call giving (bytes, message info dict), or None once it is empty).

    With the private API: one rcl wait set over every subscription and ``take_message`` on the
    ready ones, no callback per message. Without (:func:`usable` false): a SingleThreadedExecutor
    spins the node and each message's callback queues it; same messages, same info.
    """

    def __init__(self, node):
        self.node = node
        self.fast = usable()
        self._subscriptions: list = []
        self._wait_set = None
        self._queues: dict[int, collections.deque] = {}
        self._executor = None
        if not self.fast:
            self._executor = SingleThreadedExecutor(context=node.context)
            self._executor.add_node(node)

    def subscribe(self, msg_type, topic: str, qos_profile):
        if self.fast:
            subscription = self.node.create_subscription(msg_type, topic, lambda _: None, qos_profile, raw=True)
        else:
            queue: collections.deque = collections.deque()
            subscription = self.node.create_subscription(msg_type, topic, lambda data, info: queue.append((data, info)),
                                                         qos_profile, raw=True)
            self._queues[id(subscription)] = queue
        self._subscriptions.append(subscription)
        self._wait_set = None
        return subscription

    def wait(self, timeout_s: float) -> list:
        """Wait up to ``timeout_s`` for messages; the subscriptions that hold some."""
        if not self.fast:
            return self._spin(timeout_s)
        if self._wait_set is None:
            self._wait_set = _rclpy.WaitSet(len(self._subscriptions), 0, 0, 0, 0, 0, self.node.context.handle)
        wait_set = self._wait_set
        wait_set.clear_entities()
        for subscription in self._subscriptions:
            wait_set.add_subscription(subscription.handle)
        wait_set.wait(int(timeout_s * 1e9))
        ready = set(wait_set.get_ready_entities("subscription"))
        return [s for s in self._subscriptions if s.handle.pointer in ready]

    def _spin(self, timeout_s: float) -> list:
        before = sum(len(q) for q in self._queues.values())
        self._executor.spin_once(timeout_sec=timeout_s)
        while sum(len(q) for q in self._queues.values()) > before:      # one callback per spin_once
            before = sum(len(q) for q in self._queues.values())
            self._executor.spin_once(timeout_sec=0)
        return [s for s in self._subscriptions if self._queues[id(s)]]

    def taker(self, subscription):
        """A call that takes the next (serialized message, message info) of ``subscription``, or
        None when it holds no more."""
        if self.fast:
            return functools.partial(subscription.handle.take_message, subscription.msg_type, True)
        queue = self._queues[id(subscription)]
        return lambda: queue.popleft() if queue else None

    @property
    def subscriptions(self) -> list:
        return list(self._subscriptions)

    def close(self) -> None:
        if self._executor is not None:
            self._executor.remove_node(self.node)
            self._executor.shutdown()
