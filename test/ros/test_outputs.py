"""Output: the same message on the wire whether a CDR template or a message object is behind it.

A stand-in publisher keeps what is published; the bytes of the template path are decoded with
rclpy's deserializer and compared with the message objects of the slow path.
"""

import math

import numpy as np
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from omni_vehicle.interfaces import TRACTION_FIELDS, TRACTION_ROW_FIELDS
from omni_vehicle.ros._cdr import joint_state_template, odometry_template
from omni_vehicle.ros.conversions import (
    JointLayout,
    odometry_to_arrays,
    stamp_to_ns,
    traction_from_msg,
)
from omni_vehicle.ros.outputs import (
    joint_state_output,
    odometry_output,
    traction_output,
    worst_traction,
)


class _Publisher:
    def __init__(self, subscribers=0):
        self.sent = []
        self.subscribers = subscribers

    def publish(self, msg):
        self.sent.append(msg)

    def get_subscription_count(self):
        return self.subscribers


def test_joint_states_are_the_same_message_from_a_template_or_an_object():
    layout = JointLayout(4)
    fields = ("position", "velocity", "effort")
    raw_pub, obj_pub = _Publisher(), _Publisher()
    raw = joint_state_output(raw_pub, layout, fields, joint_state_template(layout.names, fields))
    obj = joint_state_output(obj_pub, layout, fields, None)
    assert raw.raw and not obj.raw
    rng = np.random.default_rng(3)
    for stamp_ns in (0, 10_000_000, 1_234_567_890_123):
        pairs = [(rng.normal(size=4), rng.normal(size=4)) for _ in fields]
        raw.publish(stamp_ns, *pairs)
        obj.publish(stamp_ns, *pairs)
        decoded = deserialize_message(raw_pub.sent[-1], JointState)
        msg = obj_pub.sent[-1]
        assert stamp_to_ns(decoded.header.stamp) == stamp_to_ns(msg.header.stamp) == stamp_ns
        assert list(decoded.name) == list(msg.name) == layout.names
        for field, (steer, wheel) in zip(fields, pairs, strict=True):
            np.testing.assert_array_equal(getattr(decoded, field), getattr(msg, field))
            np.testing.assert_array_equal(layout.read(msg, field), (steer, wheel))
    assert raw.published == obj.published == 3
    assert isinstance(raw_pub.sent[0], bytes) and obj_pub.sent[0] is obj_pub.sent[-1], (
        "the slow path fills one message again")


def test_setpoints_with_nan_wheel_positions_round_trip_both_ways():
    layout = JointLayout(3)
    fields = ("position", "velocity")
    raw_pub, obj_pub = _Publisher(), _Publisher()
    raw = joint_state_output(raw_pub, layout, fields, joint_state_template(layout.names, fields))
    obj = joint_state_output(obj_pub, layout, fields, None)
    beta, nan = np.array([0.1, -0.2, 3.0]), np.full(3, math.nan)
    rates = (np.array([1.0, 2.0, 3.0]), np.array([-1.0, 0.0, 4.0]))
    raw.publish(5, (beta, nan), rates)
    obj.publish(5, (beta, nan), rates)
    for msg in (deserialize_message(raw_pub.sent[0], JointState), obj_pub.sent[0]):
        steer, wheel = layout.read(msg, "position", finite=False)
        np.testing.assert_array_equal(steer, beta)
        assert np.all(np.isnan(wheel)) and len(msg.effort) == 0
        np.testing.assert_array_equal(layout.read(msg, "velocity"), rates)


def test_odometry_is_the_same_message_from_a_template_or_an_object():
    raw_pub, obj_pub = _Publisher(subscribers=1), _Publisher()
    raw = odometry_output(raw_pub, "odom", "base_link", odometry_template("odom", "base_link"))
    obj = odometry_output(obj_pub, "odom", "base_link", None)
    assert raw.subscribed() and not obj.subscribed()
    pose, twist = np.array([1.0, -2.0, 2.5]), np.array([0.3, 0.1, -0.2])
    raw.publish(42_000_000, pose, twist)
    obj.publish(42_000_000, pose, twist)
    decoded, msg = deserialize_message(raw_pub.sent[0], Odometry), obj_pub.sent[0]
    for m in (decoded, msg):
        assert stamp_to_ns(m.header.stamp) == 42_000_000
        assert (m.header.frame_id, m.child_frame_id) == ("odom", "base_link")
        got_pose, got_twist = odometry_to_arrays(m)
        np.testing.assert_allclose(got_pose, pose, atol=1e-15)
        np.testing.assert_array_equal(got_twist, twist)
    assert list(decoded.pose.covariance) == list(msg.pose.covariance)


def test_traction_output_publishes_the_table():
    pub = _Publisher()
    out = traction_output(pub)
    table = np.arange(4 * len(TRACTION_ROW_FIELDS), dtype=float).reshape(4, -1)
    out.publish(0, table)
    assert isinstance(pub.sent[0], Float64MultiArray) and not out.raw
    np.testing.assert_array_equal(traction_from_msg(pub.sent[0]), table)


def test_worst_traction_keeps_sliding_first_then_the_highest_utilization_per_pod():
    u, s = TRACTION_FIELDS.index("traction_utilization"), TRACTION_ROW_FIELDS.index("sliding")
    width = len(TRACTION_ROW_FIELDS)

    def rows(util, sliding):
        table = np.zeros((3, width))
        table[:, u], table[:, s] = util, sliding
        return table

    worst = worst_traction(None, rows([0.2, 0.9, 0.5], [0, 0, 1]))
    worst = worst_traction(worst, rows([0.4, 0.3, 0.99], [0, 0, 0]))
    np.testing.assert_array_equal(worst[:, u], [0.4, 0.9, 0.5])  # pod 3 slid: kept
    worst = worst_traction(worst, rows([0.1, math.nan, 0.1], [1, 0, 1]))
    np.testing.assert_array_equal(worst[:, s], [1, 0, 1])
    assert worst[0, u] == 0.1 and math.isnan(worst[1, u]), "sliding, then NaN, count as worse"
