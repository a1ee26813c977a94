"""Bags: rosbag2-compatible MCAP recording, reading, recovery and description (pure Python,
no rclpy). The recorder node and the player live in :mod:`nurbs_cnc.ros`."""
from __future__ import annotations

from nurbs_cnc.bag.info import BagInfo, bag_info, format_info
from nurbs_cnc.bag.metadata import BagMetadata, read_metadata
from nurbs_cnc.bag.qos import QosProfile
from nurbs_cnc.bag.reader import BagMessage, BagReader, BagTopic
from nurbs_cnc.bag.recovery import RecoveryReport, recover, scan
from nurbs_cnc.bag.schema import MessageDefinition, message_definition
from nurbs_cnc.bag.writer import BagWriter, TopicInfo, WriterOptions

__all__ = [
    "BagInfo", "BagMessage", "BagMetadata", "BagReader", "BagTopic", "BagWriter",
    "MessageDefinition", "QosProfile", "RecoveryReport", "TopicInfo", "WriterOptions",
    "bag_info", "format_info", "message_definition", "read_metadata", "recover", "scan",
]
