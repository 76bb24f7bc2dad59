"""rclpy ``QoSProfile`` <-> the QoS profile dicts rosbag2 stores (:mod:`omni_vehicle.bag.qos`).

The dict side (rosbag2's keys and policy strings, choosing the policies that match every
publisher) is ROS-free and lives in :mod:`omni_vehicle.bag.qos`; this module is the one place
that turns those dicts into rclpy profiles and back, for the recorder and the replay.
"""

from __future__ import annotations

from typing import Any

from rclpy.duration import Duration
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
)

from omni_vehicle.bag.qos import qos_profile


def _duration_dict(duration: Duration) -> dict[str, int]:
    sec, nsec = divmod(int(duration.nanoseconds), 1_000_000_000)
    return {"sec": sec, "nsec": nsec}


def _duration(value: dict) -> Duration:
    total = int(value.get("sec", 0)) * 1_000_000_000 + int(value.get("nsec", 0))
    return Duration(nanoseconds=0 if total >= 2**63 - 1 else total)  # 0: the rmw default


def qos_to_dict(qos: QoSProfile) -> dict[str, Any]:
    """An rclpy ``QoSProfile`` as the profile dict rosbag2 stores (:mod:`omni_vehicle.bag.qos`)."""
    return qos_profile(
        reliability=qos.reliability.name.lower(),
        durability=qos.durability.name.lower(),
        history=qos.history.name.lower(),
        depth=qos.depth,
        deadline=_duration_dict(qos.deadline),
        lifespan=_duration_dict(qos.lifespan),
        liveliness=qos.liveliness.name.lower(),
        liveliness_lease_duration=_duration_dict(qos.liveliness_lease_duration),
        avoid_ros_namespace_conventions=qos.avoid_ros_namespace_conventions,
    )


def qos_from_policies(policies: dict[str, str], depth: int) -> QoSProfile:
    """A keep-last ``QoSProfile`` of ``depth`` with the given reliability and durability.

    ``policies`` is what :func:`omni_vehicle.bag.qos.adapt_request_to_offers` or
    :func:`~omni_vehicle.bag.qos.adapt_offer_to_recorded_offers` return.
    """
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy[policies["reliability"].upper()],
        durability=DurabilityPolicy[policies["durability"].upper()],
    )


def qos_from_profile(profile: dict) -> QoSProfile:
    """An rclpy ``QoSProfile`` from a complete rosbag2 profile dict (QoS overrides).

    Durations at rmw's "infinite" become 0, the rmw default (rclpy rejects the infinite value).
    """
    return QoSProfile(
        history=HistoryPolicy[profile["history"].upper()],
        depth=int(profile["depth"]),
        reliability=ReliabilityPolicy[profile["reliability"].upper()],
        durability=DurabilityPolicy[profile["durability"].upper()],
        deadline=_duration(profile["deadline"]),
        lifespan=_duration(profile["lifespan"]),
        liveliness=LivelinessPolicy[profile["liveliness"].upper()],
        liveliness_lease_duration=_duration(profile["liveliness_lease_duration"]),
        avoid_ros_namespace_conventions=bool(profile["avoid_ros_namespace_conventions"]),
    )
