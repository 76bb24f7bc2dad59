"""The plant as its own process (its console script), driven from this process over DDS."""

import math
import shutil
import signal
import sys
from pathlib import Path

import numpy as np
from harness import NodeProcess, spin_until
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState

from omni_vehicle.ros.conversions import JointLayout, odometry_to_arrays

FORWARD_BETA = [
    -math.atan2(0.6, 1.0),
    -math.atan2(0.6, -1.0),
    -math.atan2(-0.6, -1.0),
    -math.atan2(-0.6, 1.0),
]


def _plant_script() -> list[str]:
    """The ``plant`` console script installed next to this interpreter (or on PATH)."""
    candidates = [
        Path(sys.executable).parent / "plant",
        Path(sys.executable).parents[1] / "lib" / "omni_vehicle" / "plant",
    ]
    for path in candidates:
        if path.is_file():
            return [str(path)]
    found = shutil.which("plant")
    assert found, "console script `plant` not installed (pip install -e .)"
    return [found]


def test_plant_process_in_real_time_drives_forward_and_exits_cleanly(
    ros_context, executor, tmp_path
):
    import rclpy

    beta = "[" + ", ".join(f"{b:.12f}" for b in FORWARD_BETA) + "]"
    argv = _plant_script() + [
        "--ros-args",
        "-r",
        "__ns:=/plant_proc",
        "-p",
        f"initial_beta_rad:={beta}",
    ]
    with NodeProcess(argv, tmp_path / "plant.log") as proc:
        node = rclpy.create_node("driver", namespace="/plant_proc", context=ros_context)
        layout = JointLayout(4)
        setpoint_pub = node.create_publisher(JointState, "pod_setpoints", 10)
        odom = []
        node.create_subscription(Odometry, "odom", odom.append, 10)
        executor.add_node(node)
        wheel_rate = 0.3 / 0.2032  # 0.3 m/s forward with every wheel along +x

        def moved():
            assert proc.alive(), proc.log_path.read_text(errors="replace")
            stamp = node.get_clock().now().to_msg()
            setpoint_pub.publish(
                layout.message(stamp, velocity=(np.zeros(4), np.full(4, wheel_rate)))
            )
            return odom and odometry_to_arrays(odom[-1])[0][0] > 0.05

        try:
            spin_until(executor, moved, 60.0, "odom x > 5 cm from the plant process")
        except AssertionError as exc:
            last = odometry_to_arrays(odom[-1]) if odom else None
            raise AssertionError(
                f"{exc}; {len(odom)} odom messages, last {last}; plant log:\n"
                + proc.log_path.read_text(errors="replace")
            ) from None
        pose, twist = odometry_to_arrays(odom[-1])
        assert abs(pose[1]) < 1e-3 and abs(pose[2]) < 1e-3
        assert 0.0 < twist[0] <= 0.31
        # At real time the process asks for SCHED_FIFO (thread_priority 50): granted where the
        # user may (root, an rtprio limit), otherwise a WARN says so; the kernel agrees.
        import os

        log = proc.log_path.read_text(errors="replace")
        policy = os.sched_getscheduler(proc.proc.pid)
        if "SCHED_FIFO priority 50" in log:
            assert policy == os.SCHED_FIFO
            assert os.sched_getparam(proc.proc.pid).sched_priority == 50
        else:
            assert "could not enable SCHED_FIFO priority 50" in log, log
            assert policy == os.SCHED_OTHER
        code = proc.stop(signal.SIGINT)
        log = proc.log_path.read_text(errors="replace")
        assert code == 0, log
        assert "Traceback" not in log
