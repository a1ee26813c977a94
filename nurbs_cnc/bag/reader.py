"""Read a bag: its topics and its serialized messages, in receive-time order.

A finished file is read through its summary (chunk and message indexes, so messages come in
log-time order even where chunks overlap). A file without a summary - a recorder that was
killed - is read sequentially up to its last complete chunk, in file order, and the reader
says so (:attr:`BagReader.complete` is False, :attr:`BagReader.damage` says why).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Iterator

from mcap.reader import SeekingReader

from nurbs_cnc.bag.chunks import ordered_messages
from nurbs_cnc.bag.metadata import (FILE_NAME as METADATA_FILE, BagMetadata, FileInformation,
                                    TopicInformation, TopicMetadata, read_metadata)
from nurbs_cnc.bag.qos import QosProfile, profiles_from_yaml
from nurbs_cnc.bag.recovery import ScanResult, find_mcap, iter_scanned_messages, metadata_from_scan, scan
from nurbs_cnc.core.errors import InputError


@dataclass(frozen=True)
class BagTopic:
    """A recorded topic: ``type`` 'pkg/msg/Type', ``definition`` its schema text."""

    name: str
    type: str
    serialization_format: str
    offered_qos_profiles: tuple[QosProfile, ...]
    type_description_hash: str
    definition: str
    message_count: int


@dataclass(frozen=True)
class BagMessage:
    """One recorded message: serialized ``data``; times in nanoseconds."""

    topic: str
    data: bytes
    log_time_ns: int
    publish_time_ns: int
    sequence: int


class BagReader:
    """Opens a bag directory (or its .mcap file) for reading."""

    def __init__(self, path: Path | str):
        self.bag_dir, self.mcap_path = find_mcap(path)
        self._scan: ScanResult | None = None
        self._summary = None
        with open(self.mcap_path, "rb") as stream:
            try:
                self._summary = SeekingReader(stream).get_summary()
            except Exception:  # noqa: BLE001 - no footer / garbage at the end: read it sequentially
                self._summary = None
        if self._summary is None:
            self._scan = scan(self.mcap_path)
        self.complete = self._summary is not None
        #: For an incomplete file, what the sequential scan found (None for a finished file).
        self.scan_result: ScanResult | None = self._scan
        self.damage = None if self.complete else self._scan.damage
        self.metadata = self._read_metadata()
        self.topics = self._read_topics()

    @property
    def summary(self):
        """The MCAP summary (``mcap.summary.Summary``) of a finished file, else None."""
        return self._summary

    # -- topics and metadata --------------------------------------------------------------
    def _read_metadata(self) -> BagMetadata:
        if not self.complete:
            return metadata_from_scan(self._scan)
        if (self.bag_dir / METADATA_FILE).is_file():
            metadata = read_metadata(self.bag_dir)
            if self.mcap_path.name in metadata.relative_file_paths:
                return metadata
        return self._metadata_from_summary()

    def _metadata_from_summary(self) -> BagMetadata:
        summary = self._summary
        stats = summary.statistics
        counts = dict(stats.channel_message_counts) if stats is not None else {}
        topics = [TopicInformation(self._topic_metadata(channel), counts.get(channel_id, 0))
                  for channel_id, channel in summary.channels.items()]
        count = stats.message_count if stats is not None else 0
        start = stats.message_start_time if stats is not None and count else 0
        duration = (stats.message_end_time - start) if stats is not None and count else 0
        return BagMetadata(topics_with_message_count=topics,
                           files=[FileInformation(self.mcap_path.name, start, duration, count)],
                           starting_time_ns=start, duration_ns=duration, message_count=count)

    def _topic_metadata(self, channel) -> TopicMetadata:
        schemas = self._summary.schemas if self._summary is not None else self._scan.schemas
        schema = schemas.get(channel.schema_id)
        return TopicMetadata(
            name=channel.topic, type=schema.name if schema is not None else "",
            serialization_format=channel.message_encoding,
            offered_qos_profiles=profiles_from_yaml(channel.metadata.get("offered_qos_profiles", "")),
            type_description_hash=channel.metadata.get("topic_type_hash", ""))

    def _read_topics(self) -> dict[str, BagTopic]:
        if self.complete:
            channels, schemas = self._summary.channels, self._summary.schemas
        else:
            channels, schemas = self._scan.channels, self._scan.schemas
        counts = {t.topic_metadata.name: t.message_count for t in self.metadata.topics_with_message_count}
        topics = {}
        for channel in channels.values():
            meta = self._topic_metadata(channel)
            schema = schemas.get(channel.schema_id)
            topics[channel.topic] = BagTopic(
                name=meta.name, type=meta.type, serialization_format=meta.serialization_format,
                offered_qos_profiles=tuple(meta.offered_qos_profiles),
                type_description_hash=meta.type_description_hash,
                definition=schema.data.decode("utf-8") if schema is not None else "",
                message_count=counts.get(channel.topic, 0))
        return topics

    # -- messages -------------------------------------------------------------------------
    def messages(self, topics: Iterable[str] | None = None, start_ns: int | None = None,
                 end_ns: int | None = None) -> Iterator[BagMessage]:
        """Messages on ``topics`` (default all) with ``start_ns <= log time < end_ns``, in
        log-time order (file order for an incomplete file)."""
        wanted = None if topics is None else set(topics)
        if wanted is not None:
            unknown = wanted - set(self.topics)
            if unknown:
                raise InputError(f"{self.bag_dir}: no topic {sorted(unknown)} in the bag; "
                                 f"topics: {sorted(self.topics)}")
        return self._messages(wanted, start_ns, end_ns)

    def _messages(self, wanted, start_ns, end_ns) -> Iterator[BagMessage]:
        if self.complete:
            yield from self._indexed_messages(wanted, start_ns, end_ns)
            return
        for channel, message in iter_scanned_messages(self.mcap_path):
            if wanted is not None and channel.topic not in wanted:
                continue
            if (start_ns is not None and message.log_time < start_ns) or (
                    end_ns is not None and message.log_time >= end_ns):
                continue
            yield BagMessage(channel.topic, message.data, message.log_time, message.publish_time,
                             message.sequence)

    def _indexed_messages(self, wanted, start_ns, end_ns):
        summary = self._summary
        channels = summary.channels
        # A stream of its own: several iterations may be open at once.
        with open(self.mcap_path, "rb") as stream:
            if not summary.chunk_indexes:  # an unchunked file: the mcap library's linear reader
                for _, channel, message in SeekingReader(stream).iter_messages(
                        topics=None if wanted is None else sorted(wanted), log_time_order=True,
                        starting_at=start_ns, ending_before=end_ns):
                    yield BagMessage(channel.topic, message.data, message.log_time,
                                     message.publish_time, message.sequence)
                return
            ids = None if wanted is None else {i for i, c in channels.items() if c.topic in wanted}
            topic_of = {i: c.topic for i, c in channels.items()}
            for channel_id, sequence, log_time, publish_time, data in ordered_messages(
                    stream, summary.chunk_indexes, ids, start_ns, end_ns):
                yield BagMessage(topic_of[channel_id], data, log_time, publish_time, sequence)

    def close(self) -> None:
        """Nothing stays open between calls; kept for the context-manager protocol."""

    def __enter__(self) -> "BagReader":
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()
