"""The ``maneuver`` node: the scenario's twists on the node clock (sim time), done, exit status."""

from __future__ import annotations

import math
import subprocess

import pytest
from harness import cli_command, spin_until

from omni_vehicle.scenario import Scenario, Segment

RATE_HZ = 100.0
DT_NS = 10_000_000  # one timer period at 100 Hz
START_NS = 2_000_000_000  # the sim clock starts at 2 s


def _scenario() -> Scenario:
    return Scenario(
        (
            Segment(duration_s=0.2, twist=(0.0, 0.4, 0.0), frame="world", blend_s=0.1),
            Segment(duration_s=0.1, twist=(0.3, 0.0, 0.0), frame="body", blend_s=0.0),
            Segment(duration_s=0.2, twist=(0.0, 0.0, 0.3), blend_s=0.1, name="spin"),
        ),
        name="test",
    )


class _Rig:
    """A /clock publisher, a cmd_vel probe and an odom publisher around one maneuver node."""

    def __init__(self, ros_context, executor, scenario, **params):
        from geometry_msgs.msg import TwistStamped
        from nav_msgs.msg import Odometry
        from rclpy.node import Node
        from rclpy.parameter import Parameter
        from rosgraph_msgs.msg import Clock

        from omni_vehicle.nodes.maneuver import ManeuverNode

        overrides = [
            Parameter("use_sim_time", value=True),
            Parameter("cmd_vel_stamped", value=True),
        ]
        overrides += [Parameter(k, value=v) for k, v in params.items()]
        self.node = ManeuverNode(scenario, context=ros_context, parameter_overrides=overrides)
        self.driver = Node("maneuver_test_driver", context=ros_context)
        self.clock_pub = self.driver.create_publisher(Clock, "/clock", 10)
        self.odom_pub = self.driver.create_publisher(Odometry, "odom", 10)
        self.received: list = []
        self.driver.create_subscription(TwistStamped, "cmd_vel", self.received.append, 100)
        self.executor = executor
        for n in (self.node, self.driver):
            executor.add_node(n)
        self._clock_cls = Clock
        self._odom_cls = Odometry
        spin_until(
            executor,
            lambda: (
                self.clock_pub.get_subscription_count() >= 1
                and self.driver.count_publishers("cmd_vel") >= 1
            ),
            what="discovery",
        )

    def tick(self, t_ns: int) -> None:
        """Publish sim time ``t_ns`` and spin until the command stamped with it arrives."""
        msg = self._clock_cls()
        msg.clock.sec, msg.clock.nanosec = divmod(t_ns, 1_000_000_000)
        self.clock_pub.publish(msg)

        def arrived():
            return any(_stamp_ns(m) == t_ns for m in self.received[-3:])

        spin_until(self.executor, arrived, timeout_s=5.0, what=f"cmd_vel stamped {t_ns} ns")

    def publish_odom_yaw(self, yaw: float) -> None:
        msg = self._odom_cls()
        msg.pose.pose.orientation.z = math.sin(yaw / 2)
        msg.pose.pose.orientation.w = math.cos(yaw / 2)
        self.odom_pub.publish(msg)
        spin_until(self.executor, lambda: self.node._odom_yaw is not None, what="odom received")


def _stamp_ns(msg) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def _twist(msg) -> tuple[float, float, float]:
    return (msg.twist.linear.x, msg.twist.linear.y, msg.twist.angular.z)


def test_publishes_the_scenario_twists_on_the_sim_clock_and_completes_done(ros_context, executor):
    sc = _scenario()
    rig = _Rig(ros_context, executor, sc, heading_source="open_loop", hold_s=0.05)
    assert not rig.node.started and rig.received == []  # sim clock at zero: nothing yet
    t_ns = START_NS
    rig.tick(t_ns)
    assert rig.node.started and rig.node.start_time.nanoseconds == START_NS
    n_ticks = round((sc.duration_s + 0.05) * RATE_HZ)
    for _ in range(n_ticks):
        t_ns += DT_NS
        rig.tick(t_ns)
    assert rig.node.done.done() and rig.node.is_done and rig.node.progress == 1.0

    by_stamp = {_stamp_ns(m): m for m in rig.received}
    assert len(by_stamp) == n_ticks + 1
    for stamp, msg in by_stamp.items():
        t_s = (stamp - START_NS) * 1e-9
        expected = sc.twist_body(t_s, sc.heading(t_s))
        assert _twist(msg) == pytest.approx(expected, abs=1e-9), t_s
        assert msg.header.frame_id == "base_link"
    # the blend, the step and the rotation really were on the wire
    assert _twist(by_stamp[START_NS + 5 * DT_NS]) == pytest.approx((0.0, 0.2, 0.0), abs=1e-9)
    assert _twist(by_stamp[START_NS + 20 * DT_NS]) == pytest.approx((0.3, 0.0, 0.0), abs=1e-9)
    assert _twist(by_stamp[START_NS + 45 * DT_NS]) == pytest.approx((0.0, 0.0, 0.3), abs=1e-9)
    # zero after the end
    assert _twist(by_stamp[max(by_stamp)]) == (0.0, 0.0, 0.0)


def test_world_frame_segment_uses_the_odom_heading(ros_context, executor):
    sc = Scenario((Segment(duration_s=1.0, twist=(0.4, 0.0, 0.0), frame="world"),))
    rig = _Rig(ros_context, executor, sc)  # heading_source auto
    rig.tick(START_NS)
    rig.publish_odom_yaw(math.pi / 2)
    rig.tick(START_NS + DT_NS)
    # heading +90 deg: world +x is body -y
    assert _twist(rig.received[-1]) == pytest.approx((0.0, -0.4, 0.0), abs=1e-9)


def test_start_delay_publishes_zero_first(ros_context, executor):
    sc = Scenario((Segment(duration_s=1.0, twist=(0.2, 0.0, 0.0)),))
    rig = _Rig(ros_context, executor, sc, start_delay_s=0.02)
    rig.tick(START_NS)
    rig.tick(START_NS + DT_NS)
    rig.tick(START_NS + 3 * DT_NS)
    assert [_twist(m) for m in rig.received] == [(0.0, 0.0, 0.0)] * 2 + [(0.2, 0.0, 0.0)]


def test_scenario_waits_for_its_subscribers_before_it_starts(ros_context, executor):
    """With wait_for_subscribers 2, the clock runs but the scenario starts at the second one."""
    from geometry_msgs.msg import TwistStamped

    sc = Scenario((Segment(duration_s=1.0, twist=(0.2, 0.0, 0.0)),))
    rig = _Rig(ros_context, executor, sc, wait_for_subscribers=2)  # the rig's probe is one
    rig.tick(START_NS)
    rig.tick(START_NS + DT_NS)
    assert not rig.node.started
    assert [_twist(m) for m in rig.received] == [(0.0, 0.0, 0.0)] * 2
    second = rig.driver.create_subscription(TwistStamped, "cmd_vel", lambda m: None, 10)
    spin_until(executor, lambda: rig.node._pub.get_subscription_count() >= 2,
               what="the second subscriber")
    rig.tick(START_NS + 2 * DT_NS)
    assert rig.node.started and rig.node.start_time.nanoseconds == START_NS + 2 * DT_NS
    assert _twist(rig.received[-1]) == (0.2, 0.0, 0.0)
    rig.driver.destroy_subscription(second)


def test_bad_heading_source_fails_at_start_up(ros_context):
    from rclpy.parameter import Parameter

    from omni_vehicle.nodes.maneuver import ManeuverNode

    with pytest.raises(ValueError, match="heading_source must be one of"):
        ManeuverNode(
            _scenario(),
            context=ros_context,
            parameter_overrides=[Parameter("heading_source", value="gps")],
        )


def test_main_exits_zero_when_the_scenario_is_done(tmp_path):
    scenario_file = tmp_path / "tiny.yaml"
    scenario_file.write_text(
        "scenario:\n  segments:\n    - {duration_s: 0.2, twist: {v_x: 0.1}, blend_s: 0.1}\n"
    )
    argv = cli_command(
        "maneuver", "--ros-args", "-p", f"scenario_file:={scenario_file}", "-p", "hold_s:=0.1"
    )
    proc = subprocess.run(argv, capture_output=True, text=True, timeout=30)
    assert proc.returncode == 0, proc.stderr
    assert "done" in proc.stderr + proc.stdout


def test_main_exits_two_naming_a_bad_scenario_field(tmp_path):
    scenario_file = tmp_path / "bad.yaml"
    scenario_file.write_text("scenario:\n  segments:\n    - {duration_s: -1, twist: [0, 0, 0]}\n")
    argv = cli_command("maneuver", "--ros-args", "-p", f"scenario_file:={scenario_file}")
    proc = subprocess.run(argv, capture_output=True, text=True, timeout=30)
    assert proc.returncode == 2
    assert "segments[0].duration_s must be > 0" in proc.stderr


def test_shipped_params_file_declares_exactly_the_node_parameters(ros_context):
    import dataclasses
    from pathlib import Path

    import yaml
    from rclpy.parameter import Parameter

    from omni_vehicle.nodes.maneuver import ManeuverConfig, ManeuverNode

    defaults = {f.name: f.default for f in dataclasses.fields(ManeuverConfig)}
    path = Path(__file__).resolve().parents[2] / "config" / "maneuver.yaml"
    params = yaml.safe_load(path.read_text())["/**"]["ros__parameters"]
    assert set(params) == set(defaults)
    for name, value in params.items():
        assert value == defaults[name], f"{name}: file and node defaults differ"
    node = ManeuverNode(
        context=ros_context, parameter_overrides=[Parameter(k, value=v) for k, v in params.items()]
    )
    assert node.scenario.name == "fig14"
    node.destroy_node()
