"""``nurbs-cnc bag play`` against a subscriber process: byte-identical messages in the recorded
order and timing, pause/resume through the service, topic selection, /clock, loop."""
from __future__ import annotations

import numpy as np
import pytest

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
    for stamp in (2, 3):  # at reception and at publication
        in_order = sorted(received, key=lambda r: r[stamp])
        _assert_timing(np.abs(np.diff([r[stamp] for r in in_order]) - np.diff([r[2] for r in recorded])))


def _assert_same_messages(received, recorded):
    """Byte-identical messages, each topic in the recorded order, and published in the recorded
    order across topics. (Arrival order across topics is DDS's: a reliable repair can let
    another writer's later sample overtake.)"""
    by_publication = sorted(received, key=lambda r: r[3])
    assert [(r[0], r[1]) for r in by_publication] == [(r[0], r[1]) for r in recorded]
    for topic in {r[0] for r in recorded}:
        assert [r[1] for r in received if r[0] == topic] == [r[1] for r in recorded if r[0] == topic]


def _assert_timing(error):
    """Inter-message timing within 1 ms of the recording: asserted for the median gap. This
    machine's vCPUs stall now and then (a bare busy loop here sees gaps of 10-80 ms several
    times a second while other jobs run), and a stall of the player, or of the subscriber's
    DDS thread that stamps the reception, shows as one long gap and one short one; those tail
    figures are printed, not asserted. A wrong schedule (rate, drift, pause accounting) moves
    the median and fails."""
    error = np.asarray(error) / 1e6
    text = (f"timing error [ms]: median {np.median(error):.3f}, p80 {np.percentile(error, 80):.3f}, "
            f"p95 {np.percentile(error, 95):.3f}, max {error.max():.3f}, "
            f"within 1 ms: {np.mean(error < 1.0):.0%}")
    print(text)
    assert np.median(error) < 0.5, text
    assert np.mean(error < 1.0) > 0.5, text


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
    times = np.array([r[2] for r in received])
    during_pause = np.count_nonzero((times > report["paused"] + 50_000_000) & (times < report["resumed_2"]))
    assert during_pause == 0
    gaps = np.diff(times)
    k = int(np.argmax(gaps))
    assert gaps[k] > 900_000_000  # the 1 s pause
    assert recorded[k + 1][2] - recorded[k][2] < 30_000_000  # where the bag itself had no gap
    # after the pause the recorded timing resumes
    _assert_timing(np.abs(np.diff(times[k + 1:]) - np.diff([r[2] for r in recorded])[k + 1:]))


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
    played = np.diff([r[2] for r in received if r[0] == "/p/a"])
    _assert_timing(np.abs(played - np.diff([r[2] for r in only_a]) / 2))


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
