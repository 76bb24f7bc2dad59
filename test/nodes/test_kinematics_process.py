"""``omni-vehicle kinematics`` as its own process, driven from this process over DDS."""

import signal
import subprocess

import numpy as np
from geometry_msgs.msg import Twist
from harness import NodeProcess, cli_command, spin_until
from sensor_msgs.msg import JointState

from omni_vehicle.model import Vehicle, inverse_kinematics
from omni_vehicle.ros.conversions import JointLayout, array_to_twist

BETA = np.array([0.4, -0.3, 2.0, -1.0])


def test_kinematics_process_follows_a_twist_and_exits_cleanly_on_sigint(
    ros_context, executor, tmp_path
):
    import rclpy

    argv = cli_command(
        "kinematics",
        "--ros-args",
        "-p",
        "max_linear_accel_mps2:=100",
        "-p",
        "max_angular_accel_radps2:=100",
        "-r",
        "__ns:=/proc_test",
    )
    with NodeProcess(argv, tmp_path / "kinematics.log") as proc:
        node = rclpy.create_node("driver", namespace="/proc_test", context=ros_context)
        layout = JointLayout(4)
        cmd_pub = node.create_publisher(Twist, "cmd_vel", 10)
        joint_pub = node.create_publisher(JointState, "joint_states", 10)
        setpoints = []
        node.create_subscription(JointState, "pod_setpoints", setpoints.append, 10)
        executor.add_node(node)
        command = np.array([0.1, 0.3, -0.1])
        bd, pd = inverse_kinematics(Vehicle.default(), command, BETA)

        def followed():
            assert proc.alive(), proc.output()
            stamp = node.get_clock().now().to_msg()
            joint_pub.publish(layout.message(stamp, position=(BETA, np.zeros(4))))
            cmd_pub.publish(array_to_twist(command))
            if not setpoints:
                return False
            steer, wheel = layout.read(setpoints[-1], "velocity")
            return np.allclose(steer, bd, atol=1e-9) and np.allclose(wheel, pd, atol=1e-9)

        spin_until(executor, followed, 30.0, "setpoints from the kinematics process")
        code = proc.stop(signal.SIGINT)
        log = proc.log_path.read_text(errors="replace")
        assert code == 0, log
        assert "Traceback" not in log


def test_kinematics_process_with_invalid_parameter_exits_with_a_message(tmp_path):
    argv = cli_command("kinematics", "--ros-args", "-p", "rate_hz:=0.0")
    result = subprocess.run(argv, capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    assert "rate_hz" in result.stderr and "Fix it" in result.stderr
    assert "Traceback" not in result.stderr
