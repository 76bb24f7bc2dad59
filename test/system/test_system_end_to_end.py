"""End to end across processes: plant, kinematics, recorder and the scenario, one process each.

The plant runs in lockstep (``lockstep:=true``, ``publish_clock:=true``) paced at real time
(``real_time_factor:=1.0``); the others follow on sim time. Why lockstep: every period's
setpoints are computed for that period's steering angles, whatever the load on the (shared)
CPU. Why real time and not as fast as possible: across processes the lockstep loop couples only
the plant and the kinematics node; the scenario process is outside it. As fast as possible the
sim clock ran at ~7x real time here, the maneuver's sim-time timer fell behind the /clock (249
cmd_vel for 797 periods), the kinematics node timed the commands out (``cmd_vel_timeout_s`` is
sim time) and the vehicle moved 2 mm instead of following the manoeuvre. At real time a few
seconds of manoeuvre take a few seconds of wall time. The manoeuvre process must exit 0 on its
own, every other process exit 0 on SIGINT, the bag hold every topic of the suite, and
``omni-vehicle report`` turn that bag into the figures and ``summary.json``.
"""

from __future__ import annotations

import json
import subprocess

import numpy as np
import pytest
from harness import REPO, cli_command
from system_support import SUITE_TOPICS, Probe, Suite, node_command, write_short_scenario

from omni_vehicle.bag import BagReader
from omni_vehicle.ros.conversions import odometry_to_arrays

pytestmark = pytest.mark.slow  # several node processes each

NS = "/sys_e2e"


def _absolute(topic: str) -> str:
    return topic if topic.startswith("/") else f"{NS}/{topic}"


def test_suite_in_four_processes_completes_the_manoeuvre_into_a_complete_bag_and_report(
    executor, ros_context, tmp_path
):
    from geometry_msgs.msg import Twist
    from nav_msgs.msg import Odometry
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState

    scenario = write_short_scenario(tmp_path / "scenario.yaml", segment_s=1.0)
    bag_dir = tmp_path / "bag"
    probe = Probe(executor, ros_context, NS)
    # Placeholders (never used) for the kinematics node's topics, so that the recorder
    # subscribes to them before the kinematics node exists and catches its first messages.
    probe.publisher(JointState, "pod_setpoints")
    probe.publisher(Twist, "cmd_vel_limited")
    probe.publisher(Odometry, "wheel_odom")
    with Suite(tmp_path) as suite:
        recorder = suite.start("recorder", node_command(
            "recorder", NS, use_sim_time=True, output=bag_dir, topics=list(SUITE_TOPICS),
            discovery_period_s=0.05))
        maneuver = suite.start("maneuver", node_command(
            "maneuver", NS, use_sim_time=True, scenario_file=scenario, start_delay_s=1.0,
            hold_s=0.5, wait_for_subscribers=2))  # the recorder and the kinematics node
        suite.start("plant", node_command(
            "plant", NS, publish_clock=True, lockstep=True, real_time_factor=1.0,
            publish_rate_hz=100.0))
        # In lockstep the plant holds at its first period until the kinematics node answers:
        # nothing moves before the recorder records every topic.
        probe.spin_until(
            lambda: all(f"recording {_absolute(t)} " in recorder.output() for t in SUITE_TOPICS),
            90.0, "the recorder to subscribe to every topic", suite)
        suite.start("kinematics", node_command(
            "kinematics", NS, use_sim_time=True, rate_hz=100.0))
        probe.spin_until(lambda: not maneuver.alive(), 120.0, "the manoeuvre to complete",
                         suite=None)
        maneuver_status = suite.stop("maneuver")
        assert maneuver_status == 0, suite.logs()
        suite.check_alive()
        logs = suite.logs()
        statuses = suite.stop_all()
    assert statuses == {"recorder": 0, "plant": 0, "kinematics": 0}, logs
    assert "Traceback" not in logs

    reader = BagReader(bag_dir)
    assert reader.complete
    recorded = {name: info.count for name, info in reader.topics.items()}
    for topic in SUITE_TOPICS:
        assert recorded.get(_absolute(topic), 0) > 0, (topic, recorded)
    # The bag covers the manoeuvre: start delay 1 s + 4 s + hold 0.5 s of sim time at 100 Hz.
    assert recorded[_absolute("joint_states")] >= 500
    odom = [deserialize_message(m.data, reader_type("nav_msgs/msg/Odometry"))
            for m in reader.messages([_absolute("odom")])]
    start, end = odometry_to_arrays(odom[0])[0], odometry_to_arrays(odom[-1])[0]
    # +y then +x at 0.3 m/s for about a second each (blends included), then a rotation.
    assert end[1] - start[1] > 0.15 and end[0] - start[0] > 0.15, (start, end)
    assert end[2] - start[2] > 0.05
    assert np.all(np.isfinite(end))

    report_dir = tmp_path / "report"
    result = subprocess.run(cli_command("report", str(bag_dir), "--out", str(report_dir)),
                            capture_output=True, text=True, timeout=180, cwd=REPO)
    assert result.returncode == 0, result.stdout + result.stderr
    figures = sorted(p.name[:5] for p in report_dir.glob("fig*.png"))
    assert figures == [f"fig{k}" for k in range(14, 23)], result.stdout + result.stderr
    summary = json.loads((report_dir / "summary.json").read_text())
    assert summary["motors"], summary


def reader_type(name: str):
    """The message class of ``pkg/msg/Type``."""
    from omni_vehicle.ros.msgtypes import import_message_type

    return import_message_type(name)


def test_recorder_on_sim_time_subscribes_while_the_clock_stands_still(
    executor, ros_context, tmp_path
):
    """A recorder started with use_sim_time before the plant (no /clock yet, or a paused one)
    must still discover topics, as ``ros2 bag record --use-sim-time`` does: otherwise whatever
    is published before the clock moves is lost, and a lockstep plant waiting for its first
    setpoints is never recorded."""
    from std_msgs.msg import String

    ns = "/sys_rec_simtime"
    probe = Probe(executor, ros_context, ns)
    probe.publisher(String, "first")
    with Suite(tmp_path) as suite:
        recorder = suite.start("recorder", node_command(
            "recorder", ns, use_sim_time=True, output=tmp_path / "bag",
            topics=["first", "late"], discovery_period_s=0.05))
        # "first" exists before the recorder: its constructor finds it (or, if DDS discovery
        # was not complete yet, its discovery timer must). "late" appears afterwards.
        probe.spin_until(lambda: f"recording {ns}/first " in recorder.output(), 60.0,
                         "the recorder to subscribe to a topic published before it started",
                         suite)
        pub = probe.publisher(String, "late")
        probe.spin_until(lambda: f"recording {ns}/late " in recorder.output(), 10.0,
                         "the recorder to subscribe to a topic that appeared after its start "
                         "while no /clock was published", suite)
        probe.spin_until(lambda: pub.get_subscription_count() > 0, 10.0, "a match", suite)
        statuses = suite.stop_all()
    assert statuses == {"recorder": 0}
