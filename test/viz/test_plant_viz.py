"""The plant's live-view outputs: markers, robot_description, TF message building."""

import math

import numpy as np
import rclpy
from geometry_msgs.msg import Twist
from harness import spin_until
from rclpy.parameter import Parameter
from std_msgs.msg import String
from visualization_msgs.msg import Marker as MarkerMsg
from visualization_msgs.msg import MarkerArray

from omni_vehicle.interfaces import TRACTION_FIELDS
from omni_vehicle.model import Simulator, Vehicle
from omni_vehicle.nodes.plant import PlantNode
from omni_vehicle.ros.conversions import ns_to_stamp
from omni_vehicle.ros.viz import (
    LATCHED_QOS,
    marker_array,
    scene_from_output,
    tf_available,
    transform_stamped_list,
)
from omni_vehicle.viz import vehicle_transforms
from omni_vehicle.viz.scene import AMBER, GREEN, RED


def _plant(ros_context, executor, **params):
    params = {"real_time_factor": 0.0, "publish_clock": True, **params}
    node = PlantNode(context=ros_context,
                     parameter_overrides=[Parameter(k, value=v) for k, v in params.items()])
    executor.add_node(node)
    return node


class _Output:
    """A StepOutput stand-in with a chosen traction table and, optionally, ``sliding``."""

    def __init__(self, util, sliding=None):
        n = len(util)
        self._table = np.zeros((n, len(TRACTION_FIELDS)))
        self._table[:, TRACTION_FIELDS.index("traction_utilization")] = util
        self._table[:, TRACTION_FIELDS.index("lambda_roll_N")] = 100.0
        if sliding is not None:
            self.sliding = np.asarray(sliding, dtype=bool)

    def table(self, names):
        assert names == TRACTION_FIELDS
        return self._table


def test_scene_from_output_uses_sliding_when_the_output_has_it():
    vehicle = Vehicle.default()
    state = Simulator(vehicle).state
    util = [0.1, 0.85, 1.2, 0.2]
    by_util = scene_from_output(vehicle, state, _Output(util))
    by_flag = scene_from_output(vehicle, state, _Output(util, [False, False, False, True]))
    force = [m for m in by_util if m.ns == "ground_force"]
    assert [m.color for m in force] == [GREEN, AMBER, RED, GREEN]
    force = [m for m in by_flag if m.ns == "ground_force"]
    assert [m.color for m in force] == [GREEN, AMBER, RED, RED]


def test_marker_array_and_transform_messages():
    vehicle = Vehicle.default()
    state = Simulator(vehicle).state
    msg = marker_array(scene_from_output(vehicle, state, None), ns_to_stamp(5), "odom")
    assert len(msg.markers) == 2 + 3 * 4
    assert {m.header.frame_id for m in msg.markers} == {"odom"}
    kinds = {m.ns: m.type for m in msg.markers}
    assert kinds["ground_force"] == MarkerMsg.ARROW and kinds["wheel"] == MarkerMsg.CYLINDER
    assert all(m.action == MarkerMsg.ADD for m in msg.markers)
    tfs = transform_stamped_list(vehicle_transforms(vehicle, (1, 2, 0.5), state.beta, state.phi),
                                 ns_to_stamp(7))
    assert [(t.header.frame_id, t.child_frame_id) for t in tfs[:3]] == [
        ("odom", "base_link"), ("base_link", "pod1"), ("pod1", "wheel1")]
    assert tfs[0].transform.translation.x == 1.0
    assert math.isclose(2 * math.atan2(tfs[0].transform.rotation.z, tfs[0].transform.rotation.w),
                        0.5)
    assert tfs[0].header.stamp.nanosec == 7


def test_plant_publishes_latched_urdf_and_stable_markers(ros_context, executor):
    plant = _plant(ros_context, executor, markers_rate_hz=20.0)
    probe = rclpy.create_node("probe", context=ros_context)
    executor.add_node(probe)
    descriptions, markers = [], []
    # subscribed after the plant published it: transient local delivers it anyway
    probe.create_subscription(String, "robot_description", descriptions.append, LATCHED_QOS)
    probe.create_subscription(MarkerArray, "markers", markers.append, 100)
    cmd = probe.create_publisher(Twist, "cmd_vel", 10)
    spin_until(executor, lambda: descriptions, 10.0, "robot_description")
    assert "<robot" in descriptions[0].data and "pod4_wheel" in descriptions[0].data
    spin_until(executor, lambda: len(markers) >= 3, 20.0, "markers")
    twist = Twist()
    twist.linear.x = 0.3
    cmd.publish(twist)
    start = plant.sim_time_ns
    spin_until(executor, lambda: plant.sim_time_ns > start + 1_000_000_000, 30.0, "1 s of sim")
    keys = [[(m.ns, m.id) for m in msg.markers] for msg in markers]
    assert all(k == keys[0] for k in keys), "marker ids must not change between updates"
    stamps = [msg.markers[0].header.stamp.sec * 10**9 + msg.markers[0].header.stamp.nanosec
              for msg in markers]
    gaps = np.diff(stamps)
    assert gaps.min() >= 50_000_000 - 1  # at most 20 Hz of sim time
    path = [m for m in markers[-1].markers if m.ns == "commanded_path"][0]
    # the commanded path (no kinematics node here: cmd_vel is only drawn) heads along +x
    assert len(path.points) >= 2 and path.points[-1].x > path.points[0].x + 0.05
    assert plant._viz.tf_published == (tf_available() and plant.config.publish_tf)


def test_markers_are_not_built_without_a_subscriber(ros_context, executor):
    plant = _plant(ros_context, executor)
    spin_until(executor, lambda: plant.sim_time_ns > 500_000_000, 20.0, "0.5 s of sim")
    assert plant._viz.markers_published == 0
