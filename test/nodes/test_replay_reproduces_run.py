"""Replay the recorded cmd_vel of a run into a fresh kinematics + plant: the same odometry.

Run A: a :class:`ManeuverNode` publishing a short scripted scenario on sim time drives
kinematics + a lockstep plant (``publish_clock``, ``lockstep``, ``real_time_factor`` 0) while a
recorder (``use_sim_time``) records ``/cmd_vel`` and ``/odom``; all in one executor. Run B (its
own executor, after every node of run A is destroyed): a fresh kinematics + fresh lockstep plant,
and the replay node (``use_sim_time:=true``, ``topics [/cmd_vel]``) following the plant's
``/clock``. The odometry of the two runs is compared sample by sample at equal stamps.

Tolerance: exact (every pose and twist field bit-identical at every stamp; measured difference
0.0 m, 0.0 rad). Why it is exact, whatever the CPU load: nothing in either run is paced by the
wall clock. The lockstep plant advances a period only once the kinematics answered for the
current sim time with the current steering angles, so a run is a fixed sequence of executor
passes (a message published in a callback is in its subscribers' queues before the next wait:
same-process delivery is synchronous), and a sim-time timer fires in the pass after its node
saw the ``/clock`` advance. The
maneuver timer (run A) and the replay timer (run B, its alignment rule puts a message logged at
sim time L in the period stamped L) therefore publish each command in the same pass as the
kinematics tick of that period, and the kinematics uses it from the next period on, in both runs.
The recorded bytes are replayed unchanged, so run B's plant integrates the very same setpoint
sequence with the same fixed-step model: the same floating-point operations in the same order.
Any difference is a real defect (with the replay one period late the odometry differs by up to
1.05 cm, m/s or rad/s, measured), so the check gets no tolerance that could hide one. Each run
takes 0.4-2.2 s of wall time (2-core machine at load 4-5, two copies of this test at once).
"""

from __future__ import annotations

import math
import os
import time

import numpy as np
import pytest
from harness import spin_until

pytest.importorskip("rclpy")

from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import QoSProfile  # noqa: E402
from rclpy.serialization import deserialize_message  # noqa: E402

from omni_vehicle.bag import BagReader  # noqa: E402
from omni_vehicle.nodes.kinematics import KinematicsNode  # noqa: E402
from omni_vehicle.nodes.maneuver import ManeuverNode  # noqa: E402
from omni_vehicle.nodes.plant import PlantNode  # noqa: E402
from omni_vehicle.nodes.recorder import RecorderNode  # noqa: E402
from omni_vehicle.nodes.replay import ReplayNode  # noqa: E402
from omni_vehicle.scenario import Scenario, Segment  # noqa: E402

# Every node runs in a namespace of its own, /clock remapped into it: a test of another session
# on the same host and domain (same topic names) cannot reach this graph, nor this one it.
NS = f"/replay_check_{os.getpid()}"
ISOLATED = {"namespace": NS, "cli_args": ["--ros-args", "-r", f"/clock:={NS}/clock"]}
RATE_HZ = 100.0
PERIOD_NS = 10_000_000
# Body-frame segments only, so the maneuver never reads odom: its commands are a function of
# sim time alone. Step changes and blends, translation and rotation.
SCENARIO = Scenario(segments=(
    Segment(duration_s=0.5, twist=(0.3, 0.0, 0.0), blend_s=0.2),
    Segment(duration_s=0.4, twist=(0.0, 0.2, 0.5)),
    Segment(duration_s=0.3, twist=(0.1, -0.1, -0.3), blend_s=0.1),
), name="replay_check")
HOLD_S = 0.2
CMD_VEL, ODOM = f"{NS}/cmd_vel", f"{NS}/odom"
SETUP_TIMEOUT_S = 20.0
RUN_TIMEOUT_S = 60.0  # wall-time deadline of one run (0.4-2.2 s measured); a stuck graph fails


def params(**kw) -> list[Parameter]:
    return [Parameter(k, value=v) for k, v in kw.items()]


def vehicle_nodes(ros_context) -> tuple[PlantNode, KinematicsNode]:
    plant = PlantNode(context=ros_context, **ISOLATED, parameter_overrides=params(
        publish_clock=True, lockstep=True, real_time_factor=0.0, publish_rate_hz=RATE_HZ))
    kinematics = KinematicsNode(context=ros_context, **ISOLATED, parameter_overrides=params(
        use_sim_time=True, rate_hz=RATE_HZ))
    return plant, kinematics


def publisher(node, topic: str):
    return next(p for p in node.publishers if p.topic_name == topic)


def matched(*pairs) -> bool:
    """Every (publisher, n) has at least n matched subscriptions."""
    return all(pub.get_subscription_count() >= n for pub, n in pairs)


def vehicle_matches(plant, kinematics) -> list:
    return [(publisher(plant, f"{NS}/joint_states"), 1), (publisher(plant, f"{NS}/odom"), 1),
            (publisher(plant, f"{NS}/clock"), 1), (publisher(kinematics, f"{NS}/pod_setpoints"), 1)]


def odometry_by_stamp(messages) -> dict[int, np.ndarray]:
    """Stamp (ns) -> [x, y, z, qx, qy, qz, qw, vx, vy, vz, wx, wy, wz]; duplicates must agree."""
    out: dict[int, np.ndarray] = {}
    for msg in messages:
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        v, w = msg.twist.twist.linear, msg.twist.twist.angular
        row = np.array([p.x, p.y, p.z, q.x, q.y, q.z, q.w, v.x, v.y, v.z, w.x, w.y, w.z])
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        assert stamp not in out or np.array_equal(out[stamp], row), f"two odoms at {stamp}"
        out[stamp] = row
    return out


def yaw(row: np.ndarray) -> float:
    qx, qy, qz, qw = row[3:7]
    return math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))


def run_a(ros_context, bag_dir) -> float:
    """The scripted run, recorded; returns its wall time."""
    executor = SingleThreadedExecutor(context=ros_context)
    plant, kinematics = vehicle_nodes(ros_context)
    maneuver = ManeuverNode(scenario=SCENARIO, context=ros_context, **ISOLATED,
                            parameter_overrides=params(use_sim_time=True, rate_hz=RATE_HZ,
                                                       hold_s=HOLD_S))
    recorder = RecorderNode(context=ros_context, **ISOLATED, parameter_overrides=params(
        use_sim_time=True, topics=["cmd_vel", "odom"], output=str(bag_dir),
        discovery_period_s=0.05))
    nodes = [plant, kinematics, maneuver, recorder]
    try:
        # The plant is spun last, once everything is matched: nothing moves before that.
        for node in (recorder, kinematics, maneuver):
            executor.add_node(node)
        spin_until(executor, lambda: set(recorder.recorded_topics) == {CMD_VEL, ODOM}
                   and matched((publisher(maneuver, CMD_VEL), 2),
                               *vehicle_matches(plant, kinematics)),
                   SETUP_TIMEOUT_S, "run A's nodes to match")
        start = time.monotonic()
        executor.add_node(plant)
        spin_until(executor, maneuver.done, RUN_TIMEOUT_S, "run A's scenario to finish")
        wall_s = time.monotonic() - start
        assert recorder.error is None, recorder.error
        # "lockstep" counts waits of > 1 s wall for the kinematics (a loaded machine): the
        # plant then publishes the same period again, which changes nothing in sim time.
        assert not set(plant.rejected_messages) - {"lockstep"}, plant.rejected_messages
        assert kinematics.rejected_messages == {}
    finally:
        for node in nodes:  # the recorder closes its bag here
            if node in executor.get_nodes():
                executor.remove_node(node)
            node.destroy_node()
        executor.shutdown(timeout_sec=1.0)
    return wall_s


def test_replayed_cmd_vel_reproduces_recorded_odometry_exactly(executor, ros_context, tmp_path):
    import rclpy

    bag_dir = tmp_path / "run_a"
    wall_a = run_a(ros_context, bag_dir)
    reader = BagReader(bag_dir)
    cmd_log_ns = [m.log_time_ns for m in reader.messages([CMD_VEL])]
    odom_a = odometry_by_stamp(deserialize_message(m.data, Odometry)
                               for m in reader.messages([ODOM]))
    # The recording starts at the plant's first /clock (period 1) with one command per period,
    # logged in the period it was published in: the premise of the replay's alignment rule.
    assert reader.start_time_ns == cmd_log_ns[0] == PERIOD_NS, (reader.start_time_ns,
                                                                cmd_log_ns[:3])
    assert np.all(np.diff(cmd_log_ns) == PERIOD_NS)
    assert len(cmd_log_ns) >= (SCENARIO.duration_s + HOLD_S) * RATE_HZ
    stamps_a = sorted(odom_a)
    assert np.all(np.diff(stamps_a) == PERIOD_NS) and stamps_a[0] == PERIOD_NS
    final_a = odom_a[stamps_a[-1]]
    assert math.hypot(final_a[0], final_a[1]) > 0.1, "run A did not move"

    # --- run B: fresh vehicle; the replay plays only /cmd_vel, following the plant's /clock.
    plant, kinematics = vehicle_nodes(ros_context)
    probe = rclpy.create_node("odom_probe", context=ros_context, namespace=NS)
    odom_msgs: list[Odometry] = []
    probe.create_subscription(Odometry, "odom", odom_msgs.append, QoSProfile(depth=1000))
    replay = ReplayNode(context=ros_context, **ISOLATED, parameter_overrides=params(
        use_sim_time=True, bag=str(bag_dir), topics=[CMD_VEL]))
    assert replay.config.follow_sim_time
    for node in (probe, kinematics, replay):
        executor.add_node(node)
    spin_until(executor, lambda: matched((replay.topic_publishers[CMD_VEL], 1),
                                         *vehicle_matches(plant, kinematics)),
               SETUP_TIMEOUT_S, "run B's nodes to match")
    start = time.monotonic()
    executor.add_node(plant)
    spin_until(executor, lambda: replay.finished.done() and odom_msgs
               and odom_msgs[-1].header.stamp.sec * 10**9 + odom_msgs[-1].header.stamp.nanosec
               >= stamps_a[-1], RUN_TIMEOUT_S, "run B to pass run A's last odometry stamp")
    wall_b = time.monotonic() - start
    assert replay.published == len(cmd_log_ns)
    assert replay.playback_start_ns == PERIOD_NS  # the plant's first /clock
    odom_b = odometry_by_stamp(odom_msgs)
    missing = sorted(set(stamps_a) - set(odom_b))
    assert not missing, f"run B has no odometry at {missing[:5]}"

    a = np.array([odom_a[s] for s in stamps_a])
    b = np.array([odom_b[s] for s in stamps_a])
    position_m = float(np.max(np.hypot(a[:, 0] - b[:, 0], a[:, 1] - b[:, 1])))
    yaw_rad = max(abs(math.remainder(yaw(ra) - yaw(rb), math.tau))
                  for ra, rb in zip(a, b, strict=True))
    print(f"replay reproduces {len(stamps_a)} odometry samples ({stamps_a[-1] * 1e-9:.2f} s "
          f"of sim time): max |position| difference {position_m:.3g} m, yaw {yaw_rad:.3g} rad; "
          f"wall time run A {wall_a:.1f} s, run B {wall_b:.1f} s")
    np.testing.assert_array_equal(b, a)
