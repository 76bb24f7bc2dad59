"""Faults across processes: the recorder SIGKILLed, the kinematics killed, the plant restarted.

Plant (real time, wall clock), kinematics and recorder each run as ``omni-vehicle <node>`` in
their own process; the test process is the operator: it publishes ``cmd_vel`` from a timer and
watches ``odom`` and ``/diagnostics``. test/nodes/test_recorder_process.py covers the recorder
killed alone; here it is killed while the whole suite feeds it, and the recovered bag must hold
every topic up to the last flush.
"""

from __future__ import annotations

import signal
import subprocess

import numpy as np
import pytest
from geometry_msgs.msg import Twist
from harness import REPO, cli_command
from nav_msgs.msg import Odometry
from system_support import Probe, Suite, node_command, odom_speed

from omni_vehicle.bag import BagError, BagReader

pytestmark = pytest.mark.slow  # several node processes each

#: Forward at 0.2 m/s: small enough for the default acceleration limits to reach in 0.2 s.
FORWARD = 0.2


class Operator(Probe):
    """The probe plus a 50 Hz ``cmd_vel`` timer; ``linear.z`` carries a running index."""

    def __init__(self, executor, ros_context, namespace: str):
        super().__init__(executor, ros_context, namespace, name="operator")
        self.cmd_pub = self.publisher(Twist, "cmd_vel", 100)
        self.odom = self.listen(Odometry, "odom")
        self.speed = FORWARD
        self.sent = 0
        self.node.create_timer(0.02, self._send)

    def _send(self) -> None:
        msg = Twist()
        msg.linear.x = float(self.speed)
        msg.linear.z = float(self.sent)  # ignored by the planar kinematics; numbers the commands
        self.cmd_pub.publish(msg)
        self.sent += 1

    def moving(self, above: float = 0.8 * FORWARD) -> bool:
        return bool(self.odom) and odom_speed(self.odom[-1]) > above

    def stopped(self, below: float = 0.005) -> bool:
        return bool(self.odom) and odom_speed(self.odom[-1]) < below


def _readable(bag_dir, every_topic: list[str] | None = None) -> int:
    """Messages readable now from a bag being written (0 if ``every_topic`` is not all there)."""
    try:
        reader = BagReader(bag_dir)
    except BagError:
        return 0
    if every_topic and any(reader.topics.get(t) is None or reader.topics[t].count == 0
                           for t in every_topic):
        return 0
    return reader.message_count


def test_recorder_sigkilled_in_the_suite_recovers_every_topic_up_to_the_last_flush(
    executor, ros_context, tmp_path
):
    ns = "/sys_rec_kill"
    topics = ["cmd_vel", "cmd_vel_limited", "pod_setpoints", "joint_states", "odom"]
    bag_dir = tmp_path / "bag"
    op = Operator(executor, ros_context, ns)
    with Suite(tmp_path) as suite:
        suite.start("plant", node_command("plant", ns, real_time_factor=1.0))
        suite.start("kinematics", node_command("kinematics", ns))
        recorder = suite.start("recorder", node_command(
            "recorder", ns, output=bag_dir, topics=topics, flush_period_s=0.2,
            discovery_period_s=0.05))
        op.spin_until(op.moving, 90.0, "the vehicle driving forward", suite)
        op.spin_until(
            lambda: all(f"recording {ns}/{t} " in recorder.output() for t in topics),
            30.0, "the recorder to record every topic", suite)
        op.spin_until(lambda: _readable(bag_dir, [f"{ns}/{t}" for t in topics]) > 300, 30.0,
                      "300 messages and every topic flushed", suite)
        flushed = _readable(bag_dir)  # on disk for certain: read back before the kill
        suite.stop("recorder", signal.SIGKILL)
        logs = suite.logs()
        statuses = suite.stop_all()
    assert statuses == {"plant": 0, "kinematics": 0}, logs

    assert not BagReader(bag_dir).complete
    result = subprocess.run(cli_command("bag", "recover", str(bag_dir)), capture_output=True,
                            text=True, timeout=60, cwd=REPO)
    assert result.returncode == 0, result.stderr
    reader = BagReader(bag_dir)
    assert reader.complete and (bag_dir / "metadata.yaml").is_file()
    assert reader.message_count >= flushed
    counts = {name: info.count for name, info in reader.topics.items()}
    assert all(counts.get(f"{ns}/{t}", 0) > 0 for t in topics), counts
    # Nothing is missing inside what was recovered: the numbered commands form one unbroken run
    # (the first ones may predate the recorder's subscription), and log times never go back.
    from rclpy.serialization import deserialize_message

    index = [int(deserialize_message(m.data, Twist).linear.z)
             for m in reader.messages([f"{ns}/cmd_vel"])]
    assert index == list(range(index[0], index[0] + len(index)))
    times = [m.log_time_ns for m in reader.messages()]
    assert times == sorted(times)
    info = subprocess.run(cli_command("bag", "info", str(bag_dir)), capture_output=True,
                          text=True, timeout=60, cwd=REPO)
    assert info.returncode == 0 and f"{ns}/odom" in info.stdout, info.stdout + info.stderr


def test_kinematics_killed_brakes_the_plant_with_a_warning_and_a_new_one_takes_over(
    executor, ros_context, tmp_path
):
    from diagnostic_msgs.msg import DiagnosticArray

    from omni_vehicle.interfaces import VEHICLE_STATUS_NAME
    from omni_vehicle.ros.diagnostics import WARN, status_level

    ns = "/sys_kin_kill"
    op = Operator(executor, ros_context, ns)
    diagnostics = op.listen(DiagnosticArray, "/diagnostics")
    with Suite(tmp_path) as suite:
        plant = suite.start("plant", node_command("plant", ns, real_time_factor=1.0,
                                                  setpoint_timeout_s=0.5))
        suite.start("kinematics", node_command("kinematics", ns))
        op.spin_until(op.moving, 90.0, "the vehicle driving forward", suite)
        plant_pid = plant.proc.pid

        before_kill = len(plant.output())
        suite.stop("kinematics", signal.SIGKILL)
        op.spin_until(op.stopped, 30.0, "the plant braking the vehicle to rest", suite)

        def brake_lines() -> list[str]:
            return [ln for ln in plant.output()[before_kill:].splitlines() if "brake" in ln]

        op.spin_until(brake_lines, 10.0, "the plant's brake warning after the kill", suite)
        assert brake_lines()[0].startswith("[WARN]"), brake_lines()

        def braking_status() -> bool:
            return any(s.name == VEHICLE_STATUS_NAME and status_level(s) == WARN
                       and "braking" in s.message
                       for a in diagnostics[-5:] for s in a.status)

        op.spin_until(braking_status, 10.0, "a WARN braking status in /diagnostics", suite)

        suite.start("kinematics", node_command("kinematics", ns))
        op.spin_until(op.moving, 90.0, "the vehicle driving again under the new kinematics",
                      suite)
        assert plant.alive() and plant.proc.pid == plant_pid  # the same plant throughout
        logs = suite.logs()
        statuses = suite.stop_all()
    assert statuses == {"plant": 0, "kinematics": 0}, logs
    assert "Traceback" not in logs


def test_plant_restarted_kinematics_waits_for_joint_states_says_so_and_resumes(
    executor, ros_context, tmp_path
):
    from diagnostic_msgs.msg import DiagnosticArray

    from omni_vehicle.nodes.kinematics import STATUS_NAME

    ns = "/sys_plant_restart"
    op = Operator(executor, ros_context, ns)
    diagnostics = op.listen(DiagnosticArray, "/diagnostics")
    with Suite(tmp_path) as suite:
        suite.start("plant", node_command("plant", ns, real_time_factor=1.0))
        kinematics = suite.start("kinematics", node_command("kinematics", ns))
        op.spin_until(op.moving, 90.0, "the vehicle driving forward", suite)
        assert suite.stop("plant") == 0
        log_before = len(kinematics.output())
        seen_before = len(diagnostics)

        def said_waiting() -> bool:
            new_log = kinematics.output()[log_before:].lower()
            in_log = "joint_states" in new_log and any(
                w in new_log for w in ("wait", "no joint_states", "stale", "lost"))
            in_diag = any(s.name == STATUS_NAME and "joint_states" in s.message
                          for a in diagnostics[seen_before:] for s in a.status)
            return in_log or in_diag

        # Measured, not asserted yet: the restart below is checked either way.
        try:
            op.spin_until(said_waiting, 5.0, "the kinematics node to say it waits for "
                          "joint_states", suite)
            waited = True
        except AssertionError:
            waited = False

        op.odom.clear()
        suite.start("plant", node_command("plant", ns, real_time_factor=1.0))
        op.spin_until(op.moving, 90.0, "the vehicle driving under the restarted plant", suite)
        assert np.isfinite(op.odom[-1].pose.pose.position.x)
        logs = suite.logs()
        statuses = suite.stop_all()
    assert statuses == {"plant": 0, "kinematics": 0}, logs
    assert waited, (
        "after the plant stopped, the kinematics node never said it waits for joint_states "
        f"(log or /diagnostics):\n{logs}"
    )
