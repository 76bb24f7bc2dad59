"""Message <-> array conversions: joints by name, twists, wrenches, odometry, traction, status."""

import math

import numpy as np
import pytest
from geometry_msgs.msg import Twist, TwistStamped, WrenchStamped
from hypothesis import given, settings
from hypothesis import strategies as st
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from omni_vehicle.interfaces import TRACTION_ROW_FIELDS, joint_names
from omni_vehicle.ros.conversions import (
    ERROR,
    OK,
    JointLayout,
    MessageError,
    array_to_twist,
    array_to_twist_stamped,
    array_to_wrench_stamped,
    clock_ns_from_cdr,
    diagnostic_status,
    joint_order,
    joint_state_template,
    ns_to_stamp,
    odometry_blocks,
    odometry_msg,
    odometry_pose_from_cdr,
    odometry_template,
    odometry_to_arrays,
    stamp_to_ns,
    status_level,
    status_values,
    traction_from_msg,
    traction_msg,
    twist_from_cdr,
    twist_to_array,
    wrench_to_array,
)


def _joint_state(names, position=(), velocity=(), effort=()):
    msg = JointState()
    msg.name = list(names)
    msg.position = [float(v) for v in position]
    msg.velocity = [float(v) for v in velocity]
    msg.effort = [float(v) for v in effort]
    return msg


def test_stamp_round_trip():
    for t_ns in (0, 1, 999_999_999, 1_000_000_000, 12_345_678_901_234):
        assert stamp_to_ns(ns_to_stamp(t_ns)) == t_ns


def test_joint_state_written_in_interface_order_and_read_back():
    layout = JointLayout(4)
    steer, wheel = np.arange(4.0), 10.0 + np.arange(4.0)
    msg = layout.message(ns_to_stamp(5), position=(steer, wheel), velocity=(-steer, -wheel))
    assert list(msg.name) == joint_names(4)
    assert list(msg.position) == [0.0, 10.0, 1.0, 11.0, 2.0, 12.0, 3.0, 13.0]
    assert len(msg.effort) == 0
    s, w = layout.read(msg, "velocity")
    np.testing.assert_array_equal(s, -steer)
    np.testing.assert_array_equal(w, -wheel)


def test_joints_are_looked_up_by_name_not_position():
    layout = JointLayout(3)
    names = list(reversed(joint_names(3))) + ["gripper"]
    values = [float(k) for k in range(len(names))]
    s, w = layout.read(_joint_state(names, velocity=values), "velocity")
    lookup = dict(zip(names, values, strict=True))
    np.testing.assert_array_equal(s, [lookup[f"pod{i}_steer"] for i in (1, 2, 3)])
    np.testing.assert_array_equal(w, [lookup[f"pod{i}_wheel"] for i in (1, 2, 3)])


def test_joint_state_with_missing_joint_names_it():
    layout = JointLayout(4)
    names = joint_names(4)[:-1]
    with pytest.raises(MessageError, match="missing joint.*pod4_wheel"):
        layout.read(_joint_state(names, velocity=[0.0] * 7), "velocity")


def test_joint_state_with_wrong_length_is_rejected():
    layout = JointLayout(4)
    with pytest.raises(MessageError, match="velocity\\[\\] has 3 entries but name\\[\\] has 8"):
        layout.read(_joint_state(joint_names(4), velocity=[0.0] * 3), "velocity")


def test_joint_state_with_duplicate_name_is_rejected():
    layout = JointLayout(3)
    names = joint_names(3) + ["pod1_steer"]
    with pytest.raises(MessageError, match="appears twice"):
        layout.read(_joint_state(names, velocity=[0.0] * 7), "velocity")


def test_joint_state_nan_names_the_joint_unless_allowed():
    layout = JointLayout(4)
    values = [0.0] * 8
    values[5] = math.nan  # pod3_wheel
    msg = _joint_state(joint_names(4), position=values)
    with pytest.raises(MessageError, match="position of joint pod3_wheel is nan"):
        layout.read(msg, "position")
    steer, wheel = layout.read(msg, "position", joints="steer")
    assert wheel is None and np.all(steer == 0.0)
    _, wheel = layout.read(msg, "position", joints="wheel", finite=False)
    assert math.isnan(wheel[2])


def test_twist_round_trip_and_nan_names_field():
    twist = np.array([0.3, -0.2, 0.1])
    np.testing.assert_array_equal(twist_to_array(array_to_twist(twist)), twist)
    stamped = array_to_twist_stamped(twist, ns_to_stamp(7), "base_link")
    np.testing.assert_array_equal(twist_to_array(stamped), twist)
    bad = Twist()
    bad.angular.z = math.inf
    bad.linear.y = math.nan
    with pytest.raises(MessageError, match="linear.y = nan, angular.z = inf"):
        twist_to_array(bad)
    bad_stamped = TwistStamped()
    bad_stamped.twist.linear.x = math.nan
    with pytest.raises(MessageError, match="linear.x"):
        twist_to_array(bad_stamped)


def test_wrench_round_trip_and_nan():
    msg = array_to_wrench_stamped([100.0, -50.0, 20.0], ns_to_stamp(1), "odom")
    wrench, frame = wrench_to_array(msg)
    np.testing.assert_array_equal(wrench, [100.0, -50.0, 20.0])
    assert frame == "odom"
    msg = WrenchStamped()
    msg.wrench.torque.z = math.nan
    with pytest.raises(MessageError, match="torque.z = nan"):
        wrench_to_array(msg)


@pytest.mark.parametrize("yaw", [0.0, 0.5, -2.0, math.pi - 1e-9])
def test_odometry_round_trip(yaw):
    pose, twist = np.array([1.0, -2.0, yaw]), np.array([0.1, 0.2, -0.3])
    msg = odometry_msg(ns_to_stamp(3), "odom", "base_link", pose, twist)
    assert (msg.header.frame_id, msg.child_frame_id) == ("odom", "base_link")
    p, t = odometry_to_arrays(msg)
    np.testing.assert_allclose(p, pose, atol=1e-12)
    np.testing.assert_array_equal(t, twist)
    cov = np.asarray(msg.pose.covariance).reshape(6, 6)
    assert np.all(np.diag(cov) > 0.0) and np.count_nonzero(cov - np.diag(np.diag(cov))) == 0


@settings(max_examples=200, deadline=None)
@given(
    frame_id=st.text(max_size=12),
    child_frame_id=st.text(max_size=12),
    pose=st.tuples(
        st.floats(-1e6, 1e6), st.floats(-1e6, 1e6), st.floats(-math.pi + 1e-6, math.pi - 1e-6)
    ),
    stamp_ns=st.integers(0, 2**40),
)
def test_odometry_pose_read_from_cdr_bytes_equals_full_deserialization(
    frame_id, child_frame_id, pose, stamp_ns
):
    """The maneuver node's raw odom path reads what deserialize_message would give."""
    from rclpy.serialization import serialize_message

    msg = odometry_msg(ns_to_stamp(stamp_ns), frame_id or "odom", child_frame_id, pose, (0, 0, 0))
    data = serialize_message(msg)
    assert odometry_pose_from_cdr(data) == tuple(float(v) for v in odometry_to_arrays(msg)[0])


def test_odometry_pose_from_bad_cdr_bytes_is_a_message_error():
    from rclpy.serialization import serialize_message

    data = serialize_message(odometry_msg(ns_to_stamp(1), "odom", "base_link", (1, 2, 3), (0,) * 3))
    for bad in (b"", data[:40], data[:12] + b"\xff\xff\xff\x7f" + data[16:]):
        with pytest.raises(MessageError, match="not a nav_msgs/Odometry"):
            odometry_pose_from_cdr(bad)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=6, max_size=6))
def test_twist_read_from_cdr_bytes_equals_the_message_path(values):
    """The kinematics node's raw cmd_vel path accepts and rejects exactly what the other does."""
    from rclpy.serialization import serialize_message

    msg = Twist()
    (msg.linear.x, msg.linear.y, msg.linear.z, msg.angular.x, msg.angular.y,
     msg.angular.z) = values
    data = serialize_message(msg)
    try:
        expected = twist_to_array(msg)
    except MessageError as exc:
        with pytest.raises(MessageError) as raised:
            twist_from_cdr(data)
        assert str(raised.value) == str(exc)
    else:
        np.testing.assert_array_equal(twist_from_cdr(data), expected)


def test_twist_from_bytes_that_are_not_a_twist_is_a_message_error():
    for bad in (b"", b"\x00\x01\x00\x00" + bytes(20)):
        with pytest.raises(MessageError, match="not a geometry_msgs/Twist"):
            twist_from_cdr(bad)


@settings(max_examples=100, deadline=None)
@given(sec=st.integers(0, 2**31 - 1), nanosec=st.integers(0, 999_999_999))
def test_clock_read_from_cdr_bytes(sec, nanosec):
    from builtin_interfaces.msg import Time
    from rclpy.serialization import serialize_message
    from rosgraph_msgs.msg import Clock

    data = serialize_message(Clock(clock=Time(sec=sec, nanosec=nanosec)))
    assert clock_ns_from_cdr(data) == sec * 10**9 + nanosec
    with pytest.raises(MessageError, match="not a rosgraph_msgs/Clock"):
        clock_ns_from_cdr(data[:6])


_FINITE = st.floats(allow_nan=False, allow_infinity=False, width=64)


@settings(max_examples=60, deadline=None)
@given(
    stamp_ns=st.integers(0, 2**40),
    values=st.lists(_FINITE, min_size=24, max_size=24),
    fields=st.sampled_from([("position", "velocity", "effort"), ("position", "velocity"),
                            ("velocity",)]),
)
def test_joint_state_template_bytes_are_the_message_the_layout_builds(stamp_ns, values, fields):
    """What the plant and the kinematics publish as bytes is the JointState of the slow path."""
    from rclpy.serialization import deserialize_message

    layout = JointLayout(4)
    template = _TEMPLATES.setdefault(fields, joint_state_template(layout.names, fields))
    arrays = {f: np.asarray(values[8 * k : 8 * k + 8]) for k, f in enumerate(fields)}
    data = template.encode(stamp_ns, **{f: joint_order(a[:4], a[4:]) for f, a in arrays.items()})
    expected = layout.message(ns_to_stamp(stamp_ns),
                              **{f: (a[:4], a[4:]) for f, a in arrays.items()})
    assert deserialize_message(data, JointState) == expected


_TEMPLATES: dict = {}


@settings(max_examples=60, deadline=None)
@given(pose=st.tuples(_FINITE, _FINITE, st.floats(-10.0, 10.0)),
       twist=st.tuples(_FINITE, _FINITE, _FINITE), stamp_ns=st.integers(0, 2**40))
def test_odometry_template_bytes_are_the_message_odometry_msg_builds(pose, twist, stamp_ns):
    from nav_msgs.msg import Odometry
    from rclpy.serialization import deserialize_message

    template = _TEMPLATES.setdefault("odom", odometry_template("odom", "base_link"))
    data = template.encode(stamp_ns, **odometry_blocks(pose, twist))
    expected = odometry_msg(ns_to_stamp(stamp_ns), "odom", "base_link", pose, twist)
    assert deserialize_message(data, Odometry) == expected


def test_template_rejects_values_of_the_wrong_length():
    template = joint_state_template(JointLayout(4).names, ("velocity",))
    with pytest.raises(ValueError, match="velocity must have 8 values"):
        template.encode(0, velocity=np.zeros(7))


def test_traction_layout_is_labelled_pod_by_field():
    table = np.arange(4.0 * len(TRACTION_ROW_FIELDS)).reshape(4, -1)
    msg = traction_msg(table)
    assert [d.label for d in msg.layout.dim] == ["pod", "field"]
    assert [d.size for d in msg.layout.dim] == [4, len(TRACTION_ROW_FIELDS)]
    assert msg.layout.dim[0].stride == table.size
    np.testing.assert_array_equal(traction_from_msg(msg), table)
    with pytest.raises(MessageError):
        traction_from_msg(Float64MultiArray())


def test_diagnostic_status_values_and_level():
    status = diagnostic_status("x/y", ERROR, "slip", {"a": 1.0, "b": True, "c": "text"})
    assert status_level(status) == ERROR
    assert status_values(status) == {"a": "1", "b": "true", "c": "text"}
    assert status_level(diagnostic_status("x", OK, "", {})) == OK
