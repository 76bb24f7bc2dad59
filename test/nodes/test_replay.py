"""Replay node: recorded timing at ``rate``, /clock from bag time, QoS, filters, bad bags.

Wall-time tolerance: no message is ever early (it goes out at the first 1 ms tick at which its
scheduled wall time, bag offset / rate, has come), the median lateness is below 10 ms and the
largest below 0.5 s. Typical lateness is 1-5 ms (tick period, executor and DDS latency); the
largest only bounds a process descheduled on a loaded 2-core machine (measured: 172 ms once at
load 5; 40 ms bounds flaked there), since nothing on a shared machine bounds that tighter.
Following sim time the replay is exact: a message goes out at the first /clock at which it is
due (tested /clock step by step).
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import time

import pytest
from harness import spin_for, spin_until

pytest.importorskip("rclpy")

from builtin_interfaces.msg import Time as TimeMsg  # noqa: E402
from geometry_msgs.msg import Twist  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from std_msgs.msg import String  # noqa: E402

from omni_vehicle.bag import BagWriter, qos_profile  # noqa: E402
from omni_vehicle.nodes.replay import ReplayNode  # noqa: E402

T0 = 1_700_000_000_000_000_000
# /clock is remapped to a name of this process's own: other sessions' simulations on the same
# host and domain publish /clock too (seen: a lockstep plant's 6.84 s reaching the probe).
CLOCK_TOPIC = f"/replay_test_clock_{os.getpid()}"
CLOCK_REMAP = ["--ros-args", "-r", f"/clock:={CLOCK_TOPIC}"]
MEDIAN_LATENESS_S = 0.010
MAX_LATENESS_S = 0.5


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


def start_replay(executor, ros_context, bag_dir, cli_args=None, **params):
    overrides = [Parameter("bag", value=str(bag_dir))] + [
        Parameter(k, value=v) for k, v in params.items()]
    node = ReplayNode(context=ros_context, cli_args=cli_args, parameter_overrides=overrides)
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
    lateness = [(t - start) - i * 0.1 / rate for i, (t, _) in enumerate(arrivals)]
    print(f"rate {rate}: median lateness {statistics.median(lateness) * 1e3:.2f} ms, "
          f"max {max(lateness) * 1e3:.2f} ms")
    assert min(lateness) >= -1e-6, lateness  # never early (1 us: float rounding of the times)
    assert statistics.median(lateness) < MEDIAN_LATENESS_S, lateness
    assert max(lateness) < MAX_LATENESS_S, lateness


def test_replay_publishes_clock_offset_filter_and_loop(executor, ros_context, tmp_path):
    import rclpy

    bag_dir = make_bag(tmp_path / "bag", n=6, step_s=0.02)
    probe = rclpy.create_node("clock_probe", context=ros_context)
    clocks: list[int] = []
    got: list[float] = []
    probe.create_subscription(
        Clock, CLOCK_TOPIC, lambda m: clocks.append(m.clock.sec * 10**9 + m.clock.nanosec), 100)
    probe.create_subscription(Twist, "/replay_cmd", lambda m: got.append(m.linear.x), 100)
    executor.add_node(probe)
    replay = start_replay(executor, ros_context, bag_dir, cli_args=CLOCK_REMAP,
                          publish_clock=True, loop=True, start_offset_s=0.05,
                          topics=["/replay_cmd"])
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


def test_replay_follows_sim_time_from_the_first_clock_at_rate(executor, ros_context, tmp_path):
    """use_sim_time without publish_clock: paced by /clock, playback time 0 = first clock > 0."""
    import rclpy

    bag_dir = make_bag(tmp_path / "bag", n=6, step_s=0.1)
    source = rclpy.create_node("sim_clock_source", context=ros_context)
    clock_pub = source.create_publisher(Clock, CLOCK_TOPIC, 10)
    got: list[float] = []
    source.create_subscription(Twist, "/replay_cmd", lambda m: got.append(m.linear.x), 100)
    replay = ReplayNode(context=ros_context, cli_args=CLOCK_REMAP,
                        parameter_overrides=[Parameter("bag", value=str(bag_dir)),
                                             Parameter("topics", value=["/replay_cmd"]),
                                             Parameter("use_sim_time", value=True),
                                             Parameter("rate", value=2.0)])
    assert replay.config.follow_sim_time and replay._clock_pub is None
    pub = replay.topic_publishers["/replay_cmd"]
    executor.add_node(source)
    spin_until(executor, lambda: pub.get_subscription_count() >= 1
               and clock_pub.get_subscription_count() >= 1, 10.0, "replay and probe to match")
    executor.add_node(replay)
    spin_for(executor, 0.2)  # wall time passes, the graph clock does not: nothing is played
    assert replay.published == 0 and replay.playback_start_ns is None

    start_ns = 5_000_000_000  # the first /clock: playback time 0
    for step in range(31):  # 5.00 s .. 5.30 s of sim time in 10 ms steps
        now_ns = start_ns + step * 10_000_000
        clock_pub.publish(Clock(clock=TimeMsg(sec=now_ns // 10**9, nanosec=now_ns % 10**9)))
        # message i (bag offset i * 0.1 s) is due at sim time start + i * 0.1 s / rate
        due = sum(1 for i in range(6) if i * 50_000_000 <= now_ns - start_ns)
        spin_until(executor, lambda due=due: replay.published == due, 10.0,
                   f"{due} messages played at sim time {now_ns * 1e-9:.2f} s")
    assert replay.playback_start_ns == start_ns
    assert replay.finished.done()
    spin_until(executor, lambda: len(got) == 6, 5.0, "the probe to receive all messages")
    assert got == [float(i) for i in range(6)]


def test_replay_with_publish_clock_keeps_wall_pacing_under_use_sim_time(ros_context, tmp_path):
    bag_dir = make_bag(tmp_path / "bag", n=2)
    replay = ReplayNode(context=ros_context, parameter_overrides=[
        Parameter("bag", value=str(bag_dir)), Parameter("use_sim_time", value=True),
        Parameter("publish_clock", value=True)])
    try:
        assert not replay.config.follow_sim_time and replay._clock_pub is not None
    finally:
        replay.destroy_node()
