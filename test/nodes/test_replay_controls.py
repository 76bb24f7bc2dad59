"""Replay controls the way ``ros2 bag play`` users work: wait for subscribers, delay, pause,
resume, play_next, seek, run-time rate, playback end, QoS overrides, and their bad input.

The bags are written the way rosbag2 writes a ``std_msgs/String`` talker bag (read back here
with rosbags, the independent reader, before they are played). Nothing sleeps: the tests spin
until a service answers, a message arrives or the replay finishes, with deadlines.
"""

from __future__ import annotations

import io
import os
import subprocess
import sys
import time

import pytest
from harness import NodeProcess, spin_for, spin_until

pytest.importorskip("rclpy")

from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import ReliabilityPolicy  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402
from rosbags.rosbag2 import Reader  # noqa: E402
from std_msgs.msg import String  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from omni_vehicle.bag import BagWriter, qos_profile  # noqa: E402
from omni_vehicle.nodes.replay import ReplayNode  # noqa: E402

T0 = 1_700_000_000_000_000_000
STEP_NS = 50_000_000


def talker_bag(bag_dir, topic, n=10, step_ns=STEP_NS):
    """``n`` Strings "Hello World: i" on ``topic`` every ``step_ns`` (rosbag2's talker bag)."""
    with BagWriter(bag_dir) as writer:
        writer.add_topic(topic, "std_msgs/msg/String", [qos_profile()])
        for i in range(n):
            writer.write(topic, serialize_message(String(data=f"Hello World: {i}")),
                         T0 + i * step_ns)
    with Reader(bag_dir) as reader:  # the independent reader accepts it
        assert reader.message_count == n and [c.topic for c in reader.connections] == [topic]
    return bag_dir


def replay_node(ros_context, bag_dir, **params):
    overrides = [Parameter("bag", value=str(bag_dir))] + [
        Parameter(k, value=v) for k, v in params.items()]
    return ReplayNode(context=ros_context, parameter_overrides=overrides)


def probe(ros_context, topic, name):
    import rclpy

    node = rclpy.create_node(name, context=ros_context)
    got: list[int] = []
    node.create_subscription(String, topic, lambda m: got.append(int(m.data.split(": ")[1])),
                             100)
    return node, got


def call(executor, client_node, service, timeout_s=10.0):
    client = client_node.create_client(Trigger, service)
    spin_until(executor, client.service_is_ready, timeout_s, f"{service} to be available")
    future = client.call_async(Trigger.Request())
    spin_until(executor, future, timeout_s, f"{service} to answer")
    return future.result()


def test_wait_for_subscribers_delivers_every_message_to_a_subscriber_started_just_before(
        executor, ros_context, tmp_path):
    bag = talker_bag(tmp_path / "talker", "/wfs_chatter")
    node, got = probe(ros_context, "/wfs_chatter", "wfs_probe")
    executor.add_node(node)
    replay = replay_node(ros_context, bag, wait_for_subscribers=1, delay_s=0.05)
    executor.add_node(replay)  # at once: no waiting for discovery in the test
    spin_until(executor, replay.finished, 15.0, "the replay to finish")
    spin_until(executor, lambda: len(got) == 10, 5.0, "all ten messages")
    assert got == list(range(10)) and replay.error is None


def test_replay_process_waits_for_a_subscriber_started_just_before(executor, ros_context,
                                                                  tmp_path):
    bag = talker_bag(tmp_path / "talker", "/wfs_proc_chatter")
    node, got = probe(ros_context, "/wfs_proc_chatter", "wfs_proc_probe")
    executor.add_node(node)
    argv = [sys.executable, "-m", "omni_vehicle.nodes.replay", "--ros-args", "-p",
            f"bag:={bag}", "-p", "wait_for_subscribers:=1"]
    with NodeProcess(argv, tmp_path / "replay.log") as replay:
        spin_until(executor, lambda: len(got) == 10 or not replay.alive(), 60.0,
                   "the replay process to play or exit")
        spin_until(executor, lambda: len(got) == 10, 5.0, "all ten messages")
        assert replay.proc.wait(timeout=30.0) == 0, replay.output()
    assert got == list(range(10))


def test_wait_for_subscribers_times_out_naming_the_unmatched_topics(executor, ros_context,
                                                                    tmp_path):
    bag = talker_bag(tmp_path / "talker", "/wfs_nobody_listens", n=2)
    replay = replay_node(ros_context, bag, wait_for_subscribers=1,
                         wait_for_subscribers_timeout_s=0.3)
    executor.add_node(replay)
    spin_until(executor, replay.finished, 10.0, "the wait to time out")
    assert replay.published == 0
    assert "/wfs_nobody_listens" in replay.error and "nothing played" in replay.error


def test_replay_process_whose_subscribers_never_come_exits_1_naming_the_topic(tmp_path):
    bag = talker_bag(tmp_path / "talker", "/wfs_proc_nobody", n=2)
    result = subprocess.run(
        [sys.executable, "-m", "omni_vehicle.nodes.replay", "--ros-args", "-p", f"bag:={bag}",
         "-p", "wait_for_subscribers:=1", "-p", "wait_for_subscribers_timeout_s:=0.5"],
        capture_output=True, text=True, timeout=60, stdin=subprocess.DEVNULL)
    assert result.returncode == 1, result.stderr
    errors = [line for line in (result.stdout + result.stderr).splitlines() if "ERROR" in line]
    assert len(errors) == 1 and "/wfs_proc_nobody" in errors[0], result.stderr


def test_pause_resume_and_play_next(executor, ros_context, tmp_path):
    bag = talker_bag(tmp_path / "talker", "/ctl_chatter", n=20, step_ns=20_000_000)
    node, got = probe(ros_context, "/ctl_chatter", "ctl_probe")
    executor.add_node(node)
    replay = replay_node(ros_context, bag, wait_for_subscribers=1)
    executor.add_node(replay)
    spin_until(executor, lambda: len(got) >= 3, 15.0, "playback to start")
    assert call(executor, node, "/replay/pause").success
    paused_at = replay.published
    spin_for(executor, 0.3)  # 15 messages would be due in this time
    assert replay.published == paused_at  # stopped at once: no tick published after the call
    spin_until(executor, lambda: len(got) == paused_at, 5.0, "the messages sent before pause")
    assert not call(executor, node, "/replay/pause").success  # already paused
    answer = call(executor, node, "/replay/play_next")
    assert answer.success and replay.published == paused_at + 1
    spin_until(executor, lambda: len(got) == paused_at + 1, 5.0, "exactly one more message")
    spin_for(executor, 0.1)
    assert got == list(range(paused_at + 1))
    assert call(executor, node, "/replay/toggle_paused").message == "resumed"
    assert not call(executor, node, "/replay/play_next").success  # only while paused
    spin_until(executor, replay.finished, 15.0, "the replay to finish")
    spin_until(executor, lambda: len(got) == 20, 5.0, "all messages")
    assert got == list(range(20))  # resume continued from the same message: no gap, no repeat


def test_seek_lands_on_the_first_message_at_or_after_the_time(executor, ros_context, tmp_path):
    bag = talker_bag(tmp_path / "talker", "/seek_chatter", n=10)
    node, got = probe(ros_context, "/seek_chatter", "seek_probe")
    executor.add_node(node)
    replay = replay_node(ros_context, bag, start_paused=True, wait_for_subscribers=1)
    executor.add_node(replay)
    spin_until(executor, lambda: replay._ready_at_ns is not None, 10.0, "the subscriber")
    result = replay.set_parameters([Parameter("seek_s", value=0.12)])[0]
    assert result.successful
    assert replay.play_next()  # 0.12 s: message 3 (0.15 s) is the first at or after it
    result = replay.set_parameters([Parameter("seek_s", value=0.15)])[0]
    assert result.successful and replay.play_next()  # exactly at a message: that one
    beyond = replay.set_parameters([Parameter("seek_s", value=2.0)])[0]
    assert not beyond.successful and "beyond the last message" in beyond.reason
    assert "\n" not in beyond.reason
    assert replay.get_parameter("seek_s").value == 0.15  # refused: unchanged
    assert replay.play_next()  # the node keeps playing from where it was
    spin_until(executor, lambda: len(got) == 3, 5.0, "three messages")
    assert got == [3, 3, 4]


def test_rate_changes_at_run_time_from_that_point_on(executor, ros_context, tmp_path):
    bag = talker_bag(tmp_path / "talker", "/rate_chatter", n=5, step_ns=1_000_000_000)
    replay = replay_node(ros_context, bag, rate=1.0)
    executor.add_node(replay)
    spin_until(executor, lambda: replay.published >= 1, 10.0, "the first message")
    now = replay._pacing_now_ns()
    before = replay.bag_time_ns(now)
    assert replay.set_parameters([Parameter("rate", value=4.0)])[0].successful
    changed = replay._pacing_now_ns()
    assert replay.playback.clock.rate == 4.0
    # continuous at the change (somewhere in [now, changed]), four times as fast after it
    assert changed - now <= replay.bag_time_ns(changed) - before <= 4 * (changed - now)
    assert replay.bag_time_ns(changed + 10_000_000) - replay.bag_time_ns(changed) == 40_000_000
    assert not replay.set_parameters([Parameter("rate", value=0.0)])[0].successful
    assert replay.playback.clock.rate == 4.0


@pytest.mark.parametrize("param, value, expected", [
    ("playback_duration_s", 0.1, 3),  # bag start .. +0.1 s: messages 0, 1, 2
    ("playback_until_s", (T0 + 4 * STEP_NS) * 1e-9, 5),
])
def test_playback_ends_at_duration_or_until(executor, ros_context, tmp_path, param, value,
                                            expected):
    bag = talker_bag(tmp_path / "talker", "/end_chatter", n=10)
    replay = replay_node(ros_context, bag, **{param: value})
    executor.add_node(replay)
    spin_until(executor, replay.finished, 10.0, "the replay to finish")
    assert replay.published == expected


def test_qos_overrides_replace_the_recorded_offer(ros_context, tmp_path):
    bag = talker_bag(tmp_path / "talker", "/qos_chatter", n=1)
    overrides = tmp_path / "overrides.yaml"
    overrides.write_text("/qos_chatter:\n  reliability: best_effort\n  depth: 3\n")
    replay = replay_node(ros_context, bag, qos_profile_overrides_path=str(overrides))
    try:
        qos = replay.topic_publishers["/qos_chatter"].qos_profile
        assert qos.reliability == ReliabilityPolicy.BEST_EFFORT and qos.depth == 3
    finally:
        replay.destroy_node()


def test_a_malformed_overrides_file_is_one_error_line_and_exit_2(tmp_path):
    bag = talker_bag(tmp_path / "talker", "/qos_chatter", n=1)
    overrides = tmp_path / "overrides.yaml"
    overrides.write_text("/qos_chatter:\n  reliability: mostly\n")
    result = subprocess.run(
        [sys.executable, "-m", "omni_vehicle.nodes.replay", "--ros-args", "-p", f"bag:={bag}",
         "-p", f"qos_profile_overrides_path:={overrides}"],
        capture_output=True, text=True, timeout=60, stdin=subprocess.DEVNULL)
    assert result.returncode == 2, result.stderr
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "reliability must be one of" in lines[0], result.stderr


def test_keyboard_right_arrow_steps_up_raises_the_rate_and_space_resumes(executor, ros_context,
                                                                         tmp_path):
    bag = talker_bag(tmp_path / "talker", "/kb_chatter", n=5, step_ns=1_000_000_000)
    master, terminal = os.openpty()  # a terminal the test types into
    out = io.StringIO()
    replay = replay_node(ros_context, bag, start_paused=True)
    try:
        assert replay.enable_keyboard(terminal, out=out)
        executor.add_node(replay)
        os.write(master, b"\x1b[C")  # right arrow: the next message
        spin_until(executor, lambda: replay.published == 1, 10.0, "one message")
        os.write(master, b"\x1b[A")  # up: 10 % faster
        spin_until(executor, lambda: replay.playback.clock.rate != 1.0, 10.0, "a rate change")
        assert replay.playback.clock.rate == pytest.approx(1.1)
        assert replay.get_parameter("rate").value == pytest.approx(1.1)
        os.write(master, b" ")  # space: resume
        spin_until(executor, lambda: not replay.playback.clock.paused, 10.0, "resume")
        assert replay.published == 1
        status = out.getvalue().split("\n", 1)[1]  # after the one help line
        assert "\n" not in status and "\r[paused ] bag time" in status and "1/5" in status
    finally:
        executor.remove_node(replay)
        replay.destroy_node()
        os.close(master)
        os.close(terminal)


def test_following_sim_time_without_any_clock_stops_at_its_deadline(executor, ros_context,
                                                                     tmp_path):
    """use_sim_time, no publish_clock, and no /clock at all: the ticks never run, so a steady
    watchdog ends the wait after wait_for_clock_timeout_s with an error saying why."""
    # /clock remapped to a topic of this process: other sessions on the host publish /clock.
    remap = ["--ros-args", "-r", f"/clock:=/replay_no_clock_{os.getpid()}"]
    replay = ReplayNode(context=ros_context, cli_args=remap, parameter_overrides=[
        Parameter("bag", value=str(talker_bag(tmp_path / "bag", "/no_clock_chatter"))),
        Parameter("use_sim_time", value=True), Parameter("wait_for_clock_timeout_s", value=1.0)])
    assert replay.config.follow_sim_time
    executor.add_node(replay)
    start = time.monotonic()
    executor.spin_until_future_complete(replay.finished, timeout_sec=15.0)
    assert replay.finished.done(), "the replay waited past its /clock deadline"
    assert time.monotonic() - start >= 1.0
    assert replay.published == 0 and "no /clock" in replay.error
    assert "wait_for_clock_timeout_s" in replay.error
