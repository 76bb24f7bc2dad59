"""cmd_vel -> pod_setpoints latency of a kinematics node in its own process.

The benchmark process plays the plant (``joint_states`` with every wheel along +x, at 50 Hz) and
the operator: it publishes one ``cmd_vel`` that alternates between two twists whose inverse
kinematics differ (:data:`TWIST_A`, :data:`TWIST_B`: the same forward speed, opposite yaw rates),
then waits for the first ``pod_setpoints`` whose velocities reflect it. Which twist a setpoint
message reflects is decided by the model's forward kinematics of the message itself (the sign of
the yaw rate it executes), so a scaled-down (joint-limited) setpoint still counts. The kinematics
node runs with acceleration limits of 100 m/s^2 and rad/s^2, so a switch needs one period.

The latency therefore includes the wait for the kinematics node's next control tick: up to one
period (10 ms at the default ``rate_hz`` 100, 5 ms on average), plus two DDS hops and the Python
callbacks. Numbers are printed, never asserted (``python -m omni_vehicle.benchmarks.latency``).

Also here, shared with :mod:`omni_vehicle.benchmarks.system`: the A/B classification of
setpoints (node processes: :mod:`omni_vehicle.benchmarks.process`).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import random
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from omni_vehicle.benchmarks.process import Processes, node_command, use_ros_env

#: The two commands alternated: (v_x, v_y, omega) in body axes; IK differs by the yaw rate.
TWIST_A = (0.1, 0.0, 0.05)
TWIST_B = (0.1, 0.0, -0.05)

#: Steering angles with every wheel along +x on the default vehicle (pods at (+-1, +-0.6)).
FORWARD_BETA = (
    -math.atan2(0.6, 1.0), -math.atan2(0.6, -1.0), -math.atan2(-0.6, -1.0),
    -math.atan2(-0.6, 1.0),
)

#: Kinematics parameters of the benchmarks: a switch of command is executed in one period.
FAST_KINEMATICS = {"max_linear_accel_mps2": 100.0, "max_angular_accel_radps2": 100.0}


def setpoint_sign(msg, vehicle) -> int:
    """+1 if a ``pod_setpoints`` message executes :data:`TWIST_A`'s yaw rate, -1 for B, else 0.

    The executed twist comes from the model's forward kinematics of the message's own steering
    positions and rates (a joint-limited, scaled-down twist keeps its sign).
    """
    from omni_vehicle.model import forward_kinematics
    from omni_vehicle.ros.conversions import JointLayout, MessageError

    layout = JointLayout(vehicle.n_pods)
    try:
        beta, _ = layout.read(msg, "position", joints="steer")
        beta_dot, phi_dot = layout.read(msg, "velocity")
    except MessageError:
        return 0
    twist, _ = forward_kinematics(vehicle, beta, beta_dot, phi_dot)
    omega = float(twist[2])
    if abs(omega) < 1e-3 * abs(TWIST_A[2]):
        return 0
    return 1 if omega > 0.0 else -1


def percentile(values: list[float], q: float) -> float:
    """The ``q``-th percentile (0-100) of ``values``, linear interpolation; NaN if empty."""
    return float(np.percentile(values, q)) if values else float("nan")


def latency_results(n: int = 200, rate_hz: float = 100.0, timeout_s: float = 120.0) -> dict:
    """Median and p99 latency (ms) from a distinct cmd_vel to the setpoints that reflect it.

    Parameters
    ----------
    n : int
        Number of command switches measured.
    rate_hz : float
        The kinematics node's control rate (the latency includes up to one period of it).
    timeout_s : float
        Wall-time budget for the whole measurement (a stuck graph fails, never hangs).

    Returns
    -------
    dict
        ``latency_p50_ms``, ``latency_p99_ms``, ``latency_max_ms``, ``latency_mean_ms``,
        ``samples``, ``missed`` (switches never answered within 1 s), ``kinematics_period_ms``.
    """
    import rclpy
    from geometry_msgs.msg import Twist
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import JointState

    from omni_vehicle.model import Vehicle
    from omni_vehicle.ros.conversions import JointLayout, array_to_twist

    env = use_ros_env()
    vehicle = Vehicle.default()
    layout = JointLayout(vehicle.n_pods)
    beta = np.array(FORWARD_BETA)
    ns = f"/latency_{os.getpid()}"
    latencies: list[float] = []
    missed = 0
    with tempfile.TemporaryDirectory(prefix="omni_latency_") as tmp, \
            Processes(Path(tmp), env) as procs:
        procs.start("kinematics", node_command(
            "kinematics", ns, rate_hz=rate_hz, cmd_vel_timeout_s=0.0, **FAST_KINEMATICS))
        ctx = Context()
        rclpy.init(context=ctx)
        ex = SingleThreadedExecutor(context=ctx)
        node = rclpy.create_node("latency_probe", namespace=ns, context=ctx)
        ex.add_node(node)
        cmd_pub = node.create_publisher(Twist, "cmd_vel", 10)
        joint_pub = node.create_publisher(JointState, "joint_states", 10)
        state = {"want": 0, "t_pub": 0.0, "answered": True}

        def on_setpoints(msg) -> None:
            t = time.perf_counter()
            if not state["answered"] and setpoint_sign(msg, vehicle) == state["want"]:
                latencies.append((t - state["t_pub"]) * 1e3)
                state["answered"] = True

        node.create_subscription(JointState, "pod_setpoints", on_setpoints, 100)
        node.create_timer(0.02, lambda: joint_pub.publish(layout.message(
            node.get_clock().now().to_msg(), position=(beta, np.zeros(vehicle.n_pods)))))
        deadline = time.monotonic() + timeout_s

        def spin_until(cond, limit_s: float) -> bool:
            end = min(time.monotonic() + limit_s, deadline)
            while not cond():
                if time.monotonic() > end or not procs.procs["kinematics"].alive():
                    return False
                ex.spin_once(timeout_sec=0.005)
            return True

        try:
            # Warm-up: the node follows A (proves the graph is connected).
            ready = {"ok": False}

            def connected() -> bool:
                cmd_pub.publish(array_to_twist(np.array(TWIST_A)))
                return ready["ok"]

            def mark(msg) -> None:
                if setpoint_sign(msg, vehicle) == 1:
                    ready["ok"] = True

            warm = node.create_subscription(JointState, "pod_setpoints", mark, 10)
            if not spin_until(connected, timeout_s):
                raise RuntimeError("the kinematics process never answered:\n"
                                   + procs.output("kinematics"))
            node.destroy_subscription(warm)
            sign = 1
            for _ in range(n):
                sign = -sign
                # Settle on the current command, then switch at a random phase of the tick.
                spin_until(lambda: False, random.uniform(0.01, 0.03))
                state.update(want=sign, t_pub=time.perf_counter(), answered=False)
                cmd_pub.publish(array_to_twist(np.array(TWIST_A if sign > 0 else TWIST_B)))
                if not spin_until(lambda: state["answered"], 1.0):
                    missed += 1
                    state["answered"] = True
                if time.monotonic() > deadline:
                    break
        finally:
            ex.remove_node(node)
            node.destroy_node()
            ex.shutdown(timeout_sec=1.0)
            rclpy.try_shutdown(context=ctx)
            procs.stop_all()
    return {
        "latency_p50_ms": round(percentile(latencies, 50), 3),
        "latency_p99_ms": round(percentile(latencies, 99), 3),
        "latency_max_ms": round(max(latencies), 3) if latencies else float("nan"),
        "latency_mean_ms": round(statistics.fmean(latencies), 3) if latencies else float("nan"),
        "samples": len(latencies),
        "missed": missed,
        "kinematics_period_ms": 1e3 / rate_hz,
        "note": "includes the wait for the next kinematics tick (up to one period)",
    }


def main(argv: list[str] | None = None) -> int:
    """``python -m omni_vehicle.benchmarks.latency [-n N] [--json]``."""
    p = argparse.ArgumentParser(prog="omni_vehicle.benchmarks.latency",
                                description="cmd_vel -> pod_setpoints latency")
    p.add_argument("-n", type=int, default=200, help="command switches measured (200)")
    p.add_argument("--rate-hz", type=float, default=100.0, help="kinematics rate_hz (100)")
    p.add_argument("--json", action="store_true", help="print JSON")
    args = p.parse_args(argv)
    result = latency_results(n=args.n, rate_hz=args.rate_hz)
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print(f"cmd_vel -> pod_setpoints latency ({result['samples']} switches, kinematics at "
              f"{args.rate_hz:g} Hz, includes up to one {result['kinematics_period_ms']:g} ms "
              f"period): p50 {result['latency_p50_ms']} ms, p99 {result['latency_p99_ms']} ms, "
              f"max {result['latency_max_ms']} ms, missed {result['missed']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
