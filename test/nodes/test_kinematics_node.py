"""Kinematics node in-process: setpoints = model IK, limits, timeout, bad input, stamped mode."""

import math

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Twist, TwistStamped
from harness import spin_until
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from omni_vehicle.interfaces import joint_names
from omni_vehicle.model import inverse_kinematics
from omni_vehicle.nodes.kinematics import STATUS_NAME, KinematicsNode
from omni_vehicle.ros.conversions import (
    JointLayout,
    array_to_twist,
    array_to_twist_stamped,
    twist_to_array,
)
from omni_vehicle.ros.diagnostics import status_level, status_values
from omni_vehicle.ros.params import ConfigError

BETA = np.array([0.3, -0.5, 1.2, 2.8])
FAST = {"max_linear_accel_mps2": 100.0, "max_angular_accel_radps2": 100.0}


class Probe:
    """Stands in for the plant and the user: publishes beta and cmd_vel, records the outputs."""

    def __init__(self, ros_context, executor, beta=BETA, stamped=False, cmd_topic="cmd_vel"):
        import rclpy

        self.node = rclpy.create_node("probe", context=ros_context)
        self.layout = JointLayout(len(beta))
        self.beta = np.asarray(beta, dtype=float)
        self.twist_type = TwistStamped if stamped else Twist
        self.cmd_pub = self.node.create_publisher(self.twist_type, cmd_topic, 10)
        self.joint_pub = self.node.create_publisher(JointState, "joint_states", 10)
        self.setpoints: list[JointState] = []
        self.limited = []
        self.diagnostics: list[DiagnosticArray] = []
        self.node.create_subscription(JointState, "pod_setpoints", self.setpoints.append, 10)
        self.node.create_subscription(self.twist_type, "cmd_vel_limited", self.limited.append, 10)
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self.diagnostics.append, 10)
        self.publish_beta = True
        self.node.create_timer(0.02, self._publish_beta)
        executor.add_node(self.node)

    def _publish_beta(self):
        if self.publish_beta:
            zeros = np.zeros_like(self.beta)
            stamp = self.node.get_clock().now().to_msg()
            self.joint_pub.publish(self.layout.message(stamp, position=(self.beta, zeros)))

    def send(self, twist, stamp=None):
        if self.twist_type is TwistStamped:
            if stamp is None:
                stamp = self.node.get_clock().now().to_msg()
            self.cmd_pub.publish(array_to_twist_stamped(np.asarray(twist), stamp, "base_link"))
        else:
            self.cmd_pub.publish(array_to_twist(np.asarray(twist, dtype=float)))

    def last_rates(self):
        steer, wheel = self.layout.read(self.setpoints[-1], "velocity")
        return steer, wheel

    def kinematics_status(self):
        for msg in reversed(self.diagnostics):
            for status in msg.status:
                if status.name == STATUS_NAME:
                    return status
        return None


def _kinematics(ros_context, executor, **params):
    node = KinematicsNode(
        context=ros_context,
        parameter_overrides=[Parameter(k, value=v) for k, v in params.items()],
    )
    executor.add_node(node)
    return node


def _follows(probe, vehicle, twist, beta=BETA, atol=1e-9):
    """A check: the last setpoints are the IK of ``twist`` and cmd_vel_limited is ``twist``."""

    def check():
        if not probe.setpoints or not probe.limited:
            return False
        steer, wheel = probe.last_rates()
        bd, pd = inverse_kinematics(vehicle, np.asarray(twist, dtype=float), beta)
        return (
            np.allclose(steer, bd, atol=atol)
            and np.allclose(wheel, pd, atol=atol)
            and np.allclose(twist_to_array(probe.limited[-1]), twist, atol=1e-12)
        )

    return check


@pytest.mark.parametrize(
    "twist",
    [(0.3, 0.0, 0.0), (0.0, -0.4, 0.0), (0.0, 0.0, 0.3), (0.2, 0.25, -0.2)],
    ids=["translate_x", "translate_y", "rotate", "combined"],
)
def test_setpoints_equal_model_inverse_kinematics_at_published_beta(ros_context, executor, twist):
    node = _kinematics(ros_context, executor, **FAST)
    probe = Probe(ros_context, executor)

    def followed():
        probe.send(twist)
        return _follows(probe, node.vehicle, twist)()

    spin_until(executor, followed, 10.0, "setpoints equal to the model's IK")
    msg = probe.setpoints[-1]
    assert list(msg.name) == joint_names(4)
    steer_pos, _ = probe.layout.read(msg, "position", joints="steer")
    np.testing.assert_array_equal(steer_pos, BETA)
    _, wheel_pos = probe.layout.read(msg, "position", joints="wheel", finite=False)
    assert np.all(np.isnan(wheel_pos))
    np.testing.assert_allclose(twist_to_array(probe.limited[-1]), twist, atol=1e-12)


def test_zero_setpoints_until_first_joint_states(ros_context, executor):
    _kinematics(ros_context, executor, diagnostics_period_s=0.05, **FAST)
    probe = Probe(ros_context, executor)
    probe.publish_beta = False

    def waiting_reported():
        probe.send((0.3, 0.0, 0.0))
        status = probe.kinematics_status()
        return status is not None and len(probe.setpoints) >= 5

    spin_until(executor, waiting_reported, 10.0, "setpoints and a diagnostics status")
    for msg in probe.setpoints:
        assert np.all(np.asarray(msg.velocity) == 0.0)
        assert np.all(np.isnan(np.asarray(msg.position)))
    status = probe.kinematics_status()
    assert status_level(status) == 1 and "waiting for joint_states" in status.message


def test_limit_scaling_keeps_direction_and_respects_every_limit(ros_context, executor):
    limits = dict(
        max_wheel_speed_radps=2.0,
        max_steer_rate_radps=1.5,
        max_linear_accel_mps2=2.0,
        max_angular_accel_radps2=2.0,
    )
    node = _kinematics(ros_context, executor, **limits)
    probe = Probe(ros_context, executor)
    command = np.array([1.5, 1.0, 0.8])  # far beyond the wheel limit
    dt = 1.0 / node.config.rate_hz

    def saturated():
        probe.send(command)
        if not probe.setpoints:
            return False
        steer, wheel = probe.last_rates()
        return np.isclose(np.max(np.abs(wheel)), 2.0, rtol=1e-9) or np.isclose(
            np.max(np.abs(steer)), 1.5, rtol=1e-9
        )

    spin_until(executor, saturated, 10.0, "a joint limit reached")
    unit = command / np.linalg.norm(command)
    previous = np.zeros(3)
    for twist_msg, setpoint in zip(probe.limited, probe.setpoints, strict=False):
        twist = twist_to_array(twist_msg)
        if np.linalg.norm(twist) > 0:
            # same direction as the command: no joint clipped on its own
            np.testing.assert_allclose(twist / np.linalg.norm(twist), unit, atol=1e-9)
        step = twist - previous
        assert np.hypot(step[0], step[1]) <= limits["max_linear_accel_mps2"] * dt + 1e-12
        assert abs(step[2]) <= limits["max_angular_accel_radps2"] * dt + 1e-12
        previous = twist
        steer, wheel = probe.layout.read(setpoint, "velocity")
        assert np.max(np.abs(wheel)) <= 2.0 + 1e-9
        assert np.max(np.abs(steer)) <= 1.5 + 1e-9
        bd, pd = inverse_kinematics(node.vehicle, twist, BETA)
        np.testing.assert_allclose(steer, bd, atol=1e-9)
        np.testing.assert_allclose(wheel, pd, atol=1e-9)


def test_timeout_ramps_setpoints_to_zero_within_accel_limits(ros_context, executor):
    node = _kinematics(ros_context, executor, cmd_vel_timeout_s=0.3, max_linear_accel_mps2=2.0)
    probe = Probe(ros_context, executor)
    command = (0.0, 0.4, 0.0)
    spin_until(
        executor,
        lambda: probe.send(command) or _follows(probe, node.vehicle, command)(),
        10.0,
        "the command followed",
    )
    spin_until(
        executor,
        _follows(probe, node.vehicle, (0.0, 0.0, 0.0), atol=0.0),
        10.0,
        "zero setpoints after the timeout",
    )
    speeds = np.array([np.linalg.norm(twist_to_array(m)) for m in probe.limited])
    last_full = int(np.flatnonzero(np.isclose(speeds, 0.4, atol=1e-12))[-1])
    ramp = speeds[last_full:]
    assert ramp[-1] == 0.0
    assert np.all(np.diff(ramp) <= 1e-12), "the ramp to zero never speeds up"
    assert np.all(np.abs(np.diff(ramp)) <= 2.0 / node.config.rate_hz + 1e-12)
    assert np.count_nonzero(ramp > 0.0) >= 19, "ramped over ~0.2 s, not dropped"


def test_nan_command_is_ignored_and_the_previous_one_kept(ros_context, executor):
    node = _kinematics(
        ros_context, executor, cmd_vel_timeout_s=0.0, diagnostics_period_s=0.05, **FAST
    )
    probe = Probe(ros_context, executor)
    command = (0.2, 0.0, 0.1)
    spin_until(
        executor,
        lambda: probe.send(command) or _follows(probe, node.vehicle, command)(),
        10.0,
        "the command followed",
    )
    bad = Twist()
    bad.linear.x = math.nan
    bad.angular.z = 0.5
    probe.cmd_pub.publish(bad)
    spin_until(
        executor,
        lambda: node.rejected_messages.get("cmd_vel") == 1,
        10.0,
        "the NaN command counted",
    )
    count = len(probe.setpoints)
    spin_until(executor, lambda: len(probe.setpoints) >= count + 5, 10.0, "more setpoints")
    assert _follows(probe, node.vehicle, command)(), "the last valid command is kept"

    def counted_in_diagnostics():
        status = probe.kinematics_status()
        return status is not None and status_values(status)["rejected_cmd_vel"] == "1"

    spin_until(executor, counted_in_diagnostics, 10.0, "rejected_cmd_vel = 1 in /diagnostics")


def test_twist_stamped_mode_follows_fresh_and_drops_stale_commands(ros_context, executor):
    node = _kinematics(ros_context, executor, cmd_vel_stamped=True, cmd_vel_timeout_s=0.5, **FAST)
    probe = Probe(ros_context, executor, stamped=True)
    command = (0.0, 0.3, 0.0)
    spin_until(
        executor,
        lambda: probe.send(command) or _follows(probe, node.vehicle, command)(),
        10.0,
        "the stamped command followed",
    )
    assert isinstance(probe.limited[-1], TwistStamped)
    assert probe.limited[-1].header.frame_id == "base_link"
    old = probe.node.get_clock().now() - rclpy_duration(2.0)
    spin_until(
        executor,
        lambda: (
            probe.send((0.3, 0.0, 0.0), stamp=old.to_msg())
            or _follows(probe, node.vehicle, (0.0, 0.0, 0.0))()
        ),
        10.0,
        "a 2 s old stamped command treated as stale (zero setpoints)",
    )


def test_stamped_commands_from_the_future_still_time_out(ros_context, executor):
    node = _kinematics(ros_context, executor, cmd_vel_stamped=True, cmd_vel_timeout_s=0.2, **FAST)
    probe = Probe(ros_context, executor, stamped=True)
    future = (probe.node.get_clock().now() + rclpy_duration(3600.0)).to_msg()
    command = (0.3, 0.0, 0.0)
    spin_until(
        executor,
        lambda: probe.send(command, stamp=future) or _follows(probe, node.vehicle, command)(),
        10.0,
        "the future-stamped command followed",
    )
    spin_until(
        executor,
        _follows(probe, node.vehicle, (0.0, 0.0, 0.0), atol=0.0),
        10.0,
        "zero setpoints 0.2 s after the last (future-stamped) command",
    )


def rclpy_duration(seconds):
    from rclpy.duration import Duration

    return Duration(seconds=seconds)


def test_cmd_vel_can_be_remapped(ros_context, executor):
    node = KinematicsNode(
        context=ros_context,
        cli_args=["--ros-args", "-r", "cmd_vel:=teleop/cmd_vel"],
        parameter_overrides=[Parameter(k, value=v) for k, v in FAST.items()],
    )
    executor.add_node(node)
    probe = Probe(ros_context, executor, cmd_topic="teleop/cmd_vel")
    command = (-0.2, 0.1, 0.0)
    spin_until(
        executor,
        lambda: probe.send(command) or _follows(probe, node.vehicle, command)(),
        10.0,
        "the remapped command followed",
    )


def test_bad_joint_states_are_rejected_and_counted(ros_context, executor):
    node = _kinematics(ros_context, executor, **FAST)
    probe = Probe(ros_context, executor)
    probe.publish_beta = False
    bad = JointState()
    bad.name = ["pod1_steer"]
    bad.position = [0.0]
    spin_until(
        executor,
        lambda: probe.joint_pub.publish(bad) or node.rejected_messages.get("joint_states", 0) >= 1,
        10.0,
        "the bad joint_states rejected",
    )
    assert node.rejected_messages["joint_states"] >= 1


def test_lost_joint_states_give_zero_setpoints_and_a_warning(ros_context, executor):
    node = _kinematics(
        ros_context,
        executor,
        joint_states_timeout_s=0.2,
        cmd_vel_timeout_s=0.0,
        diagnostics_period_s=0.05,
        **FAST,
    )
    probe = Probe(ros_context, executor)
    command = (0.3, 0.1, 0.0)
    spin_until(
        executor,
        lambda: probe.send(command) or _follows(probe, node.vehicle, command)(),
        10.0,
        "the command followed",
    )
    probe.publish_beta = False  # the plant stops
    spin_until(
        executor,
        _follows(probe, node.vehicle, (0.0, 0.0, 0.0), atol=0.0),
        10.0,
        "zero setpoints once joint_states are lost",
    )

    def warned():
        status = probe.kinematics_status()
        return status is not None and "joint_states" in status.message and status_level(status)

    spin_until(executor, warned, 10.0, "a WARN status naming joint_states")
    probe.publish_beta = True
    spin_until(
        executor,
        lambda: probe.send(command) or _follows(probe, node.vehicle, command)(),
        10.0,
        "the command followed again",
    )


def test_invalid_parameter_fails_at_construction(ros_context):
    with pytest.raises(ConfigError, match="max_linear_accel_mps2"):
        KinematicsNode(
            context=ros_context, parameter_overrides=[Parameter("max_linear_accel_mps2", value=0.0)]
        )
