"""Recorder node round trip: publish in-process, record, read back with rosbags and mcap.

Each test runs the recorder and a publisher node in one executor on its own context; nothing
sleeps: the test spins until the recorder has subscribed, then until every message is written.
"""

from __future__ import annotations

import errno
import io
import math
import os

import numpy as np
import pytest
from harness import spin_until

pytest.importorskip("rclpy")

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue  # noqa: E402
from geometry_msgs.msg import Twist  # noqa: E402
from mcap.reader import make_reader  # noqa: E402
from mcap_ros2.decoder import DecoderFactory  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from rosbags.rosbag2 import Reader  # noqa: E402
from rosbags.typesys import Stores, get_types_from_msg, get_typestore  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from omni_vehicle.bag import BagReader, bag_info  # noqa: E402
from omni_vehicle.nodes.recorder import RecorderNode  # noqa: E402

N_MSGS = 25
TOPICS = {
    "/cmd_vel": ("geometry_msgs/msg/Twist", Twist),
    "/joint_states": ("sensor_msgs/msg/JointState", JointState),
    "/odom": ("nav_msgs/msg/Odometry", Odometry),
    "/diagnostics": ("diagnostic_msgs/msg/DiagnosticArray", DiagnosticArray),
}


def make_message(topic: str, i: int):
    """Message number ``i`` of ``topic``: field values derived from ``i``."""
    if topic == "/cmd_vel":
        msg = Twist()
        msg.linear.x, msg.linear.y, msg.angular.z = 0.1 * i, -0.2 * i, 0.01 * i
    elif topic == "/joint_states":
        msg = JointState()
        msg.header.stamp.sec, msg.header.stamp.nanosec = i, 1000 * i
        msg.name = ["pod1_steer", "pod1_wheel"]
        msg.position = [0.5 * i, math.pi]
        msg.velocity = [float(i), -float(i)]
    elif topic == "/odom":
        msg = Odometry()
        msg.header.frame_id, msg.child_frame_id = "odom", "base_link"
        msg.pose.pose.position.x = 1.5 * i
        msg.pose.covariance[0] = 0.25 * i
        msg.twist.twist.angular.z = -0.5 * i
    else:
        msg = DiagnosticArray()
        msg.status = [DiagnosticStatus(level=DiagnosticStatus.WARN, name=f"pod{i}",
                                       message="ok", values=[KeyValue(key="i", value=str(i))])]
    return msg


def check_fields(topic: str, i: int, msg) -> None:
    """Decoded ``msg`` (any reader's objects) equals :func:`make_message` ``(topic, i)``."""
    if topic == "/cmd_vel":
        assert (msg.linear.x, msg.linear.y, msg.angular.z) == (0.1 * i, -0.2 * i, 0.01 * i)
    elif topic == "/joint_states":
        assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (i, 1000 * i)
        assert list(msg.name) == ["pod1_steer", "pod1_wheel"]
        np.testing.assert_array_equal(msg.position, [0.5 * i, math.pi])
        np.testing.assert_array_equal(msg.velocity, [float(i), -float(i)])
    elif topic == "/odom":
        assert (msg.header.frame_id, msg.child_frame_id) == ("odom", "base_link")
        assert msg.pose.pose.position.x == 1.5 * i
        assert msg.pose.covariance[0] == 0.25 * i
        assert msg.twist.twist.angular.z == -0.5 * i
    else:
        (status,) = msg.status
        assert _byte_value(status.level) == _byte_value(DiagnosticStatus.WARN)
        assert (status.name, status.message) == (f"pod{i}", "ok")
        assert (status.values[0].key, status.values[0].value) == ("i", str(i))


def _byte_value(value) -> int:
    """A ROS ``byte`` field as an int (rclpy gives bytes, rosbags and mcap_ros2 ints)."""
    return value[0] if isinstance(value, bytes) else int(value)


def record(executor, ros_context, bag_dir, n_msgs=N_MSGS, **params):
    """Publish ``n_msgs`` on each test topic and record them; return the closed recorder."""
    import rclpy

    overrides = [
        Parameter("topics", value=list(TOPICS)),
        Parameter("output", value=str(bag_dir)),
        Parameter("discovery_period_s", value=0.05),
    ] + [Parameter(k, value=v) for k, v in params.items()]
    recorder = RecorderNode(context=ros_context, parameter_overrides=overrides)
    source = rclpy.create_node("round_trip_source", context=ros_context)
    latched = QoSProfile(depth=100, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    best_effort = QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT)
    qos = {"/cmd_vel": 100, "/joint_states": 100, "/odom": best_effort, "/diagnostics": latched}
    pubs = {t: source.create_publisher(cls, t, qos[t]) for t, (_, cls) in TOPICS.items()}
    executor.add_node(recorder)
    executor.add_node(source)

    def connected() -> bool:
        subs = recorder._recorded
        return all(
            t in subs and subs[t].get_publisher_count() >= 1 and p.get_subscription_count() >= 1
            for t, p in pubs.items()
        )

    spin_until(executor, connected, 15.0, "the recorder to subscribe to every test topic")
    for i in range(n_msgs):
        for topic, pub in pubs.items():
            pub.publish(make_message(topic, i))
        executor.spin_once(timeout_sec=0.0)
    total = n_msgs * len(TOPICS)
    spin_until(executor, lambda: recorder.writer.message_count >= total, 15.0,
               f"{total} messages recorded")
    recorder.close()
    return recorder


@pytest.mark.parametrize("compression", ["zstd", "lz4"])
def test_round_trip_reads_back_with_rosbags_and_mcap(executor, ros_context, tmp_path,
                                                     compression):
    bag_dir = tmp_path / "bag"
    recorder = record(executor, ros_context, bag_dir, compression=compression)
    assert recorder.writer.message_count == N_MSGS * len(TOPICS)

    # rosbags: the independent reader, with types built from the bag's own definitions.
    typestore = get_typestore(Stores.EMPTY)
    with Reader(bag_dir) as reader:
        conns = {c.topic: c for c in reader.connections}
        assert {t: c.msgtype for t, c in conns.items()} == {t: v[0] for t, v in TOPICS.items()}
        assert {t: c.msgcount for t, c in conns.items()} == dict.fromkeys(TOPICS, N_MSGS)
        for conn in conns.values():
            typestore.register(get_types_from_msg(conn.msgdef.data, conn.msgtype))
        qos = {t: c.ext.offered_qos_profiles[0] for t, c in conns.items()}
        assert qos["/diagnostics"].durability.name == "TRANSIENT_LOCAL"
        assert qos["/odom"].reliability.name == "BEST_EFFORT"
        assert all(c.digest.startswith("RIHS01_") for c in conns.values())
        seen = dict.fromkeys(TOPICS, 0)
        last_time = 0
        for conn, timestamp, raw in reader.messages():
            assert timestamp >= last_time
            last_time = timestamp
            msg = typestore.deserialize_cdr(raw, conn.msgtype)
            check_fields(conn.topic, seen[conn.topic], msg)
            seen[conn.topic] += 1
        assert seen == dict.fromkeys(TOPICS, N_MSGS)

    # mcap + mcap_ros2: schemas parsed from the ros2msg text.
    (mcap_file,) = sorted(bag_dir.glob("*.mcap"))
    assert mcap_file.name == "bag_0.mcap"
    with mcap_file.open("rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert reader.get_header().profile == "ros2"
        assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
        assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
        assert all("offered_qos_profiles" in c.metadata for c in summary.channels.values())
        assert {c.compression for c in summary.chunk_indexes} == {compression}
        seen = dict.fromkeys(TOPICS, 0)
        for _, channel, message, decoded in reader.iter_decoded_messages(log_time_order=True):
            assert message.log_time >= message.publish_time - 10**9  # same host clock
            check_fields(channel.topic, seen[channel.topic], decoded)
            seen[channel.topic] += 1
        assert seen == dict.fromkeys(TOPICS, N_MSGS)
        assert any(m.name == "rosbag2" for m in reader.iter_metadata())

    info = bag_info(bag_dir)
    assert info["complete"] and info["compression"] == compression
    assert {t["name"]: t["count"] for t in info["topics"]} == dict.fromkeys(TOPICS, N_MSGS)


def test_recorder_splits_by_size(executor, ros_context, tmp_path):
    bag_dir = tmp_path / "split"
    record(executor, ros_context, bag_dir, n_msgs=60, max_bagfile_size=24000,
           flush_period_s=0.01, compression="none")
    files = sorted(bag_dir.glob("*.mcap"))
    assert len(files) >= 2
    assert files[0].name == "split_0.mcap" and files[1].name == "split_1.mcap"
    reader = BagReader(bag_dir)
    assert reader.complete
    assert {t.name: t.count for t in reader.topics.values()} == dict.fromkeys(TOPICS, 60)
    with Reader(bag_dir) as rosbags_reader:
        assert sum(1 for _ in rosbags_reader.messages()) == 60 * len(TOPICS)


def test_recorder_records_every_topic_when_topics_is_empty(executor, ros_context, tmp_path):
    import rclpy

    bag_dir = tmp_path / "all"
    recorder = RecorderNode(context=ros_context, parameter_overrides=[
        Parameter("output", value=str(bag_dir)), Parameter("discovery_period_s", value=0.05)])
    source = rclpy.create_node("all_source", context=ros_context)
    pub = source.create_publisher(Twist, "late_topic", 10)
    executor.add_node(recorder)
    executor.add_node(source)
    spin_until(executor, lambda: "/late_topic" in recorder.recorded_topics
               and pub.get_subscription_count() >= 1, 15.0, "/late_topic to be discovered")
    spin_until(executor, lambda: recorder._recorded["/late_topic"].get_publisher_count() >= 1,
               10.0, "the recorder to match the publisher")
    pub.publish(make_message("/cmd_vel", 3))
    spin_until(executor, lambda: recorder.writer.topics and recorder.writer.message_count >= 1,
               10.0, "one message")
    assert "/rosout" not in recorder.recorded_topics
    recorder.close()
    msgs = [m for m in BagReader(bag_dir).messages() if m.topic == "/late_topic"]
    assert len(msgs) == 1


def _sim_time_cmd_vel_rig(executor, ros_context, bag_dir, name, **params):
    """A use_sim_time recorder of /cmd_vel and a source node with /clock and /cmd_vel publishers.

    Returns ``(recorder, clock_pub, cmd_pub)``; both nodes are in ``executor``.
    """
    import rclpy
    from rosgraph_msgs.msg import Clock

    recorder = RecorderNode(context=ros_context, parameter_overrides=[
        Parameter("use_sim_time", value=True), Parameter("topics", value=["/cmd_vel"]),
        Parameter("output", value=str(bag_dir)), Parameter("discovery_period_s", value=0.05),
        *(Parameter(k, value=v) for k, v in params.items())])
    source = rclpy.create_node(name, context=ros_context)
    clock_pub = source.create_publisher(Clock, "/clock", 10)
    cmd_pub = source.create_publisher(Twist, "/cmd_vel", 100)
    executor.add_node(recorder)
    executor.add_node(source)
    return recorder, clock_pub, cmd_pub


def _clock(sec: int, nanosec: int = 0):
    from builtin_interfaces.msg import Time
    from rosgraph_msgs.msg import Clock

    return Clock(clock=Time(sec=sec, nanosec=nanosec))


def _subscribed(recorder) -> bool:
    return ("/cmd_vel" in recorder.recorded_topics
            and recorder._recorded["/cmd_vel"].get_publisher_count() >= 1)


def test_log_time_is_sim_time_with_use_sim_time(executor, ros_context, tmp_path):
    bag_dir = tmp_path / "sim"
    recorder, clock_pub, cmd_pub = _sim_time_cmd_vel_rig(executor, ros_context, bag_dir,
                                                         "sim_source")
    sim_ns = 42 * 10**9 + 5

    def clock_running() -> bool:
        clock_pub.publish(_clock(42, 5))
        return recorder.get_clock().now().nanoseconds == sim_ns

    spin_until(executor, clock_running, 15.0, "the recorder to follow /clock")
    spin_until(executor, lambda: _subscribed(recorder), 15.0, "subscribe")
    cmd_pub.publish(make_message("/cmd_vel", 1))
    spin_until(executor, lambda: recorder.writer.message_count >= 1, 10.0, "one message")
    recorder.close()
    (msg,) = BagReader(bag_dir).messages()
    assert msg.log_time_ns == sim_ns


def test_sim_time_log_time_is_the_clock_at_receipt_not_at_the_take(executor, ros_context,
                                                                    tmp_path):
    """Messages published between two /clock ticks, all taken later, carry the tick before them.

    Nothing spins while the clocks and commands are published, so a log time taken from the
    node clock at the take would be the last tick (50 s) for every message.
    """
    bag_dir = tmp_path / "sim_receipt"
    recorder, clock_pub, cmd_pub = _sim_time_cmd_vel_rig(executor, ros_context, bag_dir,
                                                         "sim_receipt_source")

    def ready() -> bool:
        clock_pub.publish(_clock(1))
        return recorder.get_clock().now().nanoseconds == 10**9 and _subscribed(recorder)

    spin_until(executor, ready, 15.0, "the recorder to follow /clock and subscribe")
    expected = []
    for tick in (10, 20, 30, 40, 50):
        clock_pub.publish(_clock(tick))
        for _ in range(3):
            cmd_pub.publish(make_message("/cmd_vel", len(expected)))
            expected.append(tick * 10**9)
    spin_until(executor, lambda: recorder.writer.message_count >= len(expected), 10.0,
               f"{len(expected)} messages")
    recorder.close()
    messages = list(BagReader(bag_dir).messages())
    assert [m.log_time_ns for m in messages] == expected


def test_sim_time_without_any_clock_still_records_at_the_node_clock(executor, ros_context,
                                                                    tmp_path):
    """Held for a first /clock that never comes, messages are written after a second."""
    bag_dir = tmp_path / "no_clock"
    recorder, _, cmd_pub = _sim_time_cmd_vel_rig(executor, ros_context, bag_dir,
                                                 "no_clock_source", flush_period_s=0.1)
    spin_until(executor, lambda: _subscribed(recorder)
               and cmd_pub.get_subscription_count() >= 1, 15.0, "the recorder to subscribe")
    for i in range(5):
        cmd_pub.publish(make_message("/cmd_vel", i))
    spin_until(executor, lambda: recorder.writer.message_count >= 5, 15.0,
               "the held messages to be written")
    recorder.close()
    messages = list(BagReader(bag_dir).messages())
    assert [m.log_time_ns for m in messages] == [0] * 5  # the node clock before any /clock


class FullDisk(io.RawIOBase):
    """A file that takes ``capacity`` bytes, then fails with ENOSPC like a full disk."""

    def __init__(self, path, capacity: int):
        self._file = open(path, "wb")  # noqa: SIM115 - closed in close()
        self._left = capacity
        self._position = 0

    def writable(self) -> bool:
        return True

    def seekable(self) -> bool:
        return True

    def seek(self, offset: int, whence: int = io.SEEK_SET) -> int:
        return self._position  # only tell() is used

    def write(self, data) -> int:
        if self._left <= 0:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        n = min(len(data), self._left)
        self._file.write(bytes(data[:n]))
        self._left -= n
        self._position += n
        return n

    def close(self) -> None:
        self._file.close()
        super().close()


def test_disk_full_stops_recording_with_one_error(executor, ros_context, tmp_path,
                                                  monkeypatch):
    import rclpy

    from omni_vehicle.bag import writer as writer_module

    monkeypatch.setattr(writer_module, "_open_output",
                        lambda path: io.BufferedWriter(FullDisk(path, 30_000), 4096))
    bag_dir = tmp_path / "full"
    recorder = RecorderNode(context=ros_context, parameter_overrides=[
        Parameter("topics", value=["/cmd_vel"]), Parameter("output", value=str(bag_dir)),
        Parameter("discovery_period_s", value=0.05), Parameter("flush_period_s", value=0.01)])
    source = rclpy.create_node("full_source", context=ros_context)
    pub = source.create_publisher(Twist, "/cmd_vel", 100)
    executor.add_node(recorder)
    executor.add_node(source)
    spin_until(executor, lambda: "/cmd_vel" in recorder.recorded_topics
               and recorder._recorded["/cmd_vel"].get_publisher_count() >= 1, 15.0, "subscribe")

    def publish_until_stopped() -> bool:
        pub.publish(make_message("/cmd_vel", 1))
        return recorder.stopped.done()

    spin_until(executor, publish_until_stopped, 30.0, "the recorder to stop on a full disk")
    assert "No space left on device" in recorder.error
    assert recorder.recorded_topics == ["/cmd_vel"] and recorder.writer.closed
    recorder.close()  # idempotent, no exception
    assert BagReader(bag_dir).message_count > 0  # what was flushed stays readable


def test_discovery_and_flush_run_while_sim_time_stands_still(executor, ros_context, tmp_path):
    import rclpy

    recorder = RecorderNode(context=ros_context, parameter_overrides=[
        Parameter("use_sim_time", value=True), Parameter("output", value=str(tmp_path / "b")),
        Parameter("topics", value=["/late_sim"]), Parameter("discovery_period_s", value=0.05)])
    source = rclpy.create_node("late_sim_source", context=ros_context)
    executor.add_node(recorder)
    executor.add_node(source)
    source.create_publisher(Twist, "/late_sim", 10)  # appears after the start; no /clock at all
    spin_until(executor, lambda: recorder.recorded_topics == ["/late_sim"], 15.0,
               "the recorder to subscribe without a running clock")
    assert recorder.get_clock().now().nanoseconds == 0


def test_bad_parameters_fail_at_start_up_naming_the_rule(ros_context, tmp_path):
    with pytest.raises(ValueError, match="compression must be one of"):
        RecorderNode(context=ros_context, parameter_overrides=[
            Parameter("compression", value="gzip"), Parameter("output", value=str(tmp_path))])
    with pytest.raises(ValueError, match="not a regular expression"):
        RecorderNode(context=ros_context, parameter_overrides=[
            Parameter("exclude", value=["(unclosed"]), Parameter("output", value=str(tmp_path))])
    assert not list(tmp_path.iterdir())  # nothing created


def test_wall_clock_log_time_is_the_dds_receive_time(executor, ros_context, tmp_path):
    """On the wall clock a message's log time is when DDS received it, not when it was taken.

    The messages are published while nothing spins, and only taken afterwards: each log time
    lies between its publish time and the moment publishing ended, so it cannot be the take.
    """
    import time

    import rclpy

    recorder = RecorderNode(context=ros_context, parameter_overrides=[
        Parameter("topics", value=["/cmd_vel"]),
        Parameter("output", value=str(tmp_path / "bag")),
        Parameter("discovery_period_s", value=0.05),
    ])
    source = rclpy.create_node("receive_time_source", context=ros_context)
    pub = source.create_publisher(Twist, "/cmd_vel", 100)
    executor.add_node(recorder)
    executor.add_node(source)
    spin_until(executor, lambda: pub.get_subscription_count() >= 1
               and "/cmd_vel" in recorder.recorded_topics, 15.0, "the recorder to subscribe")
    for i in range(10):
        pub.publish(make_message("/cmd_vel", i))
    published_by = time.time_ns()
    spin_until(executor, lambda: recorder.writer.message_count >= 10, 15.0, "10 messages")
    recorder.close()
    messages = list(BagReader(tmp_path / "bag").messages())
    assert len(messages) == 10
    for m in messages:
        assert m.publish_time_ns <= m.log_time_ns <= published_by
