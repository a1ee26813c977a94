"""``metadata.yaml`` of a rosbag2 bag directory (``rosbag2_bagfile_information``).

Written as rosbag2 Jazzy writes it (metadata version 9: QoS profiles as a YAML list with string
policies, ``type_description_hash``, ``files``, ``custom_data``, ``ros_distro``). Read from
version 4 on, which is what ``ros2 bag`` and the ``rosbags`` library accept. The same mapping,
without the root key, is the ``serialized_metadata`` of the MCAP metadata record named
``rosbag2`` that rosbag2 writes into the ``.mcap`` file.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

import yaml

from nurbs_cnc.bag.qos import QosProfile, profiles_from_list
from nurbs_cnc.core.errors import InputError
from nurbs_cnc.io.json_files import write_text_atomic

FILE_NAME = "metadata.yaml"
ROOT_KEY = "rosbag2_bagfile_information"
VERSION = 9
STORAGE_IDENTIFIER = "mcap"
ROS_DISTRO = "jazzy"


@dataclass
class TopicMetadata:
    """A topic as the bag knows it; ``type`` is 'pkg/msg/Type', ``serialization_format`` 'cdr'."""

    name: str
    type: str
    serialization_format: str = "cdr"
    offered_qos_profiles: list[QosProfile] = field(default_factory=list)
    type_description_hash: str = ""

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "type": self.type,
            "serialization_format": self.serialization_format,
            "offered_qos_profiles": [p.to_dict() for p in self.offered_qos_profiles],
            "type_description_hash": self.type_description_hash,
        }


@dataclass
class TopicInformation:
    topic_metadata: TopicMetadata
    message_count: int = 0


@dataclass
class FileInformation:
    """One storage file; times in nanoseconds (receive time, system clock)."""

    path: str
    starting_time_ns: int = 0
    duration_ns: int = 0
    message_count: int = 0


@dataclass
class BagMetadata:
    """The whole ``rosbag2_bagfile_information`` mapping; times in nanoseconds."""

    topics_with_message_count: list[TopicInformation] = field(default_factory=list)
    files: list[FileInformation] = field(default_factory=list)
    starting_time_ns: int = 0
    duration_ns: int = 0
    message_count: int = 0
    compression_format: str = ""
    compression_mode: str = ""
    custom_data: dict[str, str] = field(default_factory=dict)
    ros_distro: str = ROS_DISTRO
    storage_identifier: str = STORAGE_IDENTIFIER
    version: int = VERSION

    @property
    def relative_file_paths(self) -> list[str]:
        return [f.path for f in self.files]

    @property
    def end_time_ns(self) -> int:
        return self.starting_time_ns + self.duration_ns

    def topic(self, name: str) -> TopicInformation:
        for info in self.topics_with_message_count:
            if info.topic_metadata.name == name:
                return info
        raise InputError(f"the bag has no topic {name!r}; topics: {[t.topic_metadata.name for t in self.topics_with_message_count]}")

    def to_dict(self) -> dict:
        """The mapping under the root key, in rosbag2's key order."""
        return {
            "version": VERSION,
            "storage_identifier": self.storage_identifier,
            "duration": {"nanoseconds": int(self.duration_ns)},
            "starting_time": {"nanoseconds_since_epoch": int(self.starting_time_ns)},
            "message_count": int(self.message_count),
            "topics_with_message_count": [
                {"topic_metadata": t.topic_metadata.to_dict(), "message_count": int(t.message_count)}
                for t in self.topics_with_message_count
            ],
            "compression_format": self.compression_format,
            "compression_mode": self.compression_mode,
            "relative_file_paths": self.relative_file_paths,
            "files": [
                {"path": f.path,
                 "starting_time": {"nanoseconds_since_epoch": int(f.starting_time_ns)},
                 "duration": {"nanoseconds": int(f.duration_ns)},
                 "message_count": int(f.message_count)}
                for f in self.files
            ],
            "custom_data": dict(self.custom_data) or None,
            "ros_distro": self.ros_distro,
        }

    def to_yaml(self, root: bool = True) -> str:
        """``metadata.yaml`` text (``root=False``: the MCAP record's ``serialized_metadata``)."""
        document = {ROOT_KEY: self.to_dict()} if root else self.to_dict()
        return yaml.dump(document, Dumper=_IndentedDumper, sort_keys=False,
                         default_flow_style=False, allow_unicode=True)

    @classmethod
    def from_dict(cls, document: Mapping, where: str = "metadata") -> "BagMetadata":
        if not isinstance(document, Mapping):
            raise InputError(f"{where}: expected a mapping, got {type(document).__name__}")
        if ROOT_KEY in document:
            document = document[ROOT_KEY]
        try:
            version = int(document["version"])
            if not 4 <= version <= VERSION:
                raise InputError(f"{where}: rosbag2 metadata version {version} is not supported "
                                 f"(accepted: 4 to {VERSION})")
            topics = []
            for index, item in enumerate(document.get("topics_with_message_count") or []):
                meta = item["topic_metadata"]
                topics.append(TopicInformation(
                    TopicMetadata(
                        name=str(meta["name"]),
                        type=str(meta["type"]),
                        serialization_format=str(meta.get("serialization_format", "cdr")),
                        offered_qos_profiles=profiles_from_list(meta.get("offered_qos_profiles")),
                        type_description_hash=str(meta.get("type_description_hash") or ""),
                    ),
                    int(item.get("message_count", 0)),
                ))
            files = [
                FileInformation(
                    path=str(f["path"]),
                    starting_time_ns=int(f["starting_time"]["nanoseconds_since_epoch"]),
                    duration_ns=int(f["duration"]["nanoseconds"]),
                    message_count=int(f["message_count"]),
                )
                for f in (document.get("files") or [])
            ]
            if not files:  # versions before 5 list paths only
                files = [FileInformation(path=str(p)) for p in document.get("relative_file_paths") or []]
            return cls(
                topics_with_message_count=topics,
                files=files,
                starting_time_ns=int(document["starting_time"]["nanoseconds_since_epoch"]),
                duration_ns=int(document["duration"]["nanoseconds"]),
                message_count=int(document["message_count"]),
                compression_format=str(document.get("compression_format") or ""),
                compression_mode=str(document.get("compression_mode") or ""),
                custom_data={str(k): str(v) for k, v in (document.get("custom_data") or {}).items()},
                ros_distro=str(document.get("ros_distro") or ""),
                storage_identifier=str(document["storage_identifier"]),
                version=version,
            )
        except (KeyError, TypeError) as error:
            raise InputError(f"{where}: not rosbag2 metadata (missing or malformed {error})") from None

    @classmethod
    def from_yaml(cls, text: str, where: str = "metadata") -> "BagMetadata":
        try:
            document = yaml.safe_load(text)
        except yaml.YAMLError as error:
            raise InputError(f"{where}: not YAML: {error}") from None
        return cls.from_dict(document, where)


def read_metadata(bag_dir: Path | str) -> BagMetadata:
    path = Path(bag_dir) / FILE_NAME
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(f"{path} does not exist") from None
    return BagMetadata.from_yaml(text, where=str(path))


def write_metadata(bag_dir: Path | str, metadata: BagMetadata) -> Path:
    """Write ``metadata.yaml`` atomically (a reader never sees half a file)."""
    return write_text_atomic(Path(bag_dir) / FILE_NAME, metadata.to_yaml())


class _IndentedDumper(yaml.SafeDumper):
    """Indents list items under their key, as yaml-cpp (and so rosbag2) does."""

    def increase_indent(self, flow=False, indentless=False):
        return super().increase_indent(flow, False)
