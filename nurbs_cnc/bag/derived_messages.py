"""The schema of the message type a recorder derives and no wheel provides: tf2_msgs/msg/TFMessage.

No tf2_msgs wheel exists on PyPI, so the recorder writes /tf itself: the CDR is
:class:`nurbs_cnc.bag.cdr.TfLayout` (one codec for every message nurbs_cnc writes at fixed
offsets), and the schema here is the one rosbag2 would write: the type's own definition,
``geometry_msgs/TransformStamped[] transforms``, then its dependencies in the ``ros2msg`` layout
of :mod:`nurbs_cnc.bag.schema`, from the installed geometry_msgs.
"""
from __future__ import annotations

from nurbs_cnc.bag.schema import DELIMITER, MessageDefinition, MessageDefinitionCache

TF_TYPE = "tf2_msgs/msg/TFMessage"
TF_TOPIC, TF_STATIC_TOPIC = "/tf", "/tf_static"
_ROOT_TEXT = "geometry_msgs/TransformStamped[] transforms\n"
_TRANSFORM_STAMPED = "geometry_msgs/msg/TransformStamped"


def tf_definition(cache: MessageDefinitionCache | None = None) -> MessageDefinition:
    """The TFMessage schema in rosbag2's layout (TransformStamped and what it uses appended)."""
    nested = (cache or MessageDefinitionCache()).definition(_TRANSFORM_STAMPED)
    text = _ROOT_TEXT + "\n" + DELIMITER + "MSG: geometry_msgs/TransformStamped\n" + nested.text
    return MessageDefinition(TF_TYPE, text, ("geometry_msgs/TransformStamped",) + nested.dependencies)
