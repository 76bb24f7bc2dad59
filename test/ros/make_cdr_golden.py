"""Regenerate ``cdr_golden.json``: reference CDR bytes serialized by the rmw itself.

Run from anywhere, with the ROS environment of the package::

    python test/ros/make_cdr_golden.py          # rewrites test/ros/cdr_golden.json
    python test/ros/make_cdr_golden.py --check  # exit 1 if the committed file differs

Each case is a message built field by field from plain values (never through
``omni_vehicle``), serialized by ``rclpy.serialization.serialize_message`` (the rmw's
typesupport), and stored as hex with the values it was built from. ``test_cdr.py`` checks the
hand-written readers and templates of ``omni_vehicle.ros._cdr`` against these bytes.

The rmw does not write the alignment padding: those bytes hold whatever its buffer held. So the
bytes the reference deserializer never reads are found empirically (flip the byte, deserialize,
compare every field bit for bit: unchanged means unread), stored as ``ignored`` offsets, and
zeroed in the stored hex, which makes the file reproducible. Comparisons skip those offsets.
"""

from __future__ import annotations

import argparse
import array
import importlib
import json
import math
import struct
import sys
from pathlib import Path

import numpy as np

GOLDEN = Path(__file__).with_name("cdr_golden.json")
NAN, INF = math.nan, math.inf


def _joints(n_pods: int) -> list[str]:
    return [f"pod{i}_{kind}" for i in range(1, n_pods + 1) for kind in ("steer", "wheel")]


def _diag(variance: float) -> list[float]:
    return [variance if r == c else 0.0 for r in range(6) for c in range(6)]


def _planar_odometry(stamp, frame_id, child_frame_id, x, y, yaw, vx, vy, omega, variance=1e-9):
    """Fields of the Odometry the plant publishes: planar pose, unit quaternion about z."""
    half = 0.5 * yaw
    return {
        "header": {"stamp": stamp, "frame_id": frame_id},
        "child_frame_id": child_frame_id,
        "pose": {
            "pose": {
                "position": {"x": x, "y": y, "z": 0.0},
                "orientation": {"x": 0.0, "y": 0.0, "z": math.sin(half), "w": math.cos(half)},
            },
            "covariance": _diag(variance),
        },
        "twist": {
            "twist": {
                "linear": {"x": vx, "y": vy, "z": 0.0},
                "angular": {"x": 0.0, "y": 0.0, "z": omega},
            },
            "covariance": _diag(variance),
        },
    }


def _plant_odometry(name, stamp, frame_id, child_frame_id, x, y, yaw, vx, vy, omega):
    """A case of the plant's Odometry, which ``odometry_template`` must encode; the template
    entry keeps the planar pose and twist it was built from."""
    fields = _planar_odometry(stamp, frame_id, child_frame_id, x, y, yaw, vx, vy, omega)
    template = {"kind": "odometry", "pose_world": [x, y, yaw], "twist_body": [vx, vy, omega]}
    return name, "nav_msgs/msg/Odometry", fields, template


def _stamp(sec: int, nanosec: int) -> dict:
    return {"sec": sec, "nanosec": nanosec}


def _twist(lx, ly, lz, ax, ay, az) -> dict:
    return {"linear": {"x": lx, "y": ly, "z": lz}, "angular": {"x": ax, "y": ay, "z": az}}


def _general_odometry() -> dict:
    """Odometry with full (non-diagonal) covariances and a tilted quaternion."""
    q = np.array([0.1, -0.2, 0.3, 0.9])
    q /= np.linalg.norm(q)
    fields = _planar_odometry(_stamp(1_700_000_000, 999_999_999), "map", "base_footprint",
                              -12.5, 3.75, 0.0, 0.4, -0.1, 0.2)
    fields["pose"]["pose"]["position"]["z"] = 0.125
    fields["pose"]["pose"]["orientation"] = dict(zip("xyzw", (float(v) for v in q), strict=True))
    fields["pose"]["covariance"] = [0.01 * k for k in range(36)]
    fields["twist"]["covariance"] = [-0.5 + 0.03 * k for k in range(36)]
    fields["twist"]["twist"] = _twist(0.4, -0.1, 0.05, -0.01, 0.02, 0.2)
    return fields


def _joint_state(stamp, names, **arrays) -> dict:
    return {"header": {"stamp": stamp, "frame_id": ""}, "name": names, **arrays}


_J4 = _joints(4)
_V8 = [0.5, -1.25, 2.0, 1e-300, -0.0, 3.5e12, -7.75, 0.1]

#: (name, message type, fields, template): ``template`` names the CdrTemplate that must encode
#: these bytes (``joint_state`` with its float64[] fields, or ``odometry``), or is None.
CASES = [
    ("clock_zero", "rosgraph_msgs/msg/Clock", {"clock": _stamp(0, 0)}, None),
    ("clock_typical", "rosgraph_msgs/msg/Clock", {"clock": _stamp(1_700_000_000, 123_456_789)},
     None),
    ("clock_max", "rosgraph_msgs/msg/Clock", {"clock": _stamp(2**31 - 1, 999_999_999)}, None),
    ("clock_negative", "rosgraph_msgs/msg/Clock", {"clock": _stamp(-1, 5)}, None),
    ("clock_most_negative", "rosgraph_msgs/msg/Clock", {"clock": _stamp(-(2**31), 0)}, None),
    ("twist_planar", "geometry_msgs/msg/Twist", _twist(0.5, -0.25, 0.0, 0.0, 0.0, 1.5), None),
    ("twist_all_components", "geometry_msgs/msg/Twist",
     _twist(1e300, -1e-300, -0.0, 4.0, -5.5, 6.25), None),
    ("twist_nan_and_inf", "geometry_msgs/msg/Twist", _twist(0.1, NAN, 0.0, 0.0, 0.0, INF), None),
    ("twist_nan_in_ignored_component", "geometry_msgs/msg/Twist",
     _twist(0.1, 0.2, NAN, 0.0, 0.0, 0.3), None),
    ("twist_stamped", "geometry_msgs/msg/TwistStamped",
     {"header": {"stamp": _stamp(42, 7), "frame_id": "base_link"},
      "twist": _twist(0.3, -0.2, 0.0, 0.0, 0.0, 0.1)}, None),
    ("twist_stamped_empty_frame", "geometry_msgs/msg/TwistStamped",
     {"header": {"stamp": _stamp(-3, 0), "frame_id": ""},
      "twist": _twist(-1.0, 2.0, 0.0, 0.0, 0.0, -3.0)}, None),
    _plant_odometry("odometry_plant", _stamp(12, 345_678), "odom", "base_link",
                    1.5, -2.25, 0.5, 0.1, 0.2, -0.3),
    _plant_odometry("odometry_negative_stamp", _stamp(-1, 999_999_999), "odom", "base_link",
                    -3.0, 4.0, -2.0, 0.0, 0.0, 0.0),
    _plant_odometry("odometry_empty_frames", _stamp(5, 0), "", "",
                    0.25, 0.5, math.pi - 1e-9, -0.1, 0.0, 0.05),
    _plant_odometry("odometry_odd_frames", _stamp(6, 1), "a", "bc", 7.0, -8.0, 1.0, 0.0, 0.0, 0.0),
    _plant_odometry("odometry_utf8_frames", _stamp(7, 2), "ödom", "base_link_1",
                    9.5, 10.5, -1.0, 1.0, 1.0, 1.0),
    ("odometry_covariances", "nav_msgs/msg/Odometry", _general_odometry(), None),
    ("odometry_nan_pose", "nav_msgs/msg/Odometry",
     _planar_odometry(_stamp(8, 3), "odom", "base_link", NAN, 1.0, 0.0, 0.0, 0.0, 0.0), None),
    ("joint_state_plant", "sensor_msgs/msg/JointState",
     _joint_state(_stamp(100, 250_000_000), _J4, position=_V8,
                  velocity=[-v for v in _V8], effort=[2 * v for v in _V8]),
     {"kind": "joint_state", "fields": ["position", "velocity", "effort"]}),
    ("joint_state_setpoints", "sensor_msgs/msg/JointState",
     _joint_state(_stamp(3, 1), _J4, position=_V8[::-1], velocity=_V8),
     {"kind": "joint_state", "fields": ["position", "velocity"]}),
    ("joint_state_velocity_only", "sensor_msgs/msg/JointState",
     _joint_state(_stamp(0, 999_999_999), _joints(3), velocity=[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]),
     {"kind": "joint_state", "fields": ["velocity"]}),
    ("joint_state_odd_names", "sensor_msgs/msg/JointState",
     _joint_state(_stamp(9, 9), ["a", "bcd", "pod10_wheel"], position=[1.0, 2.0, 3.0],
                  velocity=[-1.0, -2.0, -3.0]),
     {"kind": "joint_state", "fields": ["position", "velocity"]}),
    ("joint_state_nan_and_inf", "sensor_msgs/msg/JointState",
     _joint_state(_stamp(10, 0), _J4, velocity=[NAN, 1.0, -INF, 2.0, INF, 3.0, 0.0, NAN]),
     {"kind": "joint_state", "fields": ["velocity"]}),
    ("joint_state_negative_stamp", "sensor_msgs/msg/JointState",
     _joint_state(_stamp(-1, 999_999_999), _J4, position=_V8, velocity=_V8),
     {"kind": "joint_state", "fields": ["position", "velocity"]}),
    ("joint_state_names_only", "sensor_msgs/msg/JointState",
     _joint_state(_stamp(11, 11), _joints(3)), {"kind": "joint_state", "fields": []}),
    ("joint_state_empty", "sensor_msgs/msg/JointState", _joint_state(_stamp(0, 0), []),
     {"kind": "joint_state", "fields": []}),
]


def message_type(name: str):
    """The Python class of ``pkg/msg/Type``."""
    package, _, type_name = name.split("/")
    return getattr(importlib.import_module(f"{package}.msg"), type_name)


def build(msg, fields: dict):
    """Set ``fields`` (nested dicts for nested messages) on ``msg``; returns ``msg``."""
    for key, value in fields.items():
        if isinstance(value, dict):
            build(getattr(msg, key), value)
        else:
            setattr(msg, key, value)
    return msg


def canonical(value):
    """A comparable form of a message in which every double is its 8 bytes (NaN payloads too)."""
    if hasattr(value, "get_fields_and_field_types"):
        return tuple((f, canonical(getattr(value, f))) for f in value.get_fields_and_field_types())
    if isinstance(value, float):
        return struct.pack("<d", value)
    if isinstance(value, array.array | np.ndarray):
        return value.tobytes()
    if isinstance(value, list | tuple):
        return tuple(canonical(v) for v in value)
    return value


def ignored_offsets(data: bytes, msg_type) -> list[int]:
    """Offsets of the bytes the rmw's deserializer does not read (alignment padding)."""
    from rclpy.serialization import deserialize_message

    reference = canonical(deserialize_message(data, msg_type))
    ignored = []
    for k in range(len(data)):
        # Several replacements: one bit of a string length can be invisible (11 instead of 10
        # ends at the same alignment), zero or all ones is not. Too long a length is refused
        # by the typesupport ("sequence size exceeds remaining buffer"), never allocated.
        replacements = {0x00, 0xFF, data[k] ^ 0x01, data[k] ^ 0x10, data[k] ^ 0x80} - {data[k]}
        if all(_reads_the_same(data, k, v, msg_type, reference) for v in replacements):
            ignored.append(k)
    return ignored


def _reads_the_same(data: bytes, k: int, value: int, msg_type, reference) -> bool:
    from rclpy.serialization import deserialize_message

    changed = bytearray(data)
    changed[k] = value
    try:
        return canonical(deserialize_message(bytes(changed), msg_type)) == reference
    except Exception:  # noqa: BLE001 - any failure means the byte was read
        return False


def golden() -> dict:
    """The whole fixture: every case serialized, its unread bytes found and zeroed."""
    import rclpy
    from rclpy.serialization import deserialize_message, serialize_message

    cases = []
    for name, type_name, fields, template in CASES:
        msg_type = message_type(type_name)
        data = bytes(serialize_message(build(msg_type(), fields)))
        ignored = ignored_offsets(data, msg_type)
        clean = bytearray(data)
        for k in ignored:
            clean[k] = 0
        assert canonical(deserialize_message(bytes(clean), msg_type)) == canonical(
            deserialize_message(data, msg_type)
        ), name
        cases.append({"name": name, "type": type_name, "fields": fields, "template": template,
                      "cdr": bytes(clean).hex(), "ignored": ignored})
    return {
        "about": "CDR bytes serialized by the rmw; regenerate with test/ros/make_cdr_golden.py",
        "rmw": rclpy.get_rmw_implementation_identifier(),
        "cases": cases,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="compare, do not write")
    args = parser.parse_args(argv)
    text = json.dumps(golden(), indent=1, ensure_ascii=False) + "\n"
    if args.check:
        same = GOLDEN.exists() and GOLDEN.read_text(encoding="utf-8") == text
        print(f"{GOLDEN}: {'up to date' if same else 'DIFFERS'}")
        return 0 if same else 1
    GOLDEN.write_text(text, encoding="utf-8")
    print(f"wrote {GOLDEN} ({len(CASES)} cases)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
