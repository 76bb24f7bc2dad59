"""Replay node: recorded timing at ``rate``, /clock from bag time, QoS, filters, bad bags.

Timing tolerance: each message arrives within 40 ms of its scheduled wall time
(bag offset / rate); the playback timer ticks every 1 ms, the rest is executor and DDS latency
on a loaded 2-core machine (typical errors are 1-3 ms; bench numbers in the final report).
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import time

import pytest
from harness import spin_until

pytest.importorskip("rclpy")

from geometry_msgs.msg import Twist  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from std_msgs.msg import String  # noqa: E402

from omni_vehicle.bag import BagWriter, qos_profile  # noqa: E402
from omni_vehicle.nodes.replay import ReplayNode  # noqa: E402

T0 = 1_700_000_000_000_000_000
TOLERANCE_S = 0.040


def make_bag(bag_dir, n=11, step_s=0.1):
    """/replay_cmd: Twists linear.x = i every ``step_s``; /replay_latched: one latched String;
    /replay_unknown: a type that is not installed."""
    writer = BagWriter(bag_dir)
    writer.add_topic("/replay_cmd", "geometry_msgs/msg/Twist", [qos_profile()])
    writer.add_topic("/replay_latched", "std_msgs/msg/String",
                     [qos_profile(durability="transient_local", depth=1)])
    writer.add_topic("/replay_unknown", "nope_msgs/msg/Unknown", [qos_profile()],
                     type_hash="", definition="int32 x\n")
    writer.write("/replay_latched", serialize_message(String(data="latched")), T0)
    for i in range(n):
        msg = Twist()
        msg.linear.x = float(i)
        writer.write("/replay_cmd", serialize_message(msg), T0 + int(i * step_s * 1e9))
        writer.write("/replay_unknown", b"\x00\x01\x00\x00\x07\x00\x00\x00", T0 + i)
    writer.close()
    return bag_dir


def start_replay(executor, ros_context, bag_dir, **params):
    overrides = [Parameter("bag", value=str(bag_dir))] + [
        Parameter(k, value=v) for k, v in params.items()]
    node = ReplayNode(context=ros_context, parameter_overrides=overrides)
    return node


@pytest.mark.parametrize("rate", [1.0, 2.5])
def test_replay_follows_bag_timing_at_rate(executor, ros_context, tmp_path, rate):
    import rclpy

    bag_dir = make_bag(tmp_path / "bag")
    probe = rclpy.create_node("replay_probe", context=ros_context)
    arrivals: list[tuple[float, float]] = []
    probe.create_subscription(Twist, "/replay_cmd",
                              lambda m: arrivals.append((time.monotonic(), m.linear.x)), 100)
    latched: list[str] = []
    executor.add_node(probe)
    replay = start_replay(executor, ros_context, bag_dir, rate=rate)
    assert replay.skipped_topics == ["/replay_unknown"]
    # Subscribe to the latched topic late: transient local (as recorded) still delivers it.
    probe.create_subscription(
        String, "/replay_latched", lambda m: latched.append(m.data),
        QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    pub = replay.topic_publishers["/replay_cmd"]
    spin_until(executor, lambda: pub.get_subscription_count() >= 1, 10.0, "probe to match")
    executor.add_node(replay)
    spin_until(executor, replay.finished, 10.0, "the replay to finish")
    spin_until(executor, lambda: len(arrivals) == 11 and latched, 5.0, "all messages")
    assert [x for _, x in arrivals] == [float(i) for i in range(11)]
    assert latched == ["latched"]
    start = replay.playback_start_ns * 1e-9
    errors = [abs((t - start) - i * 0.1 / rate) for i, (t, _) in enumerate(arrivals)]
    print(f"rate {rate}: median timing error {statistics.median(errors) * 1e3:.2f} ms, "
          f"max {max(errors) * 1e3:.2f} ms")
    assert max(errors) < TOLERANCE_S


def test_replay_publishes_clock_offset_filter_and_loop(executor, ros_context, tmp_path):
    import rclpy

    bag_dir = make_bag(tmp_path / "bag", n=6, step_s=0.02)
    probe = rclpy.create_node("clock_probe", context=ros_context)
    clocks: list[int] = []
    got: list[float] = []
    probe.create_subscription(
        Clock, "/clock", lambda m: clocks.append(m.clock.sec * 10**9 + m.clock.nanosec), 100)
    probe.create_subscription(Twist, "/replay_cmd", lambda m: got.append(m.linear.x), 100)
    executor.add_node(probe)
    replay = start_replay(executor, ros_context, bag_dir, publish_clock=True, loop=True,
                          start_offset_s=0.05, topics=["/replay_cmd"])
    pub = replay.topic_publishers["/replay_cmd"]
    spin_until(executor, lambda: pub.get_subscription_count() >= 1
               and replay._clock_pub.get_subscription_count() >= 1, 10.0, "probe to match")
    executor.add_node(replay)
    spin_until(executor, lambda: len(got) >= 9, 10.0, "three loops")
    assert list(replay.topic_publishers) == ["/replay_cmd"]
    assert got[:9] == [3.0, 4.0, 5.0] * 3  # offset 0.05 s skips messages 0..2, then loops
    assert not replay.finished.done()
    assert clocks and all(T0 + 50_000_000 <= c <= T0 + 200_000_000 for c in clocks)


@pytest.mark.parametrize("content", ["missing", "random", "truncated"])
def test_bad_bag_is_one_error_line_and_exit_2(tmp_path, content):
    path = tmp_path / "bad.mcap"
    if content == "random":
        path.write_bytes(bytes(range(256)) * 8)
    elif content == "truncated":
        make_bag(tmp_path / "good")
        path.write_bytes((tmp_path / "good" / "good_0.mcap").read_bytes()[:20])
    result = subprocess.run(
        [sys.executable, "-m", "omni_vehicle.nodes.replay", "--ros-args", "-p", f"bag:={path}"],
        capture_output=True, text=True, timeout=60, stdin=subprocess.DEVNULL)
    assert result.returncode == 2, result.stderr
    assert "Traceback" not in result.stderr
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("replay: error: "), result.stderr


def test_replay_remaps_like_any_node(executor, ros_context, tmp_path):
    import rclpy

    bag_dir = make_bag(tmp_path / "bag", n=3, step_s=0.01)
    probe = rclpy.create_node("remap_probe", context=ros_context)
    got: list[float] = []
    probe.create_subscription(Twist, "/remapped_cmd", lambda m: got.append(m.linear.x), 10)
    executor.add_node(probe)
    replay = ReplayNode(context=ros_context, cli_args=["--ros-args", "-r",
                                                      "/replay_cmd:=/remapped_cmd"],
                        parameter_overrides=[Parameter("bag", value=str(bag_dir)),
                                             Parameter("topics", value=["replay_cmd"])])
    pub = replay.topic_publishers["/replay_cmd"]
    assert pub.topic_name == "/remapped_cmd"
    spin_until(executor, lambda: pub.get_subscription_count() >= 1, 10.0, "probe to match")
    executor.add_node(replay)
    spin_until(executor, lambda: len(got) == 3, 10.0, "three messages on the remapped topic")
    assert got == [0.0, 1.0, 2.0]
