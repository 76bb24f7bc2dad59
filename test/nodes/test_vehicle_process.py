"""``vehicle``: plant and kinematics in one process, as fast as possible, driven over DDS."""

import signal

from geometry_msgs.msg import Twist
from harness import NodeProcess, cli_command, spin_until
from nav_msgs.msg import Odometry
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock

from omni_vehicle.ros.conversions import array_to_twist, odometry_to_arrays, stamp_to_ns


def test_build_vehicle_sets_the_kinematics_clock_and_rate_from_the_plant(ros_context):
    from omni_vehicle.nodes.vehicle import build_vehicle

    plant, kinematics = build_vehicle(context=ros_context, parameter_overrides=[
        Parameter("publish_clock", value=True), Parameter("publish_rate_hz", value=50.0),
        Parameter("rate_hz", value=7.0),  # overridden: one setpoint per control period
    ])
    try:
        assert plant.config.publish_clock and plant.config.publish_rate_hz == 50.0
        assert kinematics.get_parameter("use_sim_time").value is True
        assert kinematics.config.rate_hz == 50.0
    finally:
        kinematics.destroy_node()
        plant.destroy_node()


def test_vehicle_process_as_fast_as_possible_follows_cmd_vel_and_exits_cleanly(
    ros_context, executor, tmp_path
):
    import rclpy

    argv = cli_command("vehicle", "--ros-args", "-r", "__ns:=/vehicle_proc",
                       "-p", "real_time_factor:=0.0", "-p", "publish_clock:=true",
                       "-p", "cmd_vel_timeout_s:=0.0")
    with NodeProcess(argv, tmp_path / "vehicle.log") as proc:
        node = rclpy.create_node("driver", namespace="/vehicle_proc", context=ros_context)
        cmd_pub = node.create_publisher(Twist, "cmd_vel", 10)
        odom, clock = [], []
        node.create_subscription(Odometry, "odom", odom.append, 100)
        node.create_subscription(Clock, "/clock", clock.append, 100)
        executor.add_node(node)

        def strafed() -> bool:
            assert proc.alive(), proc.log_path.read_text(errors="replace")
            cmd_pub.publish(array_to_twist([0.0, 0.3, 0.0]))  # +y, body axes
            return bool(odom) and odometry_to_arrays(odom[-1])[0][1] > 0.3

        spin_until(executor, strafed, 90.0, "odom y > 0.3 m from the vehicle process")
        pose, twist = odometry_to_arrays(odom[-1])
        assert abs(pose[0]) < 0.02 and abs(pose[2]) < 0.02  # a strafe, no drift or turn
        assert 0.0 < twist[1] <= 0.31
        # The plant is the clock (sim time, not the wall clock's ~1.8e18 ns); odometry is
        # stamped with it, within a control period of the last /clock received.
        odom_ns, clock_ns = stamp_to_ns(odom[-1].header.stamp), stamp_to_ns(clock[-1].clock)
        assert 1e9 <= odom_ns < 1e15 and abs(odom_ns - clock_ns) <= 20_000_000
        code = proc.stop(signal.SIGINT)
        log = proc.log_path.read_text(errors="replace")
        assert code == 0, log
        assert "Traceback" not in log and "[FATAL]" not in log, log
        assert "as fast as possible, publishing /clock" in log
