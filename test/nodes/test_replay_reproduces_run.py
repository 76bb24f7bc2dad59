"""Replay the recorded cmd_vel of a run into a fresh kinematics + plant: same odometry.

Run A: a scripted cmd_vel source drives kinematics + plant (real time) while the recorder
records ``/cmd_vel`` and ``/odom``. Run B: new kinematics + plant, the replay node plays only
``/cmd_vel`` from the bag. The vehicle ends at rest in both runs, so the final poses compare
without aligning clocks.

Tolerance: 5 cm and 0.05 rad on a ~0.28 m, 0.3 rad path (measured: 2-22 mm, 0.001-0.02 rad
on a 2-core machine at load 4-6, with up to ~30 caught-up plant periods per run). Why not
exact: both runs are real time on the wall clock. Each run applies a command at the first
control period after it arrives (plant periods of 10 ms, kinematics ticks), and the arrival
phase differs between runs by up to a period plus replay and DDS jitter (replay itself: ~1-3 ms
median, < 6 ms max); a 0.3 m/s step applied 10 ms later moves the end point 3 mm. Under CPU
load the real-time plant also falls behind and catches up (or drops backlog), which shifts when
each command takes effect by tens of ms: with more than MAX_OVERRUNS caught-up periods in a run
(measured: 50+ at load 6 on 2 cores, end points 8-12 cm apart) the test is skipped with the
plant's numbers, because it would then measure the CPU load rather than the replay.
"""

from __future__ import annotations

import math
import time

import pytest
from harness import spin_until

pytest.importorskip("rclpy")
kinematics_module = pytest.importorskip("omni_vehicle.nodes.kinematics")
plant_module = pytest.importorskip("omni_vehicle.nodes.plant")

from geometry_msgs.msg import Twist  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.serialization import deserialize_message  # noqa: E402

from omni_vehicle.bag import BagReader  # noqa: E402
from omni_vehicle.nodes.recorder import RecorderNode  # noqa: E402
from omni_vehicle.nodes.replay import ReplayNode  # noqa: E402

POSITION_TOLERANCE_M = 0.05
YAW_TOLERANCE_RAD = 0.05
# A run whose plant caught up on more control periods than this (of ~300) applied commands late
# by whole periods: the comparison is skipped then, it would measure the CPU load, not replay.
MAX_OVERRUNS = 40
SCRIPT = [  # (duration s, vx, vy, wz) in body axes
    (0.8, 0.3, 0.0, 0.0),
    (0.8, 0.0, 0.2, 0.4),
    (1.2, 0.0, 0.0, 0.0),
]


def yaw_of(msg: Odometry) -> float:
    q = msg.pose.pose.orientation
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def pose_of(msg: Odometry) -> tuple[float, float, float]:
    return msg.pose.pose.position.x, msg.pose.pose.position.y, yaw_of(msg)


def vehicle_nodes(ros_context):
    kinematics = kinematics_module.KinematicsNode(context=ros_context)
    plant = plant_module.PlantNode(context=ros_context)
    return kinematics, plant


def remove(executor, *nodes) -> None:
    for node in nodes:
        executor.remove_node(node)
        node.destroy_node()


@pytest.mark.slow
def test_replayed_cmd_vel_reproduces_recorded_odometry(executor, ros_context, tmp_path):
    import rclpy

    bag_dir = tmp_path / "run"
    # --- run A: scripted source, record cmd_vel and odom
    kinematics, plant = vehicle_nodes(ros_context)
    recorder = RecorderNode(context=ros_context, parameter_overrides=[
        Parameter("topics", value=["/cmd_vel", "/odom"]), Parameter("output", value=str(bag_dir)),
        Parameter("discovery_period_s", value=0.05)])
    source = rclpy.create_node("scripted_cmd_vel", context=ros_context)
    cmd_pub = source.create_publisher(Twist, "/cmd_vel", 10)
    for node in (kinematics, plant, recorder, source):
        executor.add_node(node)
    spin_until(executor, lambda: set(recorder.recorded_topics) == {"/cmd_vel", "/odom"}
               and cmd_pub.get_subscription_count() >= 2, 20.0, "recorder and kinematics")
    start = time.monotonic()
    ends = [sum(d for d, *_ in SCRIPT[: i + 1]) for i in range(len(SCRIPT))]

    def publish_script() -> None:
        t = time.monotonic() - start
        segment = next((s for s, end in zip(SCRIPT, ends, strict=True) if t < end), SCRIPT[-1])
        msg = Twist()
        msg.linear.x, msg.linear.y, msg.angular.z = segment[1], segment[2], segment[3]
        cmd_pub.publish(msg)

    timer = source.create_timer(0.02, publish_script)
    spin_until(executor, lambda: time.monotonic() - start > ends[-1], 30.0, "the script")
    timer.cancel()
    recorder.close()
    health = {"A": (plant.step_overruns, plant.lost_time_s)}
    remove(executor, kinematics, plant, recorder, source)
    recorded = [deserialize_message(m.data, Odometry)
                for m in BagReader(bag_dir).messages(["/odom"])]
    final_a = pose_of(recorded[-1])
    assert math.hypot(final_a[0], final_a[1]) > 0.1, "run A did not move"

    # --- run B: fresh vehicle, replay only cmd_vel
    kinematics, plant = vehicle_nodes(ros_context)
    probe = rclpy.create_node("odom_probe", context=ros_context)
    odom_b: list[Odometry] = []
    probe.create_subscription(Odometry, "/odom", odom_b.append, 100)
    replay = ReplayNode(context=ros_context, parameter_overrides=[
        Parameter("bag", value=str(bag_dir)), Parameter("topics", value=["/cmd_vel"])])
    for node in (kinematics, plant, probe):
        executor.add_node(node)
    spin_until(executor, lambda: replay.topic_publishers["/cmd_vel"].get_subscription_count()
               >= 1 and odom_b, 20.0, "kinematics to match the replay")
    executor.add_node(replay)
    spin_until(executor, replay.finished, 30.0, "the replay to finish")
    mark = len(odom_b)
    spin_until(executor, lambda: len(odom_b) > mark + 20, 10.0, "odometry after the replay")
    final_b = pose_of(odom_b[-1])
    health["B"] = (plant.step_overruns, plant.lost_time_s)
    error_m = math.hypot(final_a[0] - final_b[0], final_a[1] - final_b[1])
    error_rad = abs(math.remainder(final_a[2] - final_b[2], math.tau))
    if any(lost > 0.0 or overruns > MAX_OVERRUNS for overruns, lost in health.values()):
        pytest.skip("the real-time plant did not keep real time (CPU starved), so the runs are "
                    f"not comparable: (step overruns, lost s) {health}, end-point difference "
                    f"{error_m * 1e3:.1f} mm")
    print(f"replay reproduces odometry: {error_m * 1e3:.1f} mm, {error_rad:.4f} rad; plant "
          f"(overruns, lost s) {health}")
    assert error_m < POSITION_TOLERANCE_M, (final_a, final_b, health)
    assert error_rad < YAW_TOLERANCE_RAD, (final_a, final_b, health)
