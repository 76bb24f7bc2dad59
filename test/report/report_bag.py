"""A short synthetic bag of every topic the report reads, with the truth it was built from.

Imported by ``conftest.py`` (fixtures) and the tests (constants); a module of its own, not
``conftest``, so that the name never collides with ``test/conftest.py``.

The messages are real ROS messages serialized with rclpy and written with the project's
BagWriter; their contents are closed-form functions of time chosen so that each summary number
has an independent expected value:

* joint_states: torque and rate of each joint are sinusoids with per-joint amplitudes, the
  torque of pod1_steer clipped at its motor's limit;
* traction: pod 2's utilisation crosses 1 on two known sample runs, pod 4's once; the
  multipliers are a known radial squeeze (pure internal force, magnitude ``squeeze_N(t)``) plus an
  equal share of a net x force (the minimum-norm part), with every steering angle 0;
* cmd_vel: constant v_x from t = 0.1 s; odom: the commanded path plus a known along-track lag
  and heading offset.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

T0_NS = 7_000_000_000  # log time of the first message
RATE_HZ = 100.0
DURATION_S = 2.0
N_PODS = 4
MU = 0.57
CMD_START_S = 0.1
V_CMD = 0.2  # m/s along body x from CMD_START_S
QOS = ""
STEER_LIMIT_NM = 500.0  # torque limit of the default vehicle's steering motors


def squeeze_n(t):
    """Magnitude of each pod's radial (internal) ground force, N."""
    return 100.0 + 50.0 * np.sin(2.0 * np.pi * 0.5 * t)


def lag_m(t):
    """Along-track lag of the measured pose behind the command, m."""
    return 0.01 * np.sin(np.pi * t / DURATION_S) ** 2


def heading_offset_rad(t):
    return 0.002 * np.sin(2.0 * np.pi * t / DURATION_S)


@dataclass
class Truth:
    """The arrays the bag was written from (times in s from the first message)."""

    t_s: np.ndarray  # (K,) joint_states / traction / odom times
    names: list[str]
    velocity: np.ndarray  # (K, 2N)
    effort: np.ndarray  # (K, 2N)
    utilization: np.ndarray  # (K, N)
    traction: np.ndarray  # (K, N, F)
    cmd_t_s: np.ndarray
    odom_pose: np.ndarray  # (K, 3)
    cmd_pose_at_odom: np.ndarray  # (K, 3) analytic


def write_bag(path: Path, topics: set[str] | None = None) -> Truth:
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from geometry_msgs.msg import Twist
    from nav_msgs.msg import Odometry
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension

    from omni_vehicle.bag import BagWriter
    from omni_vehicle.interfaces import TRACTION_FIELDS, joint_names
    from omni_vehicle.model.vehicle import Vehicle

    k = int(DURATION_S * RATE_HZ) + 1
    t = np.arange(k) / RATE_HZ
    names = joint_names(N_PODS)
    amp_tau = np.array([20.0 + 5 * j for j in range(2 * N_PODS)])
    amp_w = np.array([0.5 + 0.25 * j for j in range(2 * N_PODS)])
    phase = np.array([0.3 * j for j in range(2 * N_PODS)])
    effort = amp_tau * np.sin(2 * np.pi * t[:, None] + phase)
    # pod1_steer saturates at the default steering motor's 500 N m limit
    effort[:, 0] = np.clip(600.0 * np.sin(2 * np.pi * t), -STEER_LIMIT_NM, STEER_LIMIT_NM)
    velocity = amp_w * np.cos(2 * np.pi * 0.75 * t[:, None])

    # traction: utilisation with known slip runs
    util = np.full((k, N_PODS), 0.3) + 0.1 * np.arange(N_PODS)
    util[50:56, 1] = 1.05  # pod 2: t = 0.50 .. 0.55
    util[120:123, 1] = 1.20  # pod 2: t = 1.20 .. 1.22
    util[180, 3] = 1.00  # pod 4: a single sample exactly at the limit
    util[150, 0] = 0.97  # the largest utilisation below 1 is not a slip
    fz = 16_700.0 + 300.0 * np.sin(t)[:, None] * np.array([1, -1, 1, -1])
    limit = MU * fz
    veh = Vehicle.default()
    alpha = np.array([p.angle_rad for p in veh.pods])  # beta = 0: heading radial
    h = np.stack([np.cos(alpha), np.sin(alpha)], axis=1)  # (N, 2)
    nrm = np.stack([-np.sin(alpha), np.cos(alpha)], axis=1)
    f = squeeze_n(t)[:, None, None] * h[None] + np.array([50.0, 0.0])  # (K, N, 2)
    lam_roll = np.einsum("kni,ni->kn", f, h)
    lam_lat = np.einsum("kni,ni->kn", f, nrm)
    table = np.zeros((k, N_PODS, len(TRACTION_FIELDS)))
    cols = {name: j for j, name in enumerate(TRACTION_FIELDS)}
    table[:, :, cols["normal_load_N"]] = fz
    table[:, :, cols["lambda_roll_N"]] = lam_roll
    table[:, :, cols["lambda_lat_N"]] = lam_lat
    table[:, :, cols["ground_force_N"]] = util * limit
    table[:, :, cols["friction_limit_N"]] = limit
    table[:, :, cols["traction_utilization"]] = util
    table[:, :, cols["rolling_resistance_Nm"]] = 15.0 + np.arange(N_PODS)
    table[:, :, cols["turning_resistance_Nm"]] = 40.0 * np.abs(np.sin(t))[:, None]

    # command and odometry
    cmd_t = np.arange(int(CMD_START_S * RATE_HZ), k) / RATE_HZ
    x_cmd = V_CMD * np.clip(t - CMD_START_S, 0.0, None)
    cmd_pose = np.column_stack([x_cmd, np.zeros(k), np.zeros(k)])
    odom_pose = cmd_pose.copy()
    odom_pose[:, 0] -= lag_m(t)
    odom_pose[:, 2] += heading_offset_rad(t)

    def ns(ts):
        return T0_NS + round(ts * 1e9)

    all_topics = {
        "/joint_states": "sensor_msgs/msg/JointState",
        "/traction": "std_msgs/msg/Float64MultiArray",
        "/cmd_vel": "geometry_msgs/msg/Twist",
        "/odom": "nav_msgs/msg/Odometry",
        "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
    }
    wanted = set(all_topics) if topics is None else topics
    messages: list[tuple[int, str, bytes]] = []
    for j, ts in enumerate(t):
        js = JointState(
            name=names,
            position=[0.0] * len(names),
            velocity=velocity[j].tolist(),
            effort=effort[j].tolist(),
        )
        js.header.stamp.sec, js.header.stamp.nanosec = divmod(ns(ts), 1_000_000_000)
        messages.append((ns(ts), "/joint_states", serialize_message(js)))
        tr = Float64MultiArray()
        tr.layout.dim = [
            MultiArrayDimension(label="pod", size=N_PODS, stride=N_PODS * len(TRACTION_FIELDS)),
            MultiArrayDimension(
                label="field", size=len(TRACTION_FIELDS), stride=len(TRACTION_FIELDS)
            ),
        ]
        tr.data = table[j].ravel().tolist()
        messages.append((ns(ts), "/traction", serialize_message(tr)))
        od = Odometry()
        od.pose.pose.position.x, od.pose.pose.position.y = odom_pose[j, :2]
        od.pose.pose.orientation.z = math.sin(odom_pose[j, 2] / 2)
        od.pose.pose.orientation.w = math.cos(odom_pose[j, 2] / 2)
        messages.append((ns(ts), "/odom", serialize_message(od)))
        if j % 10 == 0:
            level = 2 if util[j].max() >= 1.0 else 0
            status = DiagnosticStatus(
                level=bytes([level]),
                name="omni_vehicle/pod2/traction",
                message="slip" if level else "ok",
                values=[KeyValue(key="u", value=f"{util[j, 1]:.3f}")],
            )
            messages.append(
                (ns(ts), "/diagnostics", serialize_message(DiagnosticArray(status=[status])))
            )
    for ts in cmd_t:
        tw = Twist()
        tw.linear.x = V_CMD
        # logged 1 ns before the odom sample of the same instant: the command is in force then
        messages.append((ns(ts) - 1, "/cmd_vel", serialize_message(tw)))
    messages.sort(key=lambda m: m[0])
    with BagWriter(path) as bag:
        for name in sorted(wanted):
            bag.add_topic(name, all_topics[name], QOS)
        for t_ns, topic, data in messages:
            if topic in wanted:
                bag.write(topic, data, t_ns)
    return Truth(t, names, velocity, effort, util, table, cmd_t, odom_pose, cmd_pose)
