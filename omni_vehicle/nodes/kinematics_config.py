"""Parameters of the kinematics node (:class:`KinematicsConfig`).

One ROS parameter per field (declared by :func:`omni_vehicle.ros.params.declare_config`); the
kinematics node (:mod:`omni_vehicle.nodes.kinematics`, which re-exports the class) reads them at
start-up and fails with a message saying what to fix when one is invalid.
"""

from __future__ import annotations

import dataclasses

from omni_vehicle.ros.params import check_finite_ranges, ros_param


@dataclasses.dataclass(frozen=True)
class KinematicsConfig:
    """Parameters of the kinematics node (one ROS parameter per field)."""

    vehicle_file: str = ros_param(
        "",
        "Vehicle YAML (a `vehicle` section); '' = the shipped navy_vehicle.yaml. A different "
        "vehicle than the plant's gives setpoints that make the wheels fight.",
    )
    rate_hz: float = ros_param(
        100.0,
        "Control rate on the node clock. Set it equal to the plant's publish_rate_hz for "
        "lockstep runs; too low makes direction changes jerky.",
        unit="Hz",
        low=1.0,
        high=1000.0,
    )
    cmd_vel_stamped: bool = ros_param(
        False,
        "Take geometry_msgs/TwistStamped on cmd_vel (staleness from header.stamp) instead of "
        "Twist. A mismatch with the publisher's type means no command is ever received.",
    )
    cmd_vel_timeout_s: float = ros_param(
        0.5,
        "Age after which the command is considered lost and the twist ramps to zero; 0 "
        "disables the timeout (the vehicle keeps driving if the sender dies).",
        unit="s",
        low=0.0,
        high=3600.0,
        read_only=False,
    )
    joint_states_timeout_s: float = ros_param(
        0.5,
        "Age of the last joint_states after which the steering angles are considered lost "
        "(plant stopped): zero setpoints, a WARN, until they resume; 0 disables (setpoints "
        "would be computed for stale angles).",
        unit="s",
        low=0.0,
        high=3600.0,
        read_only=False,
    )
    max_wheel_speed_radps: float = ros_param(
        0.0,
        "Largest wheel rate |phi_dot| a setpoint may ask for; the whole twist is scaled down "
        "to respect it. 0 = the vehicle file's wheel motor speed limit; values above it are "
        "capped to it (the plant would otherwise clip joints one by one).",
        unit="rad/s",
        low=0.0,
        high=1000.0,
        read_only=False,
    )
    max_steer_rate_radps: float = ros_param(
        0.0,
        "Largest steering rate |beta_dot| a setpoint may ask for (a direction change at speed "
        "|v| needs up to |v| / d); 0 = the vehicle file's steering motor speed limit. Too low "
        "makes the vehicle slow down hard on every direction change.",
        unit="rad/s",
        low=0.0,
        high=1000.0,
        read_only=False,
    )
    max_linear_accel_mps2: float = ros_param(
        1.0,
        "Largest change rate of |(v_x, v_y)| of the executed twist. Too high asks for more "
        "traction than the tires have (watch the plant's traction diagnostics).",
        unit="m/s^2",
        low=0.0,
        high=100.0,
        read_only=False,
    )
    max_angular_accel_radps2: float = ros_param(
        1.0,
        "Largest change rate of the executed yaw rate omega.",
        unit="rad/s^2",
        low=0.0,
        high=100.0,
        read_only=False,
    )
    base_frame_id: str = ros_param(
        "base_link",
        "frame_id of cmd_vel_limited in stamped mode when the command has none; child frame "
        "of wheel_odom.",
    )
    odom_frame_id: str = ros_param(
        "odom", "Frame of wheel_odom's pose (header.frame_id, REP 105)."
    )
    diagnostics_period_s: float = ros_param(
        1.0,
        "Period of the /diagnostics status, on the node clock.",
        unit="s",
        low=0.01,
        high=60.0,
    )

    def __post_init__(self):
        check_finite_ranges(
            self,
            positive=("rate_hz", "max_linear_accel_mps2", "max_angular_accel_radps2",
                      "diagnostics_period_s"),
            non_negative=("cmd_vel_timeout_s", "joint_states_timeout_s", "max_wheel_speed_radps",
                          "max_steer_rate_radps"),
        )
