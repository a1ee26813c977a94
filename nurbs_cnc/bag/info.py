"""``bag info``: what a bag holds, printed like ``ros2 bag info``.

A finished bag is described from metadata.yaml and the MCAP summary. A damaged one (recorder
killed: no summary, no metadata.yaml) is scanned up to its last complete chunk and the listing
says it is incomplete and what ``bag recover`` would keep.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from nurbs_cnc.bag import units
from nurbs_cnc.bag.metadata import FILE_NAME as METADATA_FILE
from nurbs_cnc.bag.reader import BagReader


@dataclass(frozen=True)
class TopicSummary:
    name: str
    type: str
    message_count: int
    serialization_format: str
    reliability: str
    durability: str


@dataclass(frozen=True)
class BagInfo:
    """A bag's description; times in nanoseconds, sizes in bytes."""

    path: Path
    files: tuple[tuple[str, int], ...]
    storage_identifier: str
    ros_distro: str
    start_ns: int
    duration_ns: int
    message_count: int
    topics: tuple[TopicSummary, ...]
    complete: bool
    has_metadata_file: bool
    chunk_count: int
    compression: str
    damage: str | None = None
    discarded_bytes: int = 0
    units: str = units.MM                  # the messages' convention (custom_data nurbs_cnc.units)

    @property
    def size_bytes(self) -> int:
        return sum(size for _, size in self.files)

    @property
    def end_ns(self) -> int:
        return self.start_ns + self.duration_ns


def bag_info(path: Path | str) -> BagInfo:
    """Describe the bag at ``path`` (a bag directory or its .mcap file)."""
    with BagReader(path) as reader:
        metadata = reader.metadata
        if reader.complete:
            chunks = reader.summary.chunk_indexes
            chunk_count = len(chunks)
            compressions = {c.compression or "none" for c in chunks}
            discarded, damage = 0, None
        else:
            result = reader.scan_result
            chunk_count = result.chunk_count
            compressions = result.chunk_compressions
            discarded, damage = result.discarded_bytes, result.damage
        topics = []
        for info in metadata.topics_with_message_count:
            meta = info.topic_metadata
            offers = meta.offered_qos_profiles
            topics.append(TopicSummary(
                meta.name, meta.type, info.message_count, meta.serialization_format,
                _joined(p.reliability for p in offers), _joined(p.durability for p in offers)))
        files = [(reader.mcap_path.name, reader.mcap_path.stat().st_size)]
        return BagInfo(
            path=reader.bag_dir, files=tuple(files), storage_identifier=metadata.storage_identifier,
            ros_distro=metadata.ros_distro, start_ns=metadata.starting_time_ns,
            duration_ns=metadata.duration_ns, message_count=metadata.message_count,
            topics=tuple(topics), complete=reader.complete,
            has_metadata_file=(reader.bag_dir / METADATA_FILE).is_file(),
            chunk_count=chunk_count, compression=",".join(sorted(compressions)) or "none",
            damage=damage, discarded_bytes=discarded,
            units=units.bag_units(metadata.custom_data, where=str(reader.bag_dir)))


def format_info(info: BagInfo) -> str:
    """The ``ros2 bag info`` layout, plus compression, chunks and (if damaged) the status."""
    label = 21
    lines = [""]

    def row(key: str, value: str) -> None:
        lines.append(f"{key + ':':<{label}}{value}")

    row("Files", info.files[0][0])
    for name, _ in info.files[1:]:
        lines.append(" " * label + name)
    row("Bag size", _size(info.size_bytes))
    row("Storage id", info.storage_identifier)
    row("ROS Distro", info.ros_distro or "unknown")
    row("Units", "SI (m, rad, s)" if info.units == units.SI else "mm, rad (recorded before the messages went SI)")
    row("Duration", f"{info.duration_ns / 1e9:.9f}s")
    row("Start", _stamp(info.start_ns))
    row("End", _stamp(info.end_ns))
    row("Messages", str(info.message_count))
    row("Chunks", f"{info.chunk_count} (compression: {info.compression})")
    if not info.topics:
        row("Topic information", "")
    for index, topic in enumerate(sorted(info.topics, key=lambda t: t.name)):
        text = (f"Topic: {topic.name} | Type: {topic.type} | Count: {topic.message_count} | "
                f"Serialization Format: {topic.serialization_format}")
        if index == 0:
            row("Topic information", text)
        else:
            lines.append(" " * label + text)
    if info.complete and info.has_metadata_file:
        row("Status", "complete")
    elif info.complete:
        row("Status", "complete file, no metadata.yaml (nurbs-cnc bag recover rebuilds it)")
    else:
        row("Status", "INCOMPLETE: the recorder did not finish this bag")
        lines.append(" " * label + f"read up to the last complete chunk; {info.damage}")
        lines.append(" " * label + f"{info.discarded_bytes} bytes after it are unreadable; "
                                   f"`nurbs-cnc bag recover {info.path}` rewrites a valid bag")
    return "\n".join(lines) + "\n"


def _joined(values) -> str:
    return ",".join(sorted(set(values))) or "unknown"


def _size(size: int) -> str:
    value = float(size)
    for unit in ("B", "KiB", "MiB", "GiB"):
        if value < 1024 or unit == "GiB":
            return f"{value:.1f} {unit}" if unit != "B" else f"{size} B"
        value /= 1024
    return f"{size} B"


def _stamp(ns: int) -> str:
    seconds, nanoseconds = divmod(int(ns), 1_000_000_000)
    text = time.strftime("%b %d %Y %H:%M:%S", time.localtime(seconds))
    return f"{text}.{nanoseconds // 1_000_000:03d} ({seconds}.{nanoseconds:09d})"
