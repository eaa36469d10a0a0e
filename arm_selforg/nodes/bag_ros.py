"""The ROS side of bags (rclpy imported lazily): message classes, CDR decoding with rclpy's own
deserializer, QoS between rclpy and rosbag2's version-9 profile dicts. :mod:`arm_selforg.bag`
itself reads and writes MCAP without ROS."""
from __future__ import annotations

import importlib
from functools import lru_cache

from ..bag.metadata import load_qos, qos_profile
from ..bag.msgdefs import UnknownMessageType, split_type


class DecodeError(ValueError):
    """Bytes that are not a message of the named type, or a type that is not installed."""


def profile_from_rclpy(q) -> dict:
    """rosbag2 profile dict of an rclpy QoSProfile (e.g. a publisher's offered QoS)."""
    return qos_profile(history=q.history.name.lower(), depth=q.depth,
                       reliability=q.reliability.name.lower(),
                       durability=q.durability.name.lower(),
                       deadline_ns=q.deadline.nanoseconds, lifespan_ns=q.lifespan.nanoseconds,
                       liveliness=q.liveliness.name.lower(),
                       lease_ns=q.liveliness_lease_duration.nanoseconds,
                       avoid_ros_namespace_conventions=q.avoid_ros_namespace_conventions)


def request_for_offers(offers: list, depth: int):
    """Subscription QoS that matches every offer (rosbag2's adapt_request_to_offers):
    reliable only if all offer reliable, transient local only if all offer it; keep last
    ``depth``, or keep all for ``depth`` 0 (a keep-all writer then waits for the recorder)."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    reliable = bool(offers) and all(o.reliability == ReliabilityPolicy.RELIABLE for o in offers)
    latched = bool(offers) and all(o.durability == DurabilityPolicy.TRANSIENT_LOCAL
                                   for o in offers)
    history = HistoryPolicy.KEEP_ALL if depth == 0 else HistoryPolicy.KEEP_LAST
    return QoSProfile(history=history, depth=max(depth, 1),
                      reliability=ReliabilityPolicy.RELIABLE if reliable
                      else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched
                      else DurabilityPolicy.VOLATILE)


def _enum(cls, name, default):
    try:
        value = cls[str(name).upper()] if isinstance(name, str) else cls(int(name))
    except (KeyError, ValueError):
        return default
    return default if value.name in ('UNKNOWN', 'SYSTEM_DEFAULT') else value


def _duration(d):
    from rclpy.duration import Duration
    if not isinstance(d, dict):
        return Duration()
    ns = int(d.get('sec', 0)) * 1_000_000_000 + int(d.get('nsec', 0))
    return Duration() if ns >= 2**63 - 1 or ns <= 0 else Duration(nanoseconds=ns)


def offer_from_bag(qos_text: str, min_depth: int = 10):
    """Publisher QoS for replay from a topic's recorded offers: the first offer's
    reliability, durability, deadline, lifespan and liveliness; keep_last history with the
    recorded depth (at least ``min_depth``; unknown history -> keep_last)."""
    from rclpy.qos import (DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile,
                           ReliabilityPolicy)
    try:
        offers = load_qos(qos_text)
    except ValueError:
        offers = []
    if not offers:
        return QoSProfile(depth=min_depth)
    o = offers[0]
    durability = _enum(DurabilityPolicy, o.get('durability'), DurabilityPolicy.VOLATILE)
    if any(_enum(DurabilityPolicy, x.get('durability'), DurabilityPolicy.VOLATILE)
           != durability for x in offers):
        durability = DurabilityPolicy.VOLATILE
    history = _enum(HistoryPolicy, o.get('history'), HistoryPolicy.KEEP_LAST)
    q = QoSProfile(history=history if history == HistoryPolicy.KEEP_ALL
                   else HistoryPolicy.KEEP_LAST,
                   depth=max(int(o.get('depth') or 0), min_depth),
                   reliability=_enum(ReliabilityPolicy, o.get('reliability'),
                                     ReliabilityPolicy.RELIABLE),
                   durability=durability)
    q.deadline = _duration(o.get('deadline'))
    q.lifespan = _duration(o.get('lifespan'))
    q.liveliness = _enum(LivelinessPolicy, o.get('liveliness'), LivelinessPolicy.AUTOMATIC)
    q.liveliness_lease_duration = _duration(o.get('liveliness_lease_duration'))
    return q


@lru_cache(maxsize=None)
def message_class(msg_type: str):
    """The Python class of 'pkg/msg/Type'; LookupError when not installed."""
    pkg, ns, typ = split_type(msg_type)
    try:
        return getattr(importlib.import_module(f'{pkg}.{ns}'), typ)
    except (ImportError, AttributeError):
        raise LookupError(f'message type {msg_type} is not installed here '
                          f'(no Python module {pkg}.{ns})') from None


def deserialize(data: bytes, type_name: str):
    """The message of type ``type_name`` encoded in ``data`` (CDR with its 4-byte header)."""
    from rclpy.serialization import deserialize_message
    try:
        cls = message_class(type_name)
    except (LookupError, UnknownMessageType):
        raise DecodeError(f'message type {type_name!r} is not installed here') from None
    if len(data) < 4 or data[0] != 0 or data[1] not in (0, 1):
        raise DecodeError(f'{len(data)} bytes are not CDR (no encapsulation header)')
    try:
        return deserialize_message(bytes(data), cls)
    except Exception as exc:       # rclpy raises a bare RuntimeError-like _rclpy error
        raise DecodeError(f'cannot decode {type_name}: {exc}') from None
