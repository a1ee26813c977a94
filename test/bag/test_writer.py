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


def test_summary_crc_and_offsets_follow_the_mcap_spec(tmp_path, cdr):
    import struct
    import zlib

    from mcap.stream_reader import StreamReader

    bag = tmp_path / "run"
    _write_run(bag, cdr, WriterOptions(compression="zstd", chunk_size=8 * 1024), steps=100)
    data = (bag / "run_0.mcap").read_bytes()
    assert data[:8] == data[-8:] == bytes([137, 77, 67, 65, 80, 48, 13, 10])
    footer = data[-8 - 29:-8]
    opcode, length, summary_start, offsets_start, crc = struct.unpack("<BQQQI", footer)
    assert (opcode, length) == (0x02, 20)
    assert crc == zlib.crc32(data[summary_start:-8 - 4])  # summary up to the footer's crc field
    with open(bag / "run_0.mcap", "rb") as stream:  # every record, chunk CRCs checked
        kinds = [type(r).__name__ for r in StreamReader(stream, validate_crcs=True).records]
    assert kinds[0] == "Header" and kinds[-1] == "Footer"
    assert kinds.count("Message") == 201
    groups = {}
    offset = offsets_start
    while offset < len(data) - 8 - 29:
        op, size, group_opcode, start, group_length = struct.unpack_from("<BQBQQ", data, offset)
        assert op == 0x0E  # summary offset
        groups[group_opcode] = data[start]  # each group starts with a record of its opcode
        assert data[start] == group_opcode and start + group_length <= offsets_start
        offset += 9 + size
    assert set(groups) == {0x03, 0x04, 0x0B, 0x08, 0x0D}  # schema, channel, statistics, chunk index, metadata index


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
            reader.messages(topics=["/nope"])  # at the call, not at the first iteration
        assert reader.topics["/cnc/tool_state"].offered_qos_profiles == (STREAM, STREAM)


def test_log_time_order_across_overlapping_chunks(tmp_path, cdr):
    import numpy as np

    rng = np.random.default_rng(11)
    times = (T0 + np.cumsum(rng.integers(0, 1_000_000, 3000)) + rng.integers(-30_000_000, 30_000_000, 3000))
    bag = tmp_path / "jitter"
    payloads = [cdr.string(f"m{k}") for k in range(len(times))]
    with BagWriter(bag, WriterOptions(chunk_size=2048)) as writer:
        writer.add_topic(TopicInfo("/a", "std_msgs/msg/String"))
        writer.add_topic(TopicInfo("/b", "std_msgs/msg/String"))
        for k, t in enumerate(times.tolist()):
            writer.write("/a" if k % 3 else "/b", payloads[k], t)
    expected = sorted(range(len(times)), key=lambda k: (times[k], k))  # stable: ties in file order
    with BagReader(bag) as reader:
        assert [m.data for m in reader.messages()] == [payloads[k] for k in expected]
        window = [m.log_time_ns for m in reader.messages(topics=["/b"], start_ns=int(times[500]),
                                                         end_ns=int(times[2000]))]
    wanted = sorted(int(t) for k, t in enumerate(times) if k % 3 == 0 and times[500] <= t < times[2000])
    assert window == wanted


@pytest.mark.parametrize("compressed", [False, True])
def test_reader_reads_a_bag_the_rosbags_library_wrote(tmp_path, cdr, typestore, compressed):
    from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer

    writer = Writer(tmp_path / "theirs", version=9, storage_plugin=StoragePlugin.MCAP)
    if compressed:
        writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    written = []
    with writer:
        a = writer.add_connection("/a", "sensor_msgs/msg/JointState", typestore=typestore)
        b = writer.add_connection("/b", "std_msgs/msg/String", typestore=typestore)
        for k in range(5000):
            connection, data = (a, cdr.joint_state(k)) if k % 4 else (b, cdr.string(str(k)))
            writer.write(connection, T0 + k * 1000, data)
            written.append((connection.topic, data, T0 + k * 1000))
    with BagReader(tmp_path / "theirs") as reader:
        assert reader.complete
        assert [(m.topic, m.data, m.log_time_ns) for m in reader.messages()] == written
        assert reader.topics["/a"].type == "sensor_msgs/msg/JointState"
        assert reader.topics["/a"].message_count == 3750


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
