"""The bag writer: the independent rosbags library and the mcap library read what it writes."""
from __future__ import annotations

import hashlib
import os

import pytest
import yaml
from mcap.reader import make_reader

from nurbs_cnc.bag.metadata import read_metadata
from nurbs_cnc.bag.qos import QosProfile, profiles_from_yaml
from nurbs_cnc.bag.reader import BagReader
from nurbs_cnc.bag.schema import message_definition
from nurbs_cnc.bag.writer import BagWriter, TopicInfo, WriterOptions
from nurbs_cnc.core.errors import InputError

T0 = 1_797_000_000_000_000_000
LATCHED = QosProfile(history="unknown", depth=0, durability="transient_local")
STREAM = QosProfile(history="unknown", depth=0)


def _write_run(path, cdr, options=None, steps=400):
    """A small run: a latched document, then per 1 ms step a clock and two joint states."""
    written = []
    with BagWriter(path, options or WriterOptions()) as writer:
        writer.add_topic(TopicInfo("/cnc/toolpath", "std_msgs/msg/String", [LATCHED]))
        writer.add_topic(TopicInfo("/cnc/joint_states", "sensor_msgs/msg/JointState", [STREAM]))
        writer.add_topic(TopicInfo("/cnc/tool_state", "sensor_msgs/msg/JointState", [STREAM, STREAM]))
        document = cdr.string('{"version": 1, "degree": 5}')
        writer.write("/cnc/toolpath", document, T0, T0 - 10)
        written.append(("/cnc/toolpath", document, T0))
        for k in range(steps):
            t = T0 + 1_000_000 * (k + 1)
            for topic, offset in (("/cnc/joint_states", 10), ("/cnc/tool_state", 20)):
                data = cdr.joint_state(k)
                writer.write(topic, data, t + offset, t, sequence=k)
                written.append((topic, data, t + offset))
    return written


@pytest.mark.parametrize("compression", ["none", "zstd", "lz4"])
def test_rosbags_reads_every_message(tmp_path, cdr, typestore, compression):
    from rosbags.highlevel import AnyReader

    bag = tmp_path / "run"
    written = _write_run(bag, cdr, WriterOptions(compression=compression, chunk_size=16 * 1024))
    metadata = read_metadata(bag)
    assert metadata.message_count == len(written)
    with AnyReader([bag], default_typestore=typestore) as reader:
        assert reader.message_count == len(written)
        counts = {c.topic: c.msgcount for c in reader.connections}
        assert counts == {t.topic_metadata.name: t.message_count for t in metadata.topics_with_message_count}
        assert counts == {"/cnc/toolpath": 1, "/cnc/joint_states": 400, "/cnc/tool_state": 400}
        got = []
        for connection, timestamp, raw in reader.messages():
            message = reader.deserialize(raw, connection.msgtype)  # every message decodes
            got.append((connection.topic, bytes(raw), timestamp))
            if connection.msgtype == "sensor_msgs/msg/JointState":
                assert list(message.name) == ["x", "y", "z", "a", "c"]
        latched = next(c for c in reader.connections if c.topic == "/cnc/toolpath")
        assert latched.ext.offered_qos_profiles[0].durability.name == "TRANSIENT_LOCAL"
    assert got == written


def test_mcap_layout_is_rosbag2s(tmp_path, cdr):
    bag = tmp_path / "run"
    _write_run(bag, cdr, WriterOptions(compression="zstd", chunk_size=8 * 1024))
    assert sorted(p.name for p in bag.iterdir()) == ["metadata.yaml", "run_0.mcap"]
    with open(bag / "run_0.mcap", "rb") as stream:
        reader = make_reader(stream, validate_crcs=True)
        header = reader.get_header()
        assert header.profile == "ros2"
        summary = reader.get_summary()
        schemas = {s.name: s for s in summary.schemas.values()}
        assert sorted(schemas) == ["sensor_msgs/msg/JointState", "std_msgs/msg/String"]  # one per type
        for name, schema in schemas.items():
            assert schema.encoding == "ros2msg"
            assert schema.data == message_definition(name).data
        for channel in summary.channels.values():
            assert channel.message_encoding == "cdr"
            assert set(channel.metadata) == {"offered_qos_profiles", "topic_type_hash"}
            assert channel.metadata["topic_type_hash"].startswith("RIHS01_")
        tool_state = next(c for c in summary.channels.values() if c.topic == "/cnc/tool_state")
        assert profiles_from_yaml(tool_state.metadata["offered_qos_profiles"]) == [STREAM, STREAM]
        stats = summary.statistics
        assert stats.message_count == 801 and stats.channel_count == 3 and stats.schema_count == 2
        assert stats.chunk_count == len(summary.chunk_indexes) > 1
        assert all(c.compression == "zstd" for c in summary.chunk_indexes)
        records = {m.name: m.metadata for m in reader.iter_metadata()}
        assert list(records) == ["rosbag2"]
        recorded = yaml.safe_load(records["rosbag2"]["serialized_metadata"])
        on_disk = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        assert recorded == on_disk
        messages = list(reader.iter_messages(log_time_order=True))
        assert [m.sequence for _, c, m in messages if c.topic == "/cnc/joint_states"] == list(range(400))
        assert all(m.publish_time <= m.log_time for _, _, m in messages)


def test_chunks_close_after_chunk_interval(tmp_path, cdr):
    bag = tmp_path / "slow"
    with BagWriter(bag, WriterOptions(chunk_interval=0.5)) as writer:
        writer.add_topic(TopicInfo("/a", "std_msgs/msg/String"))
        for k in range(50):  # 10 Hz for 5 s: far below the chunk size
            writer.write("/a", cdr.string(str(k)), T0 + k * 100_000_000)
    with open(bag / "slow_0.mcap", "rb") as stream:
        chunks = make_reader(stream).get_summary().chunk_indexes
    assert len(chunks) >= 9
    assert max(c.message_end_time - c.message_start_time for c in chunks) < 500_000_000


def test_every_chunk_is_on_disk_before_close(tmp_path, cdr):
    bag = tmp_path / "live"
    writer = BagWriter(bag, WriterOptions(chunk_size=4096, chunk_interval=None))
    writer.add_topic(TopicInfo("/a", "sensor_msgs/msg/JointState"))
    sizes = []
    for k in range(300):
        writer.write("/a", cdr.joint_state(k), T0 + k)
        sizes.append(os.path.getsize(writer.mcap_path))
    assert len(set(sizes)) > 10  # the file grows chunk by chunk, not only at close
    writer.close()


def test_empty_and_unused_topics(tmp_path, typestore):
    from rosbags.highlevel import AnyReader

    with BagWriter(tmp_path / "empty") as writer:
        writer.add_topic(TopicInfo("/never", "diagnostic_msgs/msg/DiagnosticArray"))
    with AnyReader([tmp_path / "empty"], default_typestore=typestore) as reader:
        assert reader.message_count == 0
        assert [c.topic for c in reader.connections] == ["/never"]
    with BagReader(tmp_path / "empty") as reader:
        assert reader.complete and reader.topics["/never"].message_count == 0


def test_reader_returns_what_was_written(tmp_path, cdr):
    bag = tmp_path / "run"
    written = _write_run(bag, cdr, WriterOptions(compression="zstd", chunk_size=4096))
    with BagReader(bag) as reader:
        assert reader.complete and reader.damage is None
        got = [(m.topic, m.data, m.log_time_ns) for m in reader.messages()]
        assert got == written
        only = [m.topic for m in reader.messages(topics=["/cnc/toolpath"])]
        assert only == ["/cnc/toolpath"]
        window = list(reader.messages(start_ns=T0 + 1_000_000, end_ns=T0 + 3_000_000))
        assert len(window) == 4
        with pytest.raises(InputError, match="no topic.*'/nope'"):
            list(reader.messages(topics=["/nope"]))
        assert reader.topics["/cnc/tool_state"].offered_qos_profiles == (STREAM, STREAM)


def test_bad_input_is_refused_and_loses_nothing(tmp_path, cdr):
    bag = tmp_path / "run"
    writer = BagWriter(bag)
    writer.add_topic(TopicInfo("/a", "std_msgs/msg/String"))
    writer.write("/a", cdr.string("kept"), T0)
    with pytest.raises(InputError, match=r"topic '/b' is not registered.*\['/a'\]"):
        writer.write("/b", cdr.string("x"), T0)
    with pytest.raises(InputError, match="log time .* on /a must be an integer >= 0"):
        writer.write("/a", cdr.string("x"), -1)
    with pytest.raises(InputError, match="must be serialized bytes, got str"):
        writer.write("/a", "text", T0)
    with pytest.raises(InputError, match="fully qualified"):
        writer.add_topic(TopicInfo("relative", "std_msgs/msg/String"))
    with pytest.raises(InputError, match="already recorded with type std_msgs/msg/String"):
        writer.add_topic(TopicInfo("/a", "sensor_msgs/msg/JointState"))
    with pytest.raises(InputError, match="not of the form"):
        writer.add_topic(TopicInfo("/c", "JointState"))
    writer.write("/a", cdr.string("kept too"), T0 + 1)
    metadata = writer.close()
    assert metadata.message_count == 2
    with pytest.raises(InputError, match="is closed"):
        writer.add_topic(TopicInfo("/d", "std_msgs/msg/String"))
    with pytest.raises(InputError, match="already exists"):
        BagWriter(bag)
    with pytest.raises(InputError, match="compression must be one of"):
        WriterOptions(compression="gzip")
    with BagReader(bag) as reader:
        assert [m.data for m in reader.messages()] == [cdr.string("kept"), cdr.string("kept too")]


def test_a_failing_run_still_closes_the_bag(tmp_path, cdr):
    bag = tmp_path / "crash"
    with pytest.raises(RuntimeError):
        with BagWriter(bag) as writer:
            writer.add_topic(TopicInfo("/a", "std_msgs/msg/String"))
            writer.write("/a", cdr.string("before the fault"), T0)
            raise RuntimeError("node died")
    assert read_metadata(bag).message_count == 1
    digest = hashlib.sha256((bag / "crash_0.mcap").read_bytes()[-8:]).hexdigest()
    assert digest == hashlib.sha256(bytes([137, 77, 67, 65, 80, 48, 13, 10])).hexdigest()
