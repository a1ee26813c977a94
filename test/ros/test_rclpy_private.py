"""The one module of rclpy internals: every private name it uses exists with its kind in the
installed rclpy (this fails loudly when rclpy changes under it), and on another rclpy the
callers fall back to public executors, with a warning and the same messages."""
from __future__ import annotations

import contextlib
import time

import pytest

pytestmark = pytest.mark.ros


@pytest.fixture
def context():
    from rclpy.context import Context

    from nurbs_cnc.ros import environment

    ctx = Context()
    environment.init(args=[], context=ctx)
    yield ctx
    ctx.try_shutdown()


@pytest.fixture
def fallback(monkeypatch):
    """rclpy_private as it behaves on an rclpy it was not written for."""
    from nurbs_cnc.ros import rclpy_private

    monkeypatch.setattr(rclpy_private, "rclpy_version", lambda: "99.0.0")
    rclpy_private.usable.cache_clear()
    yield rclpy_private
    rclpy_private.usable.cache_clear()


def test_every_private_name_exists_with_its_kind(context):
    import rclpy
    from rclpy.executors import Executor
    from std_msgs.msg import Int32

    from nurbs_cnc.ros import rclpy_private

    node = rclpy.create_node("probe", context=context, enable_rosout=False, start_parameter_services=False)
    executor = Executor(context=context)
    try:
        subscription = node.create_subscription(Int32, "probe", lambda m: None, 1)
        live = {"Executor": executor, "Subscription": subscription}
        assert rclpy_private.problems(live) == [], (
            f"rclpy {rclpy_private.rclpy_version()} changed under nurbs_cnc.ros.rclpy_private "
            f"(written for {rclpy_private.WRITTEN_FOR})")
        assert rclpy_private.rclpy_version().startswith(rclpy_private.SUPPORTED_SERIES) and rclpy_private.usable()
        # the names the executor reads on live objects (kinds too)
        assert isinstance(subscription.handle.pointer, int) and executor._guard is not None
        names = {name for _, name, _ in rclpy_private.PRIVATE_API}
        assert {"WaitSet", "take_message", "_set_executor", "_guard", "_sigint_gc", "_tasks", "_tasks_lock",
                "_is_shutdown", "_callback_type"} <= names
    finally:
        executor.shutdown()
        node.destroy_node()


def test_a_missing_or_changed_name_is_reported(monkeypatch, context):
    from rclpy.executors import Executor
    from rclpy.task import Future

    from nurbs_cnc.ros import rclpy_private

    monkeypatch.delattr(Future, "_set_executor")
    executor = Executor(context=context)
    try:
        executor._is_shutdown = "no"                     # another kind than the executor relies on
        found = rclpy_private.problems({"Executor": executor})
    finally:
        executor._is_shutdown = False
        executor.shutdown()
    assert found == ["Future._set_executor: missing", "Executor._is_shutdown: str, expected bool"]


def test_another_rclpy_gets_the_public_events_executor_with_a_warning(fallback, context):
    from nurbs_cnc.ros.spin import make_executor

    with pytest.warns(RuntimeWarning, match="rclpy 99.0.0 is not the 7.1.x series.*public executors"):
        executor = make_executor("waitset", context=context)
    try:
        assert type(executor).__name__ == "EventsExecutor"          # rclpy.experimental's (not a Python type)
    finally:
        executor.shutdown()


@pytest.mark.parametrize("fast", [True, False])
def test_the_raw_inbox_takes_the_same_messages_with_or_without_the_private_api(fast, context, request):
    """The recorder's inbox: every message in order with its reception info, whether it waits
    on an rcl wait set or, on another rclpy, spins a SingleThreadedExecutor."""
    import rclpy
    from rclpy.serialization import serialize_message
    from std_msgs.msg import Int32

    from nurbs_cnc.ros import qos

    if fast:
        from nurbs_cnc.ros import rclpy_private
    else:
        rclpy_private = request.getfixturevalue("fallback")
    node = rclpy.create_node("inbox", context=context, enable_rosout=False, start_parameter_services=False)
    with pytest.warns(RuntimeWarning) if not fast else contextlib.nullcontext():
        inbox = rclpy_private.RawInbox(node)
    assert inbox.fast is fast
    try:
        subscription = inbox.subscribe(Int32, "inbox", qos.STREAM_LIVE)
        pub = node.create_publisher(Int32, "inbox", qos.STREAM)
        deadline = time.monotonic() + 10.0
        while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
            time.sleep(0.01)
        for i in range(40):
            pub.publish(Int32(data=i))
        got = []
        while len(got) < 40 and time.monotonic() < deadline:
            for ready in inbox.wait(0.1):
                take = inbox.taker(ready)
                while (taken := take()) is not None:
                    got.append(taken)
        assert [data for data, _ in got] == [serialize_message(Int32(data=i)) for i in range(40)]
        assert all(info["received_timestamp"] > 0 and info["source_timestamp"] > 0 for _, info in got)
    finally:
        inbox.close()
        node.destroy_node()

