"""The Foxglove bridge's ROS-free parts, each alone: the JointState CDR reader (against rclpy's
own serializer), the latest-message store, the teleop gate (injected clock) and the frame
transforms builder (byte for byte against the transforms built one by one)."""

import math
import struct

import numpy as np
import pytest
from nav_msgs.msg import Odometry
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

from omni_vehicle.foxglove.latest import LatestMessages
from omni_vehicle.foxglove.messages import FrameTransformsBuilder, frame_transform
from omni_vehicle.foxglove.teleop import TeleopGate
from omni_vehicle.interfaces import joint_names
from omni_vehicle.model import Vehicle
from omni_vehicle.ros._cdr import joint_positions_from_cdr
from omni_vehicle.ros.conversions import MessageError
from omni_vehicle.viz.frames import static_transforms, vehicle_transforms

_CDR_HEADER = b"\x00\x01\x00\x00"


def _joint_state(names, position, frame_id="", velocity=(), effort=()):
    msg = JointState()
    msg.header.frame_id = frame_id
    msg.header.stamp.sec, msg.header.stamp.nanosec = 12, 345
    msg.name = list(names)
    msg.position = [float(v) for v in position]
    msg.velocity = [float(v) for v in velocity]
    msg.effort = [float(v) for v in effort]
    return serialize_message(msg)


def _twist_cdr(vx, vy=0.0, wz=0.0):
    return _CDR_HEADER + struct.pack("<6d", vx, vy, 0.0, 0.0, 0.0, wz)


@pytest.mark.parametrize("frame_id", ["", "b", "base_link", "abc"])
@pytest.mark.parametrize("n_pods", [3, 4])
def test_joint_positions_read_from_rclpy_serialized_bytes(frame_id, n_pods):
    names = joint_names(n_pods) + ["extra_joint_x"]
    position = np.linspace(-3.0, 3.0, len(names)) + 0.1234567
    data = _joint_state(names, position, frame_id, velocity=position * 2, effort=position)
    got_names, got = joint_positions_from_cdr(data)
    assert got_names == tuple(names)
    np.testing.assert_array_equal(got, position)


def test_joint_state_bytes_that_do_not_fit_are_refused():
    data = _joint_state(joint_names(4), np.arange(8.0))
    with pytest.raises(MessageError, match="little-endian"):
        joint_positions_from_cdr(b"\x00\x00" + data[2:])  # big-endian encapsulation
    with pytest.raises(MessageError):
        joint_positions_from_cdr(data[:60])
    with pytest.raises(MessageError, match="position"):
        joint_positions_from_cdr(_joint_state(joint_names(4), np.arange(5.0)))


def test_latest_messages_decode_once_and_keep_the_last_good_value():
    errors = []
    latest = LatestMessages(4, on_error=lambda topic, text: errors.append((topic, text)))
    assert latest.pose() is None and latest.joints() is None and latest.traction() is None
    names = list(reversed(joint_names(4)))  # any order: looked up by name
    position = np.arange(8.0)
    latest.keep("joint_states", _joint_state(names, position))
    beta, phi = latest.joints()
    by_name = dict(zip(names, position, strict=True))
    np.testing.assert_array_equal(beta, [by_name[f"pod{i}_steer"] for i in range(1, 5)])
    np.testing.assert_array_equal(phi, [by_name[f"pod{i}_wheel"] for i in range(1, 5)])
    assert latest.raw["joint_states"] is None  # decoded, bytes dropped
    odom = Odometry()
    odom.pose.pose.position.x, odom.pose.pose.position.y = 1.5, -2.0
    odom.pose.pose.orientation.z, odom.pose.pose.orientation.w = math.sin(0.2), math.cos(0.2)
    latest.keep("odom", serialize_message(odom))
    np.testing.assert_allclose(latest.pose(), (1.5, -2.0, 0.4), atol=1e-12)
    latest.keep("joint_states", _joint_state(joint_names(3), np.arange(6.0)))  # pods missing
    beta2, _ = latest.joints()
    np.testing.assert_array_equal(beta2, beta)  # the previous value stays
    assert errors and errors[-1][0] == "joint_states" and "4 pods" in errors[-1][1]


class _Clock:
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


def test_teleop_gate_accepts_only_a_cmd_vel_twist_channel():
    gate = TeleopGate(Vehicle.default(), 10.0, clock=_Clock())
    assert gate.advertise(1, 7, "/cmd_vel", "geometry_msgs/msg/Twist", "cdr")
    assert gate.advertise(1, 8, "cmd_vel", "geometry_msgs/Twist", "json")
    assert not gate.advertise(1, 9, "pod_torques", "sensor_msgs/msg/JointState", "cdr")
    assert not gate.advertise(1, 10, "cmd_vel", "geometry_msgs/msg/Twist", "protobuf")
    assert gate.admit(1, 9, _twist_cdr(0.1)) is None
    assert gate.admit(2, 7, _twist_cdr(0.1)) is None  # another client's channel id
    assert gate.rejected == {"channel": 4}
    gate.unadvertise(1, 7)
    assert gate.admit(1, 7, _twist_cdr(0.1)) is None
    assert gate.rejected == {"channel": 5} and gate.forwarded == 0


def test_teleop_gate_refuses_bad_commands_and_rate_limits_on_its_clock():
    clock, refused = _Clock(), []
    gate = TeleopGate(Vehicle.default(), 10.0, clock=clock,
                      on_reject=lambda reason, text: refused.append(reason))
    gate.advertise(1, 7, "cmd_vel", "geometry_msgs/msg/Twist", "cdr")
    gate.advertise(1, 8, "cmd_vel", "geometry_msgs/msg/Twist", "json")
    assert gate.admit(1, 7, b"\x00\x01\x00\x00short") is None
    assert gate.admit(1, 7, _twist_cdr(float("nan"))) is None
    assert gate.admit(1, 7, _twist_cdr(50.0)) is None
    assert gate.admit(1, 8, b"{not json") is None
    assert refused == ["malformed", "non_finite", "out_of_limits", "malformed"]
    np.testing.assert_array_equal(gate.admit(1, 7, _twist_cdr(0.3, 0.0, 0.1)), [0.3, 0.0, 0.1])
    clock.t += 0.05  # sooner than 1 / 10 Hz
    assert gate.admit(1, 8, b'{"linear": {"x": 0.2}}') is None
    clock.t += 0.06
    np.testing.assert_array_equal(gate.admit(1, 8, b'{"linear": {"x": 0.2}}'), [0.2, 0.0, 0.0])
    assert gate.forwarded == 2
    assert gate.rejected == {"malformed": 2, "non_finite": 1, "out_of_limits": 1,
                             "rate_limited": 1}
    assert refused.count("rate_limited") == 0  # counted, not logged per message
    with pytest.raises(ValueError, match="max_rate_hz must be > 0"):
        TeleopGate(Vehicle.default(), 0.0)


def test_frame_transforms_builder_equals_the_transforms_one_by_one():
    from foxglove.messages import FrameTransforms

    vehicle = Vehicle.default()
    static = static_transforms(vehicle, "base_link")
    builder = FrameTransformsBuilder(vehicle, static, odom_frame="odom", base_frame="base_link")
    pose, beta, phi = (1.0, -2.0, 0.7), np.linspace(-1, 1, 4), np.linspace(3, -3, 4)
    reference = FrameTransforms(transforms=[
        frame_transform(t) for t in static + vehicle_transforms(vehicle, pose, beta, phi)])
    assert builder.build(pose, beta, phi).encode() == reference.encode()
    assert b"wheel4" in reference.encode() and b"chassis" in reference.encode()


def test_scene_update_builder_reuses_path_points_and_equals_a_fresh_build():
    from omni_vehicle.foxglove.messages import SceneUpdateBuilder, scene_update
    from omni_vehicle.viz.scene import CommandedPath, scene_markers

    vehicle = Vehicle.default()
    path = CommandedPath(max_points=60, min_spacing_m=0.02)
    builder = SceneUpdateBuilder()
    zeros = np.zeros(4)
    sizes = []
    for k in range(120):  # the path grows, then drops its oldest points
        path.add(0.05 * k, (0.4, 0.0, 0.3), (0.0, 0.0, 0.0))
        pts = path.points(0.05 * k + 0.01)
        markers = scene_markers(vehicle, (0.1, 0.2, 0.3), zeros, zeros, zeros, zeros,
                                path_xy=pts)
        sizes.append(len(pts))
        assert builder.build(markers, "odom").encode() == scene_update(markers, "odom").encode()
    assert max(sizes) > 40 and sizes[-1] <= 61  # long enough to be cached, and trimmed
    pts = path.points(0.05 * 119 + 0.02)  # only the held command's end point moved
    markers = scene_markers(vehicle, (0.1, 0.2, 0.3), zeros, zeros, zeros, zeros, path_xy=pts)
    builder.build(markers, "odom")
    assert builder.reused_points == len(pts) - 1


def test_latest_messages_read_repeated_layouts_at_their_offsets():
    from omni_vehicle.foxglove.latest import SameLayout
    from omni_vehicle.interfaces import TRACTION_ROW_FIELDS
    from omni_vehicle.ros.conversions import traction_msg

    latest = LatestMessages(4)
    names = joint_names(4) + ["extra_joint_x"]
    rng = np.random.default_rng(5)
    for k, frame_id in enumerate(["", "", "base_link", "base_link", "b"]):
        position = rng.normal(size=len(names))
        msg = JointState()
        msg.header.frame_id = frame_id
        msg.header.stamp.sec, msg.header.stamp.nanosec = 100 + k, 7 * k  # only the stamp moves
        msg.name, msg.position = names, position.tolist()
        msg.velocity = (2 * position).tolist()
        latest.keep("joint_states", serialize_message(msg))
        beta, phi = latest.joints()
        np.testing.assert_array_equal(beta, position[0:8:2])
        np.testing.assert_array_equal(phi, position[1:8:2])
    n, f = 4, len(TRACTION_ROW_FIELDS)
    for _ in range(3):
        table = rng.normal(size=(n, f))
        latest.keep("traction", serialize_message(traction_msg(table)))
        np.testing.assert_array_equal(latest.traction(), table)
    layout = SameLayout(skip=12)  # values found twice (positions equal to velocities): no reuse
    data = _joint_state(joint_names(4), np.zeros(8), velocity=np.zeros(8))
    layout.learn(data, np.zeros(8))
    assert layout.read(data) is None
    layout.learn(data, np.ones(8))  # not in the message at all
    assert layout.read(data) is None
