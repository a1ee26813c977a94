"""Read what a killed recorder left behind, and rewrite it as a valid bag.

A recorder killed with SIGKILL leaves an MCAP file with no summary, no footer and no
``metadata.yaml``: the data section up to the last chunk that reached the disk, maybe followed
by part of a record. :func:`scan` walks the records one by one, checking that each is complete
(and each chunk decompresses and matches its CRC) before using it, and stops at the first that
is not; messages of the complete chunks are handed out in file order. :func:`recover` writes
them into a fresh, finished bag.
"""
from __future__ import annotations

import io
import os
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import BinaryIO, Callable, Iterator

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, Footer, Header, Message, Metadata, Schema
from mcap.stream_reader import breakup_chunk

from nurbs_cnc.bag.metadata import FILE_NAME as METADATA_FILE
from nurbs_cnc.bag.metadata import (BagMetadata, FileInformation, TopicInformation, TopicMetadata,
                                    read_metadata, write_metadata)
from nurbs_cnc.bag.qos import profiles_from_yaml
from nurbs_cnc.bag.writer import CUSTOM_DATA_RECORD, METADATA_RECORD, BagWriter, TopicInfo, WriterOptions
from nurbs_cnc.core.errors import InputError

MAGIC = bytes([137, 77, 67, 65, 80, 48, 13, 10])
_RECORD_HEAD = struct.Struct("<BQ")
_PARSERS = {Opcode.HEADER: Header, Opcode.SCHEMA: Schema, Opcode.CHANNEL: Channel,
            Opcode.METADATA: Metadata, Opcode.FOOTER: Footer}


@dataclass
class ScanResult:
    """What a sequential scan of an MCAP file found.

    ``valid_bytes`` is the offset just past the last complete record; ``damage`` says why the
    scan stopped early (None when it reached the footer: ``complete``).
    """

    path: Path
    file_size: int
    valid_bytes: int = 0
    complete: bool = False
    damage: str | None = None
    header: Header | None = None
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    chunk_count: int = 0
    chunk_compressions: set[str] = field(default_factory=set)
    message_count: int = 0
    channel_message_counts: dict[int, int] = field(default_factory=dict)
    start_ns: int | None = None
    end_ns: int | None = None

    @property
    def discarded_bytes(self) -> int:
        return self.file_size - self.valid_bytes

    @property
    def duration_ns(self) -> int:
        return 0 if self.start_ns is None else self.end_ns - self.start_ns

    def topic_counts(self) -> dict[str, int]:
        counts: dict[str, int] = {}
        for channel_id, channel in self.channels.items():
            counts[channel.topic] = counts.get(channel.topic, 0) + self.channel_message_counts.get(channel_id, 0)
        return counts


def scan(path: Path | str, on_message: Callable[[Channel, Message], None] | None = None) -> ScanResult:
    """Scan the MCAP file at ``path`` up to its end or its first incomplete/corrupt record.

    ``on_message(channel, message)`` is called for every message of every complete chunk (and
    every complete message outside chunks), in file order.
    """
    path = Path(path)
    with open(path, "rb") as stream:
        result = ScanResult(path=path, file_size=os.fstat(stream.fileno()).st_size)
        for channel, message in _records(stream, result):
            if on_message is not None:
                on_message(channel, message)
    return result


def iter_scanned_messages(path: Path | str, result: ScanResult | None = None) -> Iterator[tuple[Channel, Message]]:
    """The messages :func:`scan` finds, as a generator (fills ``result`` as it goes)."""
    path = Path(path)
    with open(path, "rb") as stream:
        if result is None:
            result = ScanResult(path=path, file_size=os.fstat(stream.fileno()).st_size)
        yield from _records(stream, result)


def _records(stream: BinaryIO, result: ScanResult) -> Iterator[tuple[Channel, Message]]:
    if stream.read(len(MAGIC)) != MAGIC:
        result.damage = "not an MCAP file (bad magic at offset 0)"
        return
    offset = len(MAGIC)
    result.valid_bytes = offset
    while True:
        head = stream.read(_RECORD_HEAD.size)
        if len(head) == 0:
            result.damage = f"the file ends at byte {offset} with no footer (the writer did not finish)"
            return
        if len(head) < _RECORD_HEAD.size:
            result.damage = f"truncated record header at byte {offset}"
            return
        opcode, length = _RECORD_HEAD.unpack(head)
        if length > result.file_size - offset - _RECORD_HEAD.size:
            name = _opcode_name(opcode)
            result.damage = (f"truncated {name} record at byte {offset}: it needs {length} bytes, "
                             f"{result.file_size - offset - _RECORD_HEAD.size} are left")
            return
        body = stream.read(length)
        record_offset = offset
        offset += _RECORD_HEAD.size + length
        try:
            if opcode == Opcode.CHUNK:
                chunk = Chunk.read(ReadDataStream(io.BytesIO(body)))
                records = breakup_chunk(chunk, validate_crc=True)
            elif opcode in _PARSERS:
                records = [_PARSERS[opcode].read(ReadDataStream(io.BytesIO(body)))]
            elif opcode == Opcode.MESSAGE:
                records = [Message.read(ReadDataStream(io.BytesIO(body)), length)]
            else:
                records = []  # indexes, statistics, summary offsets: rebuilt on rewrite
        except Exception as error:  # noqa: BLE001 - any parse failure is damage at this offset
            result.damage = f"corrupt {_opcode_name(opcode)} record at byte {record_offset}: {error}"
            return
        if opcode == Opcode.CHUNK:
            result.chunk_count += 1
            result.chunk_compressions.add(chunk.compression or "none")
        for record in records:
            if isinstance(record, Message):
                channel = result.channels.get(record.channel_id)
                if channel is None:
                    result.damage = (f"message at byte {record_offset} refers to channel "
                                     f"{record.channel_id}, which was never defined")
                    return
                result.message_count += 1
                result.channel_message_counts[record.channel_id] = \
                    result.channel_message_counts.get(record.channel_id, 0) + 1
                if result.start_ns is None or record.log_time < result.start_ns:
                    result.start_ns = record.log_time
                if result.end_ns is None or record.log_time > result.end_ns:
                    result.end_ns = record.log_time
                yield channel, record
            elif isinstance(record, Schema):
                result.schemas.setdefault(record.id, record)
            elif isinstance(record, Channel):
                result.channels.setdefault(record.id, record)
            elif isinstance(record, Metadata):
                result.metadata[record.name] = dict(record.metadata)
            elif isinstance(record, Header):
                result.header = record
            elif isinstance(record, Footer):
                result.valid_bytes = offset
                result.complete = stream.read(len(MAGIC)) == MAGIC
                if not result.complete:
                    result.damage = f"footer at byte {record_offset} is not followed by the MCAP magic"
                else:
                    result.valid_bytes = offset + len(MAGIC)
                return
        result.valid_bytes = offset


def _opcode_name(opcode: int) -> str:
    try:
        return Opcode(opcode).name.lower()
    except ValueError:
        return f"unknown (opcode 0x{opcode:02x})"


@dataclass
class RecoveryReport:
    """What :func:`recover` did. Times in nanoseconds."""

    output: Path
    source: Path
    kept_original: Path | None
    was_complete: bool
    message_count: int
    chunk_count: int
    topic_counts: dict[str, int]
    start_ns: int | None
    end_ns: int | None
    discarded_bytes: int
    damage: str | None

    @property
    def duration_ns(self) -> int:
        return 0 if self.start_ns is None else self.end_ns - self.start_ns

    def summary(self) -> str:
        if self.was_complete:
            return f"{self.source} is complete ({self.message_count} messages); wrote {self.output / METADATA_FILE}"
        lines = [
            f"recovered {self.message_count} messages spanning {self.duration_ns / 1e9:.3f} s "
            f"from {self.chunk_count} complete chunks of {self.source}",
            f"discarded {self.discarded_bytes} bytes after the last complete record ({self.damage})",
            f"wrote {self.output}",
        ]
        if self.kept_original is not None:
            lines.append(f"kept the damaged original as {self.kept_original}")
        lines += [f"  {topic}: {count}" for topic, count in sorted(self.topic_counts.items())]
        return "\n".join(lines)


def find_mcap(path: Path | str) -> tuple[Path, Path]:
    """(bag directory, .mcap file) for a bag directory or an .mcap file path."""
    path = Path(path)
    if not path.exists():
        raise InputError(f"{path} does not exist")
    if path.is_file():
        if path.name == METADATA_FILE:
            return find_mcap(path.parent)
        return path.parent, path
    metadata_path = path / METADATA_FILE
    if metadata_path.is_file():
        metadata = read_metadata(path)
        files = [path / f for f in metadata.relative_file_paths]
        if len(files) != 1:
            raise InputError(f"{path}: bags of {len(files)} storage files are not supported (need 1)")
        if metadata.storage_identifier != "mcap":
            raise InputError(f"{path}: storage {metadata.storage_identifier!r} is not mcap")
        if not files[0].is_file():
            raise InputError(f"{path}: metadata.yaml names {files[0].name}, which does not exist")
        return path, files[0]
    candidates = sorted(path.glob("*.mcap"))
    if len(candidates) != 1:
        raise InputError(f"{path} has no metadata.yaml and {len(candidates)} .mcap files "
                         "(need exactly one); pass the .mcap file itself")
    return path, candidates[0]


def recover(bag: Path | str, output: Path | str | None = None) -> RecoveryReport:
    """Rewrite the complete part of a damaged bag as a valid, finished bag.

    With ``output`` None the bag is repaired in place: the damaged file is kept next to it as
    ``NAME.mcap.damaged`` and a finished ``NAME.mcap`` and ``metadata.yaml`` take its place.
    Otherwise a new bag directory ``output`` is written and the source is left untouched.
    A complete file only gets its metadata.yaml rebuilt (in place) or copied (``output``).
    """
    bag_dir, source = find_mcap(bag)
    probe = scan(source)
    compression = "zstd" if "zstd" in probe.chunk_compressions else (
        "lz4" if "lz4" in probe.chunk_compressions else "none")
    if probe.complete and output is None:
        write_metadata(bag_dir, metadata_from_scan(probe))
        return RecoveryReport(bag_dir, source, None, True, probe.message_count, probe.chunk_count,
                              probe.topic_counts(), probe.start_ns, probe.end_ns, 0, None)
    if probe.header is None:
        raise InputError(f"{source} has no readable MCAP header; nothing to recover "
                         f"({probe.damage})")

    in_place = output is None
    target = Path(output) if output is not None else bag_dir.parent / f".{bag_dir.name}.recovering"
    storage_name = source.name[:-len("_0.mcap")] if source.name.endswith("_0.mcap") else source.stem
    options = WriterOptions(compression=compression, storage_name=storage_name if in_place else None,
                            custom_data=metadata_from_scan(probe).custom_data)
    result = ScanResult(path=source, file_size=probe.file_size)
    registered: set[int] = set()
    with BagWriter(target, options) as writer:
        for channel, message in iter_scanned_messages(source, result):
            if channel.id not in registered:
                _register(writer, result, channel)
                registered.add(channel.id)
            writer.write(channel.topic, message.data, message.log_time, message.publish_time,
                         message.sequence)
        for channel_id, channel in result.channels.items():  # topics with no complete message
            if channel_id not in registered and not writer.has_topic(channel.topic):
                _register(writer, result, channel)
    kept = None
    final = target
    if in_place:
        kept = source.with_name(source.name + ".damaged")
        if kept.exists():
            raise InputError(f"{kept} already exists; move it away before recovering again")
        os.replace(source, kept)
        os.replace(target / writer.file_name, bag_dir / writer.file_name)
        os.replace(target / METADATA_FILE, bag_dir / METADATA_FILE)
        target.rmdir()
        final = bag_dir
    return RecoveryReport(final, source, kept, probe.complete, result.message_count,
                          result.chunk_count, result.topic_counts(), result.start_ns, result.end_ns,
                          result.discarded_bytes, result.damage)


def metadata_from_scan(result: ScanResult) -> BagMetadata:
    """The bag metadata of what a scan found (topics with counts, times, the one file)."""
    topics = []
    for channel_id, channel in result.channels.items():
        schema = result.schemas.get(channel.schema_id)
        topics.append(TopicInformation(
            TopicMetadata(
                name=channel.topic,
                type=schema.name if schema is not None else "",
                serialization_format=channel.message_encoding,
                offered_qos_profiles=profiles_from_yaml(channel.metadata.get("offered_qos_profiles", "")),
                type_description_hash=channel.metadata.get("topic_type_hash", ""),
            ),
            result.channel_message_counts.get(channel_id, 0)))
    start = result.start_ns or 0
    metadata = BagMetadata(
        topics_with_message_count=topics,
        files=[FileInformation(result.path.name, start, result.duration_ns, result.message_count)],
        starting_time_ns=start, duration_ns=result.duration_ns, message_count=result.message_count)
    metadata.custom_data = dict(result.metadata.get(CUSTOM_DATA_RECORD, {}))
    written = result.metadata.get(METADATA_RECORD, {}).get("serialized_metadata")
    if written:  # the writer's own record: keep what only it knows
        try:
            own = BagMetadata.from_yaml(written, where=f"{result.path} rosbag2 record")
            metadata.custom_data, metadata.ros_distro = own.custom_data, own.ros_distro
        except InputError:
            pass
    return metadata


def _register(writer: BagWriter, result: ScanResult, channel: Channel) -> None:
    schema = result.schemas.get(channel.schema_id)
    if schema is None:
        raise InputError(f"channel {channel.topic!r} refers to schema {channel.schema_id}, "
                         "which was never defined")
    writer.add_topic(TopicInfo(
        name=channel.topic, type=schema.name,
        offered_qos_profiles=profiles_from_yaml(channel.metadata.get("offered_qos_profiles", "")),
        type_description_hash=channel.metadata.get("topic_type_hash", ""),
        definition=schema.data.decode("utf-8")))
