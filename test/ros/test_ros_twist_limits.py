"""Twist shaping: acceleration ramps and whole-twist joint-limit scaling (no ROS graph)."""

import numpy as np
import pytest

from omni_vehicle.model import Vehicle, inverse_kinematics
from omni_vehicle.ros.twist_limits import limit_command, ramp_twist

LIMITS = dict(
    max_wheel_speed_radps=4.0,
    max_steer_rate_radps=6.0,
    max_linear_accel_mps2=1.0,
    max_angular_accel_radps2=1.0,
)


def test_ramp_moves_along_the_straight_line_within_both_limits():
    prev = np.array([0.2, 0.0, 0.0])
    target = np.array([0.0, 0.4, 0.3])
    twist, limited = ramp_twist(prev, target, 0.01, 1.0, 1.0)
    assert limited
    step = twist - prev
    assert np.hypot(step[0], step[1]) <= 0.01 + 1e-15
    assert abs(step[2]) <= 0.01 + 1e-15
    # parallel to the change: the intermediate twist is a blend of prev and target
    np.testing.assert_allclose(np.cross(step, target - prev), 0.0, atol=1e-15)
    twist, limited = ramp_twist(target - 1e-4, target, 0.01, 1.0, 1.0)
    assert not limited
    np.testing.assert_array_equal(twist, target)


@pytest.mark.parametrize(
    "target", [[3.0, 0.0, 0.0], [0.0, -2.0, 0.0], [0.0, 0.0, 3.0], [1.5, 1.5, 1.0]]
)
def test_joint_limits_scale_the_whole_twist(target):
    vehicle = Vehicle.default()
    beta = np.array([0.3, -0.2, 1.0, 2.5])
    target = np.asarray(target, dtype=float)
    # Start at the target so only the joint limits act.
    cmd = limit_command(vehicle, target, target, beta, 0.01, **LIMITS)
    assert cmd.scale < 1.0
    np.testing.assert_allclose(cmd.twist_body, cmd.scale * target, rtol=1e-12)
    assert np.max(np.abs(cmd.phi_dot)) <= LIMITS["max_wheel_speed_radps"] * (1 + 1e-12)
    assert np.max(np.abs(cmd.beta_dot)) <= LIMITS["max_steer_rate_radps"] * (1 + 1e-12)
    bd, pd = inverse_kinematics(vehicle, cmd.twist_body, beta)
    np.testing.assert_allclose(cmd.beta_dot, bd, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(cmd.phi_dot, pd, rtol=1e-12, atol=1e-12)


def test_within_limits_the_setpoints_are_the_inverse_kinematics():
    vehicle = Vehicle.default()
    beta = np.array([0.1, 0.2, 0.3, 0.4])
    target = np.array([0.2, 0.1, 0.05])
    cmd = limit_command(vehicle, target, target, beta, 0.01, **LIMITS)
    assert cmd.scale == 1.0 and cmd.limiting == "none"
    bd, pd = inverse_kinematics(vehicle, target, beta)
    np.testing.assert_array_equal(cmd.beta_dot, bd)
    np.testing.assert_array_equal(cmd.phi_dot, pd)


@pytest.mark.parametrize("target", [[0.2, 0.1, 0.05], [3.0, 0.0, 0.0], [0.0, 0.0, 3.0]])
def test_bound_inverse_kinematics_gives_the_same_command(target):
    """The kinematics node passes InverseKinematics; the command is the one of the vehicle."""
    from omni_vehicle.model import InverseKinematics

    vehicle = Vehicle.default()
    beta = np.array([0.3, -0.2, 1.0, 2.5])
    prev = np.array([0.1, -0.1, 0.0])
    target = np.asarray(target, dtype=float)
    slow = limit_command(vehicle, prev, target, beta, 0.01, **LIMITS)
    fast = limit_command(InverseKinematics(vehicle), prev, target, beta, 0.01, **LIMITS)
    for field in ("twist_body", "beta_dot", "phi_dot"):
        np.testing.assert_array_equal(getattr(fast, field), getattr(slow, field))
    assert (fast.scale, fast.limiting) == (slow.scale, slow.limiting)
