"""``nurbs-cnc bag play`` against a subscriber process: byte-identical messages in the recorded
order and timing, pause/resume through the service, topic selection, /clock, loop."""
from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from nurbs_cnc.bag.qos import QosProfile
from nurbs_cnc.bag.reader import BagReader
from nurbs_cnc.bag.writer import BagWriter, TopicInfo

pytestmark = [pytest.mark.ros, pytest.mark.timeout(180)]
T0 = 1_797_000_000_000_000_000
CLI = "nurbs_cnc.cli.main"
STREAM = QosProfile(history="unknown", depth=0)
LATCHED = QosProfile(history="unknown", depth=0, durability="transient_local")


def _dds(payload: bytes) -> bytes:
    """A payload as DDS delivers it (and so as the recorder stores it): zero-padded to a
    multiple of 4 bytes. rosbags serializes without that padding; DDS would add it on replay."""
    return payload + bytes(-len(payload) % 4)


def _bag(path, cdr, n=120, seed=3):
    """/p/a JointState and /p/b String interleaved at irregular 2-25 ms gaps, and a recorded
    simulation /clock (small times, unlike the log times)."""
    gaps = np.random.default_rng(seed).uniform(2e6, 25e6, n).astype(np.int64)
    times = T0 + np.cumsum(gaps)
    with BagWriter(path) as writer:
        writer.add_topic(TopicInfo("/p/a", "sensor_msgs/msg/JointState", [STREAM]))
        writer.add_topic(TopicInfo("/p/b", "std_msgs/msg/String", [LATCHED]))
        writer.add_topic(TopicInfo("/clock", "rosgraph_msgs/msg/Clock", [STREAM]))
        for k, t in enumerate(times.tolist()):
            if k % 3 == 2:
                writer.write("/p/b", _dds(cdr.string(f"document {k}")), t)
            else:
                writer.write("/p/a", _dds(cdr.joint_state(k)), t)
            if k % 10 == 0:
                clock = cdr.typestore.types["rosgraph_msgs/msg/Clock"](
                    clock=cdr.typestore.types["builtin_interfaces/msg/Time"](sec=0, nanosec=k * 1000))
                writer.write("/clock", _dds(bytes(cdr.typestore.serialize_cdr(clock, "rosgraph_msgs/msg/Clock"))), t)
    with BagReader(path) as reader:
        return [(m.topic, m.data.hex(), m.log_time_ns) for m in reader.messages()]


def _subscriber(processes, tmp_path, topics, count, *extra):
    out = tmp_path / "received.json"
    process = processes.helper("subscriber.py", out, "--topics", *topics, "--count", count,
                               "--timeout", 60, *extra, log=tmp_path / "subscriber.log")
    return out, process


TOPICS = ["/p/a=sensor_msgs/msg/JointState", "/p/b=std_msgs/msg/String"]


def test_replay_is_byte_identical_in_order_and_timing(tmp_path, cdr, processes, wait_json):
    recorded = [r for r in _bag(tmp_path / "bag", cdr) if r[0] != "/clock"]
    out, subscriber = _subscriber(processes, tmp_path, TOPICS, len(recorded))
    player = processes.start("bag", "play", tmp_path / "bag", "--topics", "/p/a", "/p/b",
                             "--wait-for-subscribers", 30, "--delay", 0.3, module=CLI,
                             log=tmp_path / "player.log")
    received = wait_json(out, 90, subscriber)["messages"]
    assert player.wait(30) == 0, (tmp_path / "player.log").read_text()
    _assert_same_messages(received, recorded)
    for stamp in (3, 2):  # at publication and at reception
        in_order = sorted(received, key=lambda r: r[stamp])
        _assert_schedule([r[stamp] for r in in_order], [r[2] for r in recorded])


def _assert_same_messages(received, recorded):
    """Byte-identical messages, each topic in the recorded order, and published in the recorded
    order across topics. (Arrival order across topics is DDS's: a reliable repair can let
    another writer's later sample overtake.)"""
    by_publication = sorted(received, key=lambda r: r[3])
    assert [(r[0], r[1]) for r in by_publication] == [(r[0], r[1]) for r in recorded]
    for topic in {r[0] for r in recorded}:
        assert [r[1] for r in received if r[0] == topic] == [r[1] for r in recorded if r[0] == topic]


def _assert_schedule(published, recorded, rate=1.0):
    """The player publishes on one absolute schedule: each message at its recorded offset from
    the first, divided by ``rate``. Checked on the publication (DDS source) stamps, robustly,
    because this machine's vCPUs stall (a bare busy loop sees 10-120 ms gaps while other jobs
    run) and a stall makes a few messages late, never early:
    - the Theil-Sen line through publication against recorded time has slope 1/rate within 2 %
      (a wrong rate, a burst, or a schedule that drifts, fails);
    - half the messages lie within 10 ms of that line (one that ignores the recorded gaps, or
      stalls and never catches up, fails: the bag's gaps are 2-25 ms).
    With six busy loops on this 2-core machine the worst of 20 checks was 0.9 % and 4.7 ms.
    The latency itself (median a few microseconds here) is measured by bench_bag.py.
    Returns the line's intercept [ns]: where the schedule started."""
    published = np.asarray(published, dtype=np.float64)
    scheduled = (np.asarray(recorded, dtype=np.float64) - recorded[0]) / rate
    slope = stats.theilslopes(published - published[0], scheduled)[0]
    residual = published - published[0] - slope * scheduled
    intercept = np.median(residual)
    residual -= intercept
    text = (f"publication against schedule: slope {slope:.5f}, |residual| [ms] median "
            f"{np.median(np.abs(residual)) / 1e6:.3f}, max {np.abs(residual).max() / 1e6:.3f}; "
            f"signed p10/p50/p90 {np.percentile(residual, [10, 50, 90]).round(-3) / 1e6}")
    print(text)
    assert abs(slope - 1.0) < 0.02, text
    assert np.median(np.abs(residual)) < 10e6, text
    return published[0] + intercept


def test_pause_and_resume_through_the_service(tmp_path, cdr, processes, wait_json):
    recorded = [r for r in _bag(tmp_path / "bag", cdr) if r[0] != "/clock"]
    out, subscriber = _subscriber(processes, tmp_path, TOPICS, len(recorded), "--pause-script",
                                  "--pause-after", 40)
    player = processes.start("bag", "play", tmp_path / "bag", "--topics", "/p/a", "/p/b",
                             "--start-paused", module=CLI, log=tmp_path / "player.log")
    report = wait_json(out, 90, subscriber)
    assert player.wait(30) == 0, (tmp_path / "player.log").read_text()
    assert report["received_while_started_paused"] == 0
    assert (report["resume_1_reply"], report["pause_reply"], report["resume_2_reply"]) == (
        "playing", "paused", "playing")
    received = report["messages"]
    _assert_same_messages(received, recorded)
    received = sorted(received, key=lambda r: r[3])
    published = np.array([r[3] for r in received])
    # the player's stamps: the pause reply came before report["paused"]; 50 ms for a message
    # that was already being published when the request arrived
    during_pause = (published > report["paused"] + 50_000_000) & (published < report["resumed_2"])
    assert not np.any(during_pause)
    k = int(np.argmax(np.diff(published)))
    assert recorded[k + 1][2] - recorded[k][2] < 30_000_000  # where the bag itself had no gap
    log_times = [r[2] for r in recorded]
    before = _assert_schedule(published[:k + 1], log_times[:k + 1])
    after = _assert_schedule(published[k + 1:], log_times[k + 1:])
    # the pause shifts the schedule by its length: the rest plays at the recorded timing
    shift = after - before - (log_times[k + 1] - log_times[0])
    pause = report["resumed_2"] - report["paused"]
    assert abs(shift - pause) < 200_000_000, (shift / 1e6, pause / 1e6)


def test_topic_selection_and_bag_time_on_clock(tmp_path, cdr, processes, wait_json, typestore):
    recorded = _bag(tmp_path / "bag", cdr)
    only_a = [r for r in recorded if r[0] == "/p/a"]
    out, subscriber = _subscriber(processes, tmp_path, TOPICS + ["/clock=rosgraph_msgs/msg/Clock"],
                                  len(only_a), "--count-topic", "/p/a")
    player = processes.start("bag", "play", tmp_path / "bag", "--topics", "/p/a", "/clock",
                             "--clock", 50, "--rate", 2, "--wait-for-subscribers", 30, "--delay", 0.3,
                             module=CLI, log=tmp_path / "player.log")
    received = wait_json(out, 90, subscriber)["messages"]
    assert player.wait(30) == 0, (tmp_path / "player.log").read_text()
    assert "--clock given" in (tmp_path / "player.log").read_text()
    assert [r[1] for r in received if r[0] == "/p/a"] == [r[1] for r in only_a]
    assert not [r for r in received if r[0] == "/p/b"]
    clocks = [typestore.deserialize_cdr(bytes.fromhex(r[1]), "rosgraph_msgs/msg/Clock").clock
              for r in received if r[0] == "/clock"]
    stamps = np.array([c.sec * 10**9 + c.nanosec for c in clocks])
    span = (recorded[-1][2] - recorded[0][2]) / 2  # played at rate 2
    assert len(stamps) >= 0.7 * 50 * span / 1e9
    assert np.all(np.diff(stamps) > 0)
    assert stamps.min() >= recorded[0][2] and stamps.max() <= recorded[-1][2]  # bag time, not sim time
    # /clock never runs ahead of the stream: a tick shows at most the log time of the next message
    by_publication = sorted(received, key=lambda r: r[3])
    a_times = iter([r[2] for r in only_a])
    ahead, pending = [], []
    for topic, data, _, _ in by_publication:
        if topic == "/clock":
            pending.append(typestore.deserialize_cdr(bytes.fromhex(data), "rosgraph_msgs/msg/Clock").clock)
        elif topic == "/p/a":
            log_time = next(a_times)
            ahead += [c for c in pending if c.sec * 10**9 + c.nanosec > log_time]
            pending = []
    assert not ahead
    _assert_schedule(sorted(r[3] for r in received if r[0] == "/p/a"), [r[2] for r in only_a], rate=2)


def test_loop_plays_the_bag_again(tmp_path, cdr, processes, wait_json):
    recorded = [r for r in _bag(tmp_path / "bag", cdr, n=15) if r[0] != "/clock"]
    out, subscriber = _subscriber(processes, tmp_path, TOPICS, 3 * len(recorded) + 6)
    player = processes.start("bag", "play", tmp_path / "bag", "--topics", "/p/a", "/p/b", "--loop",
                             "--rate", 4, "--wait-for-subscribers", 30, "--delay", 0.3, module=CLI,
                             log=tmp_path / "player.log")
    received = wait_json(out, 90, subscriber)["messages"]
    assert processes.stop(player, timeout=30) == 0  # SIGINT ends a loop cleanly
    assert "interrupted after" in (tmp_path / "player.log").read_text()
    first_three = sorted(received, key=lambda r: r[3])[:3 * len(recorded)]  # of 3 passes and a bit
    _assert_same_messages(first_three, 3 * recorded)


def test_a_recorded_tf_plays_the_rest_here_and_is_refused_when_asked_for(tmp_path, cdr, processes, wait_json):
    """A run's bag holds /tf (tf2_msgs, no wheel here): played whole, the rest goes out and a warning
    names /tf; asked for by name, the player says it cannot play it."""
    from nurbs_cnc.bag import cdr as bag_cdr
    from nurbs_cnc.bag import derived_messages

    recorded = [r for r in _bag(tmp_path / "bag", cdr, n=12) if r[0] == "/p/a"]
    with_tf = tmp_path / "with_tf"
    with BagReader(tmp_path / "bag") as reader, BagWriter(with_tf) as writer:
        writer.add_topic(TopicInfo("/p/a", "sensor_msgs/msg/JointState", [STREAM]))
        writer.add_topic(TopicInfo("/tf", derived_messages.TF_TYPE, [STREAM], type_description_hash="",
                                   definition=derived_messages.tf_definition()))
        for message in reader.messages(topics=["/p/a"]):
            writer.write("/p/a", message.data, message.log_time_ns)
            writer.write("/tf", bag_cdr.encode_tf_message([("a", "b", (1, 2, 3), (0, 0, 0, 1))], 0, 0),
                         message.log_time_ns)
    out, subscriber = _subscriber(processes, tmp_path, TOPICS[:1], len(recorded))
    player = processes.start("bag", "play", with_tf, "--wait-for-subscribers", 30, "--delay", 0.3, "--rate", 4,
                             module=CLI, log=tmp_path / "player.log")
    received = wait_json(out, 90, subscriber)["messages"]
    assert player.wait(30) == 0, (tmp_path / "player.log").read_text()
    assert "not playing /tf (tf2_msgs/msg/TFMessage): message type not installed" in (
        tmp_path / "player.log").read_text()
    assert [r[1] for r in received] == [r[1] for r in recorded]
    refused = processes.start("bag", "play", with_tf, "--topics", "/tf", module=CLI, log=tmp_path / "refused.log")
    assert refused.wait(60) == 2
    assert "cannot play /tf (tf2_msgs/msg/TFMessage): message type not installed" in (
        tmp_path / "refused.log").read_text()
