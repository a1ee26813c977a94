"""A bag whose writer was killed: bag info reads it up to the last complete chunk, recover
rewrites it as a valid bag (that the independent rosbags library reads) and says what it kept."""
from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.records import Message
from mcap.stream_reader import breakup_chunk

from nurbs_cnc.bag.info import bag_info, format_info
from nurbs_cnc.bag.reader import BagReader
from nurbs_cnc.bag.recovery import recover, scan
from nurbs_cnc.bag.writer import BagWriter, TopicInfo, WriterOptions
from nurbs_cnc.cli.main import main as cli
from nurbs_cnc.core.errors import InputError

T0 = 1_797_000_000_000_000_000

# Writes "message k" on /a (and every 10th also on /b) as fast as it can until killed.
_KILLED_WRITER = """
import sys
from rosbags.typesys import Stores, get_typestore
from nurbs_cnc.bag.writer import BagWriter, TopicInfo, WriterOptions
store = get_typestore(Stores.ROS2_JAZZY)
String = store.types["std_msgs/msg/String"]
writer = BagWriter(sys.argv[1], WriterOptions(compression=sys.argv[2], chunk_size=4096))
writer.add_topic(TopicInfo("/a", "std_msgs/msg/String"))
writer.add_topic(TopicInfo("/b", "std_msgs/msg/String"))
k = 0
while True:
    data = bytes(store.serialize_cdr(String(data=f"message {k}"), "std_msgs/msg/String"))
    writer.write("/a", data, 1_000_000_000 + k * 1000)
    if k % 10 == 0:
        writer.write("/b", data, 1_000_000_000 + k * 1000 + 1)
    k += 1
"""


def _killed_bag(tmp_path, compression="zstd"):
    bag = tmp_path / "killed"
    process = subprocess.Popen([sys.executable, "-c", _KILLED_WRITER, str(bag), compression])
    try:
        deadline = time.monotonic() + 30
        while not (bag / "killed_0.mcap").exists() or os.path.getsize(bag / "killed_0.mcap") < 60_000:
            assert process.poll() is None, "the writer died on its own"
            assert time.monotonic() < deadline, "the writer wrote nothing"
            time.sleep(0.02)
    finally:
        process.send_signal(signal.SIGKILL)
        process.wait()
    return bag


def _expected_text(store, k):
    return bytes(store.serialize_cdr(store.types["std_msgs/msg/String"](data=f"message {k}"),
                                     "std_msgs/msg/String"))


@pytest.mark.parametrize("compression", ["zstd", "none"])
def test_sigkilled_writer_is_read_to_the_last_chunk_and_recovered(tmp_path, typestore, capsys, compression):
    from rosbags.highlevel import AnyReader

    bag = _killed_bag(tmp_path, compression)
    assert not (bag / "metadata.yaml").exists()
    before = scan(bag / "killed_0.mcap")
    assert not before.complete and before.chunk_count > 3 and before.message_count > 100

    assert cli(["bag", "info", str(bag)]) == 1
    out = capsys.readouterr().out
    assert "INCOMPLETE" in out and "bag recover" in out
    assert f"Messages:            {before.message_count}\n" in out

    assert cli(["bag", "recover", str(bag)]) == 0
    out = capsys.readouterr().out
    assert f"recovered {before.message_count} messages spanning" in out
    assert f"from {before.chunk_count} complete chunks" in out
    assert (bag / "killed_0.mcap.damaged").exists()

    with AnyReader([bag], default_typestore=typestore) as reader:
        got = {"/a": [], "/b": []}
        for connection, _, raw in reader.messages():
            got[connection.topic].append(bytes(raw))
        assert reader.message_count == before.message_count
    n = len(got["/a"])
    assert got["/a"] == [_expected_text(typestore, k) for k in range(n)]  # a prefix, in order
    assert got["/b"] == [_expected_text(typestore, k) for k in range(0, n, 10)][:len(got["/b"])]
    info = bag_info(bag)
    assert info.complete and info.message_count == before.message_count
    assert info.compression == compression
    assert cli(["bag", "info", str(bag)]) == 0


def _chunk_ends_and_counts(path):
    """(end offset, messages, start offset) of every chunk, from the finished file's own index."""
    with open(path, "rb") as stream:
        reader = make_reader(stream)
        rows = []
        for index in reader.get_summary().chunk_indexes:
            stream.seek(index.chunk_start_offset + 9)
            from mcap.data_stream import ReadDataStream
            from mcap.records import Chunk
            chunk = Chunk.read(ReadDataStream(stream))
            count = sum(isinstance(r, Message) for r in breakup_chunk(chunk))
            rows.append((index.chunk_start_offset + index.chunk_length, count, index.chunk_start_offset))
    return rows


def test_any_truncation_keeps_exactly_the_complete_chunks(tmp_path, cdr):
    bag = tmp_path / "full"
    with BagWriter(bag, WriterOptions(compression="zstd", chunk_size=2048)) as writer:
        writer.add_topic(TopicInfo("/j", "sensor_msgs/msg/JointState"))
        for k in range(600):
            writer.write("/j", cdr.joint_state(k), T0 + k * 1_000_000)
    source = bag / "full_0.mcap"
    rows = _chunk_ends_and_counts(source)
    data = source.read_bytes()
    rng = np.random.default_rng(7)
    cuts = sorted(set(rng.integers(100, rows[-1][0], 12).tolist()) | {rows[2][0], rows[2][0] - 1, rows[2][0] + 1})
    for cut in cuts:
        damaged = tmp_path / f"cut{cut}"
        damaged.mkdir()
        (damaged / "cut_0.mcap").write_bytes(data[:cut])
        expected = sum(count for end, count, _ in rows if end <= cut)
        result = scan(damaged / "cut_0.mcap")
        assert not result.complete
        assert result.message_count == expected, cut
        with BagReader(damaged) as reader:
            assert not reader.complete
            assert len(list(reader.messages())) == expected
        report = recover(damaged, output=tmp_path / f"fixed{cut}")
        assert report.message_count == expected
        assert report.discarded_bytes == cut - result.valid_bytes
        assert (damaged / "cut_0.mcap").read_bytes() == data[:cut]  # --output leaves the source alone


def test_a_corrupt_chunk_stops_the_scan_there(tmp_path, cdr):
    bag = tmp_path / "rot"
    with BagWriter(bag, WriterOptions(chunk_size=2048)) as writer:
        writer.add_topic(TopicInfo("/j", "sensor_msgs/msg/JointState"))
        for k in range(300):
            writer.write("/j", cdr.joint_state(k), T0 + k)
    path = bag / "rot_0.mcap"
    rows = _chunk_ends_and_counts(path)
    data = bytearray(path.read_bytes())
    data[rows[4][2] + 200] ^= 0xFF  # inside the fifth chunk's records
    data = data[:rows[6][0]]  # and the summary is gone
    path.write_bytes(bytes(data))
    result = scan(path)
    assert result.message_count == sum(c for _, c, _ in rows[:4])
    assert "corrupt chunk record" in result.damage and "crc" in result.damage.lower()


def test_recover_rebuilds_missing_metadata_of_a_complete_file(tmp_path, cdr):
    bag = tmp_path / "nometa"
    with BagWriter(bag, WriterOptions(custom_data={"machine": "xy_table"})) as writer:
        writer.add_topic(TopicInfo("/a", "std_msgs/msg/String"))
        writer.write("/a", cdr.string("x"), T0)
    original = (bag / "metadata.yaml").read_text()
    (bag / "metadata.yaml").unlink()
    assert "no metadata.yaml" in format_info(bag_info(bag))
    report = recover(bag)
    assert report.was_complete and report.message_count == 1
    assert (bag / "metadata.yaml").read_text() == original


def test_recover_refuses_what_it_cannot_use(tmp_path):
    with pytest.raises(InputError, match="does not exist"):
        recover(tmp_path / "nothing")
    (tmp_path / "two").mkdir()
    (tmp_path / "two" / "a.mcap").write_bytes(b"x")
    (tmp_path / "two" / "b.mcap").write_bytes(b"x")
    with pytest.raises(InputError, match="2 .mcap files"):
        recover(tmp_path / "two")
    (tmp_path / "junk").mkdir()
    (tmp_path / "junk" / "junk_0.mcap").write_bytes(b"not an mcap file at all")
    with pytest.raises(InputError, match="nothing to recover.*bad magic"):
        recover(tmp_path / "junk")
    assert cli(["bag", "recover", str(tmp_path / "junk")]) == 2


def test_in_place_recovery_keeps_the_damaged_file(tmp_path):
    bag = _killed_bag(tmp_path)
    original = (bag / "killed_0.mcap").read_bytes()
    recover(bag)
    assert (bag / "killed_0.mcap.damaged").read_bytes() == original
    with pytest.raises(InputError, match="already exists"):
        shutil.copy(bag / "killed_0.mcap.damaged", bag / "again.mcap")
        (bag / "metadata.yaml").unlink()
        (bag / "killed_0.mcap").unlink()
        os.rename(bag / "again.mcap", bag / "killed_0.mcap")
        recover(bag)


def test_a_truncated_bag_keeps_its_unit_convention(tmp_path, cdr):
    """The custom_data (nurbs_cnc.units: SI) is in an MCAP record written when the file opens: a
    bag cut before its end (a killed recorder) still says its units, and so does its recovery."""
    from nurbs_cnc.bag import units

    bag = tmp_path / "si"
    with BagWriter(bag, WriterOptions(chunk_size=2048, custom_data=units.custom_data())) as writer:
        writer.add_topic(TopicInfo("/j", "sensor_msgs/msg/JointState"))
        for k in range(600):
            writer.write("/j", cdr.joint_state(k), T0 + k * 1_000_000)
    data = (bag / "si_0.mcap").read_bytes()
    cut = tmp_path / "cut"
    cut.mkdir()
    (cut / "cut_0.mcap").write_bytes(data[:len(data) // 2])       # no summary, no metadata.yaml
    with BagReader(cut) as reader:
        assert not reader.complete
        assert units.bag_units(reader.metadata.custom_data) == units.SI
    assert bag_info(cut).units == units.SI and bag_info(bag).units == units.SI
    recover(cut, output=tmp_path / "fixed")
    assert units.bag_units(BagReader(tmp_path / "fixed").metadata.custom_data) == units.SI
    # a bag written without the key (before the messages went SI) is mm
    old = tmp_path / "old"
    with BagWriter(old) as writer:
        writer.add_topic(TopicInfo("/j", "sensor_msgs/msg/JointState"))
        writer.write("/j", cdr.joint_state(0), T0)
    assert bag_info(old).units == units.MM
