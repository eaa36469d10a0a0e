"""Turn a bag message's CDR bytes back into a ROS message, with rclpy's own deserializer.

Needs the message packages (as the nodes do) but no running graph.
"""
from __future__ import annotations

import importlib
from functools import lru_cache


class DecodeError(ValueError):
    """Bytes that are not a message of the named type, or a type that is not installed."""


@lru_cache(maxsize=None)
def message_class(type_name: str):
    """The Python class of ``pkg/msg/Type`` (e.g. ``sensor_msgs/msg/JointState``)."""
    try:
        pkg, kind, name = type_name.split('/')
        return getattr(importlib.import_module(f'{pkg}.{kind}'), name)
    except (ValueError, ImportError, AttributeError):
        raise DecodeError(f'message type {type_name!r} is not installed here') from None


def deserialize(data: bytes, type_name: str):
    """The message of type ``type_name`` encoded in ``data`` (CDR with its 4-byte header)."""
    from rclpy.serialization import deserialize_message
    cls = message_class(type_name)
    if len(data) < 4 or data[0] != 0 or data[1] not in (0, 1):
        raise DecodeError(f'{len(data)} bytes are not CDR (no encapsulation header)')
    try:
        return deserialize_message(bytes(data), cls)
    except Exception as exc:       # rclpy raises a bare RuntimeError-like _rclpy error
        raise DecodeError(f'cannot decode {type_name}: {exc}') from None
