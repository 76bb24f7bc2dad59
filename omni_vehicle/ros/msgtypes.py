"""Message types by name: the Python class of ``pkg/msg/Type`` and the type hash string.

Used by the recorder (subscribing to whatever the graph carries), the replay (publishing what a
bag holds) and the Foxglove bridge; a type whose package is not installed gives None, so those
nodes skip that topic with a warning instead of failing.
"""

from __future__ import annotations

import importlib
from typing import Any


def import_message_type(msgtype: str):
    """The Python class of ``pkg/msg/Type`` (or ``pkg/Type``), or None if it is not installed."""
    parts = msgtype.split("/")
    if len(parts) == 2:
        parts = [parts[0], "msg", parts[1]]
    if len(parts) != 3:
        return None
    try:
        return getattr(importlib.import_module(f"{parts[0]}.{parts[1]}"), parts[2])
    except (ImportError, AttributeError):
        return None


def type_hash_string(type_hash: Any) -> str:
    """``RIHS01_<hex>`` of an rclpy ``TypeHash`` (a publisher's ``topic_type_hash``).

    "" when the hash is not a version 1 hash or is empty (rosbag2 then stores no hash).
    """
    value = getattr(type_hash, "value", b"")
    if getattr(type_hash, "version", 0) != 1 or not value:
        return ""
    return "RIHS01_" + bytes(value).hex()
