"""Recorder controls the way ``ros2 bag record`` users work: log-time order, regex filters,
pause/resume, split_bagfile, snapshot mode (on request and on a suite ERROR) and bad input.

Bags are read back with the independent readers (rosbags, mcap). Nothing sleeps: the tests
spin until a service answers or the recorder has taken what was published, with deadlines.
"""

from __future__ import annotations

import pytest
from harness import spin_until

pytest.importorskip("rclpy")

from builtin_interfaces.msg import Time  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from geometry_msgs.msg import Twist  # noqa: E402
from mcap.reader import make_reader  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rosbags.rosbag2 import Reader  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402
from test_recorder import TOPICS, record  # noqa: E402

from omni_vehicle.nodes.recorder import RecorderNode  # noqa: E402

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)


def file_log_times(path):
    """Log times of an MCAP file in the order they are stored (mcap's reader)."""
    with open(path, "rb") as stream:
        return [m.log_time for _, _, m in make_reader(stream).iter_messages(
            log_time_order=False)]


def twist_values(bag_dir, topic):
    """linear.x of every message on ``topic``, decoded by rosbags."""
    with Reader(bag_dir) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        return [TYPESTORE.deserialize_cdr(raw, c.msgtype).linear.x
                for c, _, raw in reader.messages(connections=conns)]


def twist(x):
    msg = Twist()
    msg.linear.x = float(x)
    return msg


def call(executor, node, service, timeout_s=10.0):
    client = node.create_client(Trigger, service)
    spin_until(executor, client.service_is_ready, timeout_s, f"{service} to be available")
    future = client.call_async(Trigger.Request())
    spin_until(executor, future, timeout_s, f"{service} to answer")
    return future.result()


def rig(executor, ros_context, bag_dir, topic, name, **params):
    import rclpy

    recorder = RecorderNode(context=ros_context, parameter_overrides=[
        Parameter("topics", value=[topic]), Parameter("output", value=str(bag_dir)),
        Parameter("discovery_period_s", value=0.05),
        *(Parameter(k, value=v) for k, v in params.items())])
    source = rclpy.create_node(name, context=ros_context)
    pub = source.create_publisher(Twist, topic, 100)
    executor.add_node(recorder)
    executor.add_node(source)
    spin_until(executor, lambda: topic in recorder.recorded_topics
               and recorder._recorded[topic].get_publisher_count() >= 1
               and pub.get_subscription_count() >= 1, 15.0, f"the recorder to match {topic}")
    return recorder, source, pub


def test_log_times_in_the_file_never_go_backwards_in_a_multi_topic_recording(
        executor, ros_context, tmp_path):
    bag_dir = tmp_path / "order"
    record(executor, ros_context, bag_dir, n_msgs=200, chunk_size=4096)
    (path,) = sorted(bag_dir.glob("*.mcap"))
    times = file_log_times(path)
    assert len(times) == 200 * len(TOPICS)
    backward = sum(1 for a, b in zip(times, times[1:], strict=False) if b < a)
    assert backward == 0


def test_pause_and_resume_lose_nothing_outside_and_record_nothing_inside(executor, ros_context,
                                                                        tmp_path):
    bag_dir = tmp_path / "pause"
    recorder, source, pub = rig(executor, ros_context, bag_dir, "/pause_cmd", "pause_source")
    for i in range(10):
        pub.publish(twist(i))
    spin_until(executor, lambda: recorder.writer.message_count == 10, 10.0, "10 recorded")
    assert call(executor, source, "/recorder/pause").success
    for i in range(10):
        pub.publish(twist(100 + i))
    spin_until(executor, lambda: recorder.dropped_while_paused == 10, 10.0, "10 dropped")
    assert call(executor, source, "/recorder/resume").success
    for i in range(10):
        pub.publish(twist(200 + i))
    spin_until(executor, lambda: recorder.writer.message_count == 20, 10.0, "20 recorded")
    recorder.close()
    assert twist_values(bag_dir, "/pause_cmd") == [*range(10), *range(200, 210)]


def test_start_paused_records_nothing_until_resumed(executor, ros_context, tmp_path):
    bag_dir = tmp_path / "start_paused"
    recorder, source, pub = rig(executor, ros_context, bag_dir, "/sp_cmd", "sp_source",
                                start_paused=True)
    pub.publish(twist(1))
    spin_until(executor, lambda: recorder.dropped_while_paused == 1, 10.0, "1 dropped")
    call(executor, source, "/recorder/resume")
    pub.publish(twist(2))
    spin_until(executor, lambda: recorder.writer.message_count == 1, 10.0, "1 recorded")
    recorder.close()
    assert twist_values(bag_dir, "/sp_cmd") == [2.0]


def test_split_bagfile_starts_a_new_file(executor, ros_context, tmp_path):
    bag_dir = tmp_path / "split"
    recorder, source, pub = rig(executor, ros_context, bag_dir, "/split_cmd", "split_source")
    pub.publish(twist(1))
    spin_until(executor, lambda: recorder.writer.message_count == 1, 10.0, "1 recorded")
    answer = call(executor, source, "/recorder/split_bagfile")
    assert answer.success and answer.message.endswith("split_0.mcap")
    empty = call(executor, source, "/recorder/split_bagfile")
    assert not empty.success and "no message" in empty.message
    pub.publish(twist(2))
    spin_until(executor, lambda: recorder.writer.message_count == 2, 10.0, "2 recorded")
    recorder.close()
    files = sorted(bag_dir.glob("*.mcap"))
    assert [f.name for f in files] == ["split_0.mcap", "split_1.mcap"]
    assert [len(file_log_times(f)) for f in files] == [1, 1]
    assert twist_values(bag_dir, "/split_cmd") == [1.0, 2.0]


def test_regex_filters_select_and_exclude_topics(executor, ros_context, tmp_path):
    import rclpy

    bag_dir = tmp_path / "regex"
    recorder = RecorderNode(context=ros_context, parameter_overrides=[
        Parameter("topics_regex", value="^/rx_.*/traction$"),
        Parameter("exclude_regex", value="rx_b"), Parameter("output", value=str(bag_dir)),
        Parameter("discovery_period_s", value=0.05)])
    source = rclpy.create_node("regex_source", context=ros_context)
    pubs = {t: source.create_publisher(Twist, t, 10)
            for t in ("/rx_a/traction", "/rx_b/traction", "/rx_a/odom")}
    executor.add_node(recorder)
    executor.add_node(source)
    spin_until(executor, lambda: set(pubs) <= {n for n, _ in recorder.get_topic_names_and_types()}
               and pubs["/rx_a/traction"].get_subscription_count() >= 1, 15.0,
               "the graph to show every topic and the recorder to subscribe")
    recorder.discover()  # a poll that saw all three topics
    assert recorder.recorded_topics == ["/rx_a/traction"]
    recorder.close()


def test_an_invalid_regex_fails_at_start_up_and_writes_nothing(ros_context, tmp_path):
    with pytest.raises(ValueError, match=r"^topics_regex '\[' is not a regular expression"):
        RecorderNode(context=ros_context, parameter_overrides=[
            Parameter("topics_regex", value="["),
            Parameter("output", value=str(tmp_path / "never"))])
    assert not (tmp_path / "never").exists()


def test_snapshot_requested_with_snapshot_mode_off_is_refused_and_recording_goes_on(
        executor, ros_context, tmp_path):
    bag_dir = tmp_path / "no_snapshot"
    recorder, source, pub = rig(executor, ros_context, bag_dir, "/ns_cmd", "ns_source")
    answer = call(executor, source, "/recorder/snapshot")
    assert not answer.success and "snapshot mode is off" in answer.message
    assert "\n" not in answer.message
    pub.publish(twist(7))
    spin_until(executor, lambda: recorder.writer.message_count == 1, 10.0, "1 recorded")
    recorder.close()
    assert twist_values(bag_dir, "/ns_cmd") == [7.0]


def _clock(ns):
    return Clock(clock=Time(sec=ns // 10**9, nanosec=ns % 10**9))


def _diag(level):
    return DiagnosticArray(status=[
        DiagnosticStatus(level=bytes([level]), name="omni_vehicle/pod1/traction",
                         message="slip predicted" if level == 2 else "traction OK")])


def test_snapshots_hold_the_window_before_each_error_episode_and_on_request(
        executor, ros_context, tmp_path):
    """Sim time, 10 ms steps: ERROR at 0.60 s and 0.90 s (OK at 0.70 s), a request at 1.20 s."""
    import rclpy

    bag_dir = tmp_path / "snap"
    window_s, period_ns = 0.25, 10_000_000
    recorder = RecorderNode(context=ros_context, parameter_overrides=[
        Parameter("use_sim_time", value=True), Parameter("topics", value=["/snap_cmd"]),
        Parameter("output", value=str(bag_dir)), Parameter("discovery_period_s", value=0.05),
        Parameter("snapshot_duration_s", value=window_s),
        Parameter("snapshot_on_error", value=True)])
    source = rclpy.create_node("snap_source", context=ros_context)
    clock_pub = source.create_publisher(Clock, "/clock", 10)
    cmd_pub = source.create_publisher(Twist, "/snap_cmd", 100)
    diag_pub = source.create_publisher(DiagnosticArray, "/diagnostics", 10)
    executor.add_node(recorder)
    executor.add_node(source)
    start_ns = 10**9

    def ready() -> bool:
        clock_pub.publish(_clock(start_ns))
        return (recorder.get_clock().now().nanoseconds == start_ns
                and all(t in recorder.recorded_topics and recorder._recorded[t]
                        .get_publisher_count() >= 1 for t in ("/snap_cmd", "/diagnostics")))

    spin_until(executor, ready, 15.0, "the recorder to follow /clock and subscribe")
    events = {60: 2, 70: 0, 90: 2}
    for step in range(1, 121):
        now_ns = start_ns + step * period_ns
        clock_pub.publish(_clock(now_ns))
        spin_until(executor, lambda now_ns=now_ns: recorder.get_clock().now().nanoseconds
                   == now_ns, 10.0, f"sim time {now_ns}")
        expected = recorder.messages_taken + 1 + (step in events)
        cmd_pub.publish(twist(step))
        if step in events:
            diag_pub.publish(_diag(events[step]))
        spin_until(executor, lambda e=expected: recorder.messages_taken == e, 10.0,
                   f"step {step} to be taken")
        assert len(recorder.snapshots) == (step >= 60) + (step >= 90)
    answer = call(executor, source, "/recorder/snapshot")
    assert answer.success
    recorder.close()

    files = sorted(bag_dir.glob("*.mcap"))
    assert [f.name for f in files] == ["snap_0.mcap", "snap_1.mcap", "snap_2.mcap"]
    triggers = [start_ns + 60 * period_ns, start_ns + 90 * period_ns,
                start_ns + 120 * period_ns]
    previous_end = 0
    for path, trigger in zip(files, triggers, strict=True):
        times = file_log_times(path)
        assert times == sorted(times)
        assert times[-1] == trigger  # the trigger itself is the last message
        first_allowed = max(trigger - int(window_s * 1e9), previous_end + 1)
        assert first_allowed <= times[0] <= first_allowed + period_ns, (path.name, times[0])
        previous_end = trigger
    with Reader(bag_dir) as reader:  # the snapshots form one bag the independent reader takes
        assert reader.message_count == sum(len(file_log_times(f)) for f in files)
        assert {c.topic for c in reader.connections} == {"/snap_cmd", "/diagnostics"}
