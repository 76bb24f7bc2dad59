"""JointStateOdometry: JointState messages in, nav_msgs/Odometry out (no node, no graph).

Joint rates come from inverse kinematics of a known twist, so the expected pose is the closed-form
arc; bad messages must leave the estimate unchanged."""

from __future__ import annotations

import math

import numpy as np
import pytest
from sensor_msgs.msg import JointState

from omni_vehicle.interfaces import joint_names
from omni_vehicle.model import Vehicle, inverse_kinematics
from omni_vehicle.ros.conversions import (
    GROUND_TRUTH_VARIANCE,
    MessageError,
    ns_to_stamp,
    odometry_to_arrays,
)
from omni_vehicle.ros.wheel_odometry import JointStateOdometry

VEHICLE = Vehicle.default()
BETA = np.array([0.3, -0.2, 1.1, -0.7])
T0_NS = 5_000_000_000


def joint_state(t_ns, beta, beta_dot, phi_dot, order=None, extra=False) -> JointState:
    """A plant-like JointState (position beta / phi, velocity rates), joints in ``order``."""
    names = joint_names(4)
    pos = {n: 0.0 for n in names}
    vel = {}
    for i in range(4):
        pos[names[2 * i]] = beta[i]
        vel[names[2 * i]] = beta_dot[i]
        vel[names[2 * i + 1]] = phi_dot[i]
    order = names if order is None else order
    msg = JointState(name=list(order), position=[pos[n] for n in order],
                     velocity=[vel[n] for n in order], effort=[0.0] * len(order))
    if extra:  # a joint the odometry does not know is ignored
        msg.name.append("lidar_pan")
        msg.position.append(1.0)
        msg.velocity.append(9.0)
        msg.effort.append(0.0)
    msg.header.stamp = ns_to_stamp(t_ns)
    return msg


class Log:
    def __init__(self):
        self.lines = []

    def warning(self, text):
        self.lines.append(text)


def test_joint_states_give_the_odometry_of_the_exact_arc():
    vx, vy, w = 0.3, 0.1, 0.2
    bd, pd = inverse_kinematics(VEHICLE, np.array([vx, vy, w]), BETA)
    helper = JointStateOdometry(VEHICLE, "odom", "base_link")
    order = list(reversed(joint_names(4)))  # looked up by name, not position
    for k in range(301):  # 3 s at 100 Hz
        odom = helper.update(joint_state(T0_NS + k * 10_000_000, BETA, bd, pd, order, k % 2))
    assert odom.header.frame_id == "odom" and odom.child_frame_id == "base_link"
    assert (odom.header.stamp.sec, odom.header.stamp.nanosec) == (8, 0)
    pose, twist = odometry_to_arrays(odom)
    # from (0, 0, 0): theta = w t, X = (vx sin(theta) + vy (cos(theta) - 1)) / w,
    # Y = (vx (1 - cos(theta)) + vy sin(theta)) / w, t = 3 s
    th = w * 3.0
    expected = [(vx * math.sin(th) + vy * (math.cos(th) - 1)) / w,
                (vx * (1 - math.cos(th)) + vy * math.sin(th)) / w, th]
    np.testing.assert_allclose(pose, expected, atol=1e-9)
    np.testing.assert_allclose(twist, [vx, vy, w], atol=1e-12)
    q = odom.pose.pose.orientation
    assert q.x == 0.0 and q.y == 0.0 and math.hypot(q.z, q.w) == pytest.approx(1.0)
    # covariance: (x, y, yaw) block of the estimator at rows/cols 0, 1, 5; z, roll, pitch tiny
    pose_cov = np.asarray(odom.pose.covariance).reshape(6, 6)
    twist_cov = np.asarray(odom.twist.covariance).reshape(6, 6)
    ix = np.ix_([0, 1, 5], [0, 1, 5])
    np.testing.assert_allclose(pose_cov[ix], helper.odometry.pose_covariance, rtol=1e-12)
    np.testing.assert_allclose(twist_cov[ix], helper.odometry.twist_covariance, rtol=1e-12)
    np.testing.assert_allclose(np.diag(pose_cov)[2:5], GROUND_TRUTH_VARIANCE)
    assert pose_cov[0, 0] > 0.0 and twist_cov[5, 5] > 0.0
    np.testing.assert_allclose(pose_cov, pose_cov.T)


def test_first_message_starts_at_the_initial_pose_and_frames_are_parameters():
    bd, pd = inverse_kinematics(VEHICLE, np.array([0.4, 0.0, 0.0]), BETA)
    helper = JointStateOdometry(VEHICLE, "robot1/odom", "robot1/base_link",
                                initial_pose=(1.0, 2.0, math.pi / 2))
    first = helper.update(joint_state(T0_NS, BETA, bd, pd))
    pose, twist = odometry_to_arrays(first)
    np.testing.assert_allclose(pose, [1.0, 2.0, math.pi / 2], atol=1e-12)
    np.testing.assert_allclose(twist, [0.4, 0.0, 0.0], atol=1e-12)
    second = helper.update(joint_state(T0_NS + 500_000_000, BETA, bd, pd))
    assert second.header.frame_id == "robot1/odom"
    assert second.child_frame_id == "robot1/base_link"
    # 0.4 m/s for 0.5 s along a heading of +90 degrees: +0.2 m in Y
    np.testing.assert_allclose(odometry_to_arrays(second)[0], [1.0, 2.2, math.pi / 2],
                               atol=1e-12)


@pytest.mark.parametrize(
    ("mutate", "match"),
    [
        (lambda m: [m.name.pop(3), m.position.pop(3), m.velocity.pop(3)], "missing joint"),
        (lambda m: m.velocity.__setitem__(2, math.nan), "velocity of joint pod2_steer is nan"),
        (lambda m: m.position.__setitem__(0, math.inf), "position of joint pod1_steer is inf"),
        (lambda m: m.velocity.pop(), "velocity\\[\\] has 7 entries"),
        (lambda m: None, "repeats the previous one"),  # the same stamp again
    ],
)
def test_bad_messages_raise_and_leave_the_estimate_unchanged(mutate, match):
    bd, pd = inverse_kinematics(VEHICLE, np.array([0.2, 0.1, 0.05]), BETA)
    helper = JointStateOdometry(VEHICLE)
    helper.update(joint_state(T0_NS, BETA, bd, pd))
    helper.update(joint_state(T0_NS + 10_000_000, BETA, bd, pd))
    before = helper.odometry.pose_world.copy(), helper.odometry.updates
    bad = joint_state(T0_NS + 10_000_000, BETA, bd, pd)
    mutate(bad)
    with pytest.raises(MessageError, match=match):
        helper.update(bad)
    np.testing.assert_array_equal(helper.odometry.pose_world, before[0])
    assert helper.odometry.updates == before[1]
    # and the next good message integrates over the time since the last good one
    helper.update(joint_state(T0_NS + 30_000_000, BETA, bd, pd))
    assert helper.odometry.updates == before[1] + 1


def test_a_stamp_going_back_restarts_at_the_initial_pose_and_says_so():
    bd, pd = inverse_kinematics(VEHICLE, np.array([0.3, 0.0, 0.0]), BETA)
    log = Log()
    helper = JointStateOdometry(VEHICLE, initial_pose=(0.5, 0.0, 0.0), logger=log)
    for k in range(11):
        helper.update(joint_state(T0_NS + k * 100_000_000, BETA, bd, pd))
    assert helper.odometry.pose_world[0] == pytest.approx(0.5 + 0.3)
    odom = helper.update(joint_state(1_000_000, BETA, bd, pd))  # the plant was reset
    np.testing.assert_allclose(odometry_to_arrays(odom)[0], [0.5, 0.0, 0.0], atol=1e-12)
    assert helper.restarts == 1 and len(log.lines) == 1 and "restarts" in log.lines[0]
    helper.update(joint_state(101_000_000, BETA, bd, pd))
    assert helper.odometry.pose_world[0] == pytest.approx(0.5 + 0.03)


def test_slipping_wheels_raise_the_reported_covariance():
    bd, pd = inverse_kinematics(VEHICLE, np.array([0.3, 0.0, 0.0]), BETA)
    spinning = pd.copy()
    spinning[2] += 0.5  # pod 3 spins faster than it rolls
    covs = []
    for rates in (pd, spinning):
        helper = JointStateOdometry(VEHICLE)
        for k in range(20):
            odom = helper.update(joint_state(T0_NS + k * 10_000_000, BETA, bd, rates))
        covs.append((odom.pose.covariance[0], odom.twist.covariance[0]))
    assert covs[1][0] > 10 * covs[0][0] and covs[1][1] > 10 * covs[0][1]
