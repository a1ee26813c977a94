"""Between bag records and rclpy: QoS profiles, message classes and the fixed CDR layouts.

:class:`nurbs_cnc.bag.qos.QosProfile` is the bag's (rosbag2's) form of a QoS profile; a
discovered endpoint's ``rclpy.qos.QoSProfile`` becomes one when recorded, and one becomes an
rclpy profile again when its topic is played or subscribed to. The nodes publish and read their
per-sample messages through the rclpy-free layouts of :mod:`nurbs_cnc.bag.cdr`;
:func:`check_layout` holds each layout against rclpy's own serializer once.
"""
from __future__ import annotations

import importlib

from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message

from nurbs_cnc.bag.cdr import FixedLayout
from nurbs_cnc.bag.qos import DURABILITY, HISTORY, INFINITE_NS, LIVELINESS, RELIABILITY, QosProfile
from nurbs_cnc.bag.schema import split_type_name
from nurbs_cnc.core.errors import InputError

_CHECKED: set[tuple[str, bytes]] = set()


def qos_from_rclpy(profile) -> QosProfile:
    """An rclpy QoSProfile (e.g. a discovered endpoint's) as a bag QoS profile."""
    def policy(value, table):
        return table.get(int(value), "unknown")

    return QosProfile(
        history=policy(profile.history, HISTORY),
        depth=int(profile.depth),
        reliability=policy(profile.reliability, RELIABILITY),
        durability=policy(profile.durability, DURABILITY),
        deadline_ns=min(int(profile.deadline.nanoseconds), INFINITE_NS),
        lifespan_ns=min(int(profile.lifespan.nanoseconds), INFINITE_NS),
        liveliness=policy(profile.liveliness, LIVELINESS),
        liveliness_lease_duration_ns=min(int(profile.liveliness_lease_duration.nanoseconds), INFINITE_NS),
        avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions),
    )


def qos_to_rclpy(profile: QosProfile):
    """A bag QoS profile as an rclpy QoSProfile (infinite/unset durations left at default)."""
    def enum(cls, table, value, fallback):
        codes = {name: code for code, name in table.items()}
        return cls(codes[value]) if value not in ("unknown",) else fallback

    kwargs = dict(
        history=HistoryPolicy.KEEP_ALL if profile.history == "keep_all" else HistoryPolicy.KEEP_LAST,
        depth=max(int(profile.depth), 1),
        reliability=enum(ReliabilityPolicy, RELIABILITY, profile.reliability, ReliabilityPolicy.RELIABLE),
        durability=enum(DurabilityPolicy, DURABILITY, profile.durability, DurabilityPolicy.VOLATILE),
        liveliness=enum(LivelinessPolicy, LIVELINESS, profile.liveliness, LivelinessPolicy.AUTOMATIC),
        avoid_ros_namespace_conventions=profile.avoid_ros_namespace_conventions,
    )
    for name in ("deadline", "lifespan", "liveliness_lease_duration"):
        ns = getattr(profile, f"{name}_ns")
        if 0 < ns < INFINITE_NS:
            kwargs[name] = Duration(nanoseconds=ns)
    return QoSProfile(**kwargs)


def message_class(type_name: str):
    """The Python message class of 'pkg/msg/Type' (InputError if its package is not installed)."""
    package, name = split_type_name(type_name)
    try:
        return getattr(importlib.import_module(f"{package}.msg"), name)
    except (ImportError, AttributeError):
        raise InputError(f"message type {type_name} is not installed (no Python module "
                         f"{package}.msg with {name})") from None


def _field(msg, path: tuple):
    for part in path:
        msg = msg[part] if isinstance(part, int) else getattr(msg, part)
    return msg


def check_layout(layout: FixedLayout) -> FixedLayout:
    """``layout`` once it agrees with rclpy: its probe message deserializes to the values it
    says, and rclpy serializes that message back to the same bytes (padding aside). Each layout
    (type and template) is checked once per process; RuntimeError if they disagree."""
    key = (layout.type_name, layout.template)
    if key in _CHECKED:
        return layout
    raw, fields = layout.probe()
    try:
        msg = deserialize_message(raw, message_class(layout.type_name))
    except RuntimeError as error:     # rclpy's own complaint (e.g. a length past the end)
        raise RuntimeError(f"the computed {layout.type_name} layout disagrees with rclpy's serializer, "
                           f"which cannot read it: {error}") from None
    wrong = []
    for path, want in fields.items():
        got = _field(msg, path)
        if (list(got) if isinstance(want, list) else got) != want:    # float64[] arrive as array('d')
            wrong.append(".".join(map(str, path)))
    theirs = serialize_message(msg)[:len(layout.template)]   # may hold spare capacity at the end
    if wrong or not layout.matches(theirs) or not layout.same_content(theirs, raw):
        where = f"fields {', '.join(wrong[:5])}" if wrong else "the bytes rclpy writes back"
        raise RuntimeError(f"the computed {layout.type_name} layout disagrees with rclpy's serializer: {where}")
    _CHECKED.add(key)
    return layout
