"""Schema text, type hashes, QoS YAML and the ROS-free boundary of ``omni_vehicle.bag``."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from rosbags.typesys import get_types_from_msg

from omni_vehicle.bag import BagError, dump_qos_profiles, parse_qos_profiles, qos_profile
from omni_vehicle.bag.qos import adapt_offer_to_recorded_offers, adapt_request_to_offers
from omni_vehicle.bag.schema import (
    SEPARATOR,
    find_interface_file,
    msg_dependencies,
    schema_text,
    type_description_hash,
)

ODOMETRY_DEPS = [
    # depth first, dependencies of each file sorted, each type once (rosbag2's order)
    "geometry_msgs/PoseWithCovariance",
    "geometry_msgs/Pose",
    "geometry_msgs/Point",
    "geometry_msgs/Quaternion",
    "geometry_msgs/TwistWithCovariance",
    "geometry_msgs/Twist",
    "geometry_msgs/Vector3",
    "std_msgs/Header",
    "builtin_interfaces/Time",
]


def test_bag_package_never_imports_rclpy():
    code = ("import sys, omni_vehicle.bag, omni_vehicle.bag.cli; "
            "assert 'rclpy' not in sys.modules, 'rclpy imported'")
    subprocess.run([sys.executable, "-c", code], check=True, timeout=60)
    sources = Path(__file__).resolve().parents[2].joinpath("omni_vehicle", "bag").glob("*.py")
    assert not [p.name for p in sources if "import rclpy" in p.read_text()
                or "from rclpy" in p.read_text()]


def test_odometry_schema_is_concatenated_like_rosbag2():
    text = schema_text("nav_msgs/msg/Odometry")
    parts = text.split("\n" + SEPARATOR)
    assert parts[0] == find_interface_file("nav_msgs/msg/Odometry").read_text()
    names = [p.split("\n", 1)[0] for p in parts[1:]]
    assert names == [f"MSG: {n}" for n in ODOMETRY_DEPS]
    for name, part in zip(ODOMETRY_DEPS, parts[1:], strict=True):
        assert part.split("\n", 1)[1] == find_interface_file(name).read_text()  # comments kept


def test_schema_text_parses_with_an_independent_msg_parser():
    for msgtype in ("nav_msgs/msg/Odometry", "sensor_msgs/msg/JointState",
                    "diagnostic_msgs/msg/DiagnosticArray", "std_msgs/msg/Float64MultiArray"):
        types = get_types_from_msg(schema_text(msgtype), msgtype)
        assert msgtype in types


def test_dependencies_skip_primitives_comments_and_constants():
    text = "# geometry_msgs/Pose not a field\nuint8 OK=0\nstring<=5 s\nHeader h\nfoo/Bar[3] b\n"
    assert msg_dependencies(text, "std_msgs") == ["foo/Bar", "std_msgs/Header"]


def test_missing_type_is_a_bag_error():
    with pytest.raises(BagError, match="no .msg definition installed for nope_msgs/msg/X"):
        schema_text("nope_msgs/msg/X")
    with pytest.raises(BagError, match="not a message type name"):
        schema_text("not a type")


def test_type_hash_comes_from_the_installed_type_description():
    hash_string = type_description_hash("sensor_msgs/msg/JointState")
    doc = json.loads(find_interface_file("sensor_msgs/msg/JointState", ".json").read_text())
    assert hash_string == doc["type_hashes"][0]["hash_string"]
    assert hash_string.startswith("RIHS01_") and len(hash_string) == 7 + 64
    assert type_description_hash("nope_msgs/msg/X") == ""


def test_qos_yaml_round_trips_and_reads_v8_integers():
    profiles = [qos_profile(), qos_profile(reliability="best_effort", depth=5)]
    text = dump_qos_profiles(profiles)
    assert text.startswith("- history: keep_last\n  depth: 10\n  reliability: reliable\n")
    assert not text.endswith("\n")  # yaml-cpp's Dump
    assert yaml.safe_load(text) == profiles
    assert parse_qos_profiles(text) == profiles
    v8 = yaml.safe_load(text.replace("keep_last", "1").replace(": reliable", ": 1")
                        .replace("best_effort", "2").replace("volatile", "2")
                        .replace("automatic", "1"))
    assert parse_qos_profiles(v8) == profiles
    assert parse_qos_profiles("{not: [valid") == []


def test_qos_adaptation_follows_rosbag2():
    reliable, best_effort = qos_profile(), qos_profile(reliability="best_effort")
    latched = qos_profile(durability="transient_local")
    assert adapt_request_to_offers([reliable, latched]) == {
        "reliability": "reliable", "durability": "volatile"}
    assert adapt_request_to_offers([reliable, best_effort])["reliability"] == "best_effort"
    assert adapt_request_to_offers([latched])["durability"] == "transient_local"
    assert adapt_offer_to_recorded_offers([latched, latched])["durability"] == "transient_local"
    assert adapt_offer_to_recorded_offers([latched, best_effort]) == {
        "reliability": "reliable", "durability": "volatile"}
