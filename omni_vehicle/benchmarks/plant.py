"""Benchmark of the plant node: CPU share in real time, real-time factor as fast as possible.

Two numbers (medians), for docs/performance.md and ``omni-vehicle bench``:

1. **CPU share at real time**: a plant subprocess (``omni-vehicle plant``, dt 1 ms, 100 Hz
   publishing, real_time_factor 1) driven by a kinematics subprocess, with every output
   subscribed from this process; the plant's user + system CPU time is read from
   ``/proc/<pid>/stat`` in 1 s windows after a warm-up. Target <= 25 % of one core.
2. **As-fast-as-possible real-time factor**: kinematics + plant (real_time_factor 0,
   publish_clock) + the maneuver node, all in one process and one executor, on the paper's
   Fig. 14 manoeuvre (``config/maneuver_fig14.yaml``); sim time / wall time. Target >= 20.
   Measured with rclpy's EventsExecutor (what the node processes and the demo's vehicle loop
   use), its classic SingleThreadedExecutor, and in lockstep.

Run ``omni-vehicle bench --only plant`` (or ``python -m omni_vehicle.benchmarks.plant
[--quick]``); :func:`bench_results` returns the numbers.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

from omni_vehicle.benchmarks.process import (
    REPO,
    cpu_seconds,
    node_command,
    ros_env,
    stop_processes,
    use_ros_env,
)

CPU_TARGET_PCT = 25.0
RTF_TARGET = 20.0

# The names benchmarks/foxglove.py imports from here (it should import them from .process).


# --------------------------------------------------------------------------------------------
# 1. CPU share of the plant process at real time
# --------------------------------------------------------------------------------------------
def measure_cpu_share(duration_s: float = 10.0, warmup_s: float = 4.0) -> dict:
    """CPU share (% of one core) of a real-time plant process, in 1 s windows."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import Twist
    from nav_msgs.msg import Odometry
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    env = use_ros_env()
    ns = f"/bench_{os.getpid()}"
    quiet = {"env": env, "stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "cwd": REPO}
    plant = subprocess.Popen(node_command("plant", ns, dt_s=0.001, publish_rate_hz=100.0,
                                          real_time_factor=1.0), **quiet)
    kinematics = subprocess.Popen(node_command("kinematics", ns, cmd_vel_timeout_s=0.0), **quiet)
    ctx = Context()
    rclpy.init(context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    node = rclpy.create_node("bench_driver", namespace=ns, context=ctx)
    counts = {"joint_states": 0, "odom": 0}
    node.create_subscription(
        JointState,
        "joint_states",
        lambda m: counts.__setitem__("joint_states", counts["joint_states"] + 1),
        10,
    )
    node.create_subscription(
        Odometry, "odom", lambda m: counts.__setitem__("odom", counts["odom"] + 1), 10
    )
    node.create_subscription(Float64MultiArray, "traction", lambda m: None, 10)
    node.create_subscription(DiagnosticArray, "/diagnostics", lambda m: None, 10)
    cmd_pub = node.create_publisher(Twist, "cmd_vel", 10)
    executor.add_node(node)

    def spin(seconds: float, command: Twist) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            cmd_pub.publish(command)
            executor.spin_once(timeout_sec=0.05)

    command = Twist()
    command.linear.x = 0.2
    command.angular.z = 0.1
    shares = []
    try:
        spin(warmup_s, command)
        start_joint_states = counts["joint_states"]
        wall0, cpu0 = time.monotonic(), cpu_seconds(plant.pid)
        t_prev, c_prev = wall0, cpu0
        while time.monotonic() - wall0 < duration_s:
            spin(1.0, command)
            t, c = time.monotonic(), cpu_seconds(plant.pid)
            shares.append(100.0 * (c - c_prev) / (t - t_prev))
            t_prev, c_prev = t, c
        total = 100.0 * (c_prev - cpu0) / (t_prev - wall0)
        rate = (counts["joint_states"] - start_joint_states) / (t_prev - wall0)
    finally:
        stop_processes((kinematics, plant))
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    return {
        "plant_cpu_share_realtime_pct_median": statistics.median(shares),
        "plant_cpu_share_realtime_pct_max": max(shares),
        "plant_cpu_share_realtime_pct_mean": total,
        "plant_joint_states_rate_hz": rate,
        "cpu_windows": len(shares),
    }


# --------------------------------------------------------------------------------------------
# 2. As fast as possible, kinematics in the same process
# --------------------------------------------------------------------------------------------
def measure_fast_rtf(
    executor_kind: str = "single", lockstep: bool = False, deadline_s: float = 600.0
) -> dict:
    """Real-time factor of the whole manoeuvre at real_time_factor 0 in one process.

    The graph is the demo's vehicle loop without the recorder: the maneuver node (the paper's
    Fig. 14 scenario, heading from odom for its world-frame segments, 50 Hz), the kinematics
    node (``use_sim_time``) and the plant (real_time_factor 0, publish_clock), in one executor
    spun until the maneuver reports done (its 0.5 s hold included).
    """
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from omni_vehicle.nodes.kinematics import KinematicsNode
    from omni_vehicle.nodes.maneuver import ManeuverNode
    from omni_vehicle.nodes.plant import PlantNode

    use_ros_env()
    ctx = Context()
    rclpy.init(context=ctx)
    if executor_kind == "events":
        from rclpy.experimental import EventsExecutor

        executor = EventsExecutor(context=ctx)
    else:
        executor = SingleThreadedExecutor(context=ctx)
    ns = f"/bench_fast_{os.getpid()}_{time.monotonic_ns()}"
    sim_time = [Parameter("use_sim_time", value=True)]
    kinematics = KinematicsNode(context=ctx, namespace=ns, parameter_overrides=sim_time)
    maneuver = ManeuverNode(context=ctx, namespace=ns, parameter_overrides=sim_time)
    plant = PlantNode(
        context=ctx,
        namespace=ns,
        parameter_overrides=[
            Parameter("real_time_factor", value=0.0),
            Parameter("publish_clock", value=True),
            Parameter("lockstep", value=lockstep),
        ],
    )
    nodes = (plant, kinematics, maneuver)
    for node in nodes:
        executor.add_node(node)
    wall0 = time.perf_counter()
    cpu0 = time.process_time()
    deadline = wall0 + deadline_s
    try:
        while not maneuver.is_done and time.perf_counter() < deadline:
            executor.spin_until_future_complete(maneuver.done, timeout_sec=1.0)
        wall = time.perf_counter() - wall0
        cpu = time.process_time() - cpu0
        state = plant.simulator.state
        done = maneuver.is_done
    finally:
        for node in nodes:
            executor.remove_node(node)
            node.destroy_node()
        executor.shutdown(timeout_sec=1.0)
        rclpy.try_shutdown(context=ctx)
    if not done:
        raise RuntimeError(f"the manoeuvre did not finish within {deadline_s:g} s of wall time")
    sim = plant.sim_time_ns * 1e-9
    return {
        "rtf": sim / wall,
        "rtf_per_cpu_s": sim / cpu,
        "sim_s": sim,
        "wall_s": wall,
        "cpu_s": cpu,
        "scenario": maneuver.scenario.name,
        "final_pose": [float(v) for v in state.pose_world],
    }


def _fast_rtf_isolated(executor_kind: str, lockstep: bool, deadline_s: float = 600.0) -> dict:
    """:func:`measure_fast_rtf` in a fresh interpreter (no DDS or executor state shared)."""
    argv = [
        sys.executable,
        "-m",
        "omni_vehicle.benchmarks.plant",
        "--one-fast-run",
        executor_kind,
        "lockstep" if lockstep else "free",
        str(deadline_s),
    ]
    result = subprocess.run(
        argv, capture_output=True, text=True, env=ros_env(), cwd=REPO, timeout=deadline_s + 120.0
    )
    lines = [line for line in result.stdout.splitlines() if line.startswith("{")]
    if result.returncode != 0 or not lines:
        raise RuntimeError(f"fast run failed ({result.returncode}): {result.stderr[-2000:]}")
    return json.loads(lines[-1])


def host_speed_model_step_us() -> float:
    """One ``Simulator.step()`` (median of 5 x 2000, us): the host's speed at this moment.

    The shared host's speed changes by up to 2x over an hour; this pure-compute number, taken
    in the same run, says which speed the real-time factors below were measured at.
    """
    from omni_vehicle.model import Simulator, Vehicle

    sim = Simulator(Vehicle.default(), dt_s=0.001)
    sim.step(100)
    samples = []
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(2000):
            sim.step()
        samples.append((time.perf_counter() - t0) / 2000 * 1e6)
    return statistics.median(samples)


def bench_results(quick: bool = False) -> dict:
    """All plant benchmark numbers (medians over repeats); ``quick`` = shorter, fewer repeats."""
    repeats = 1 if quick else 3
    results: dict = {"quick": quick, "load_average_1min": os.getloadavg()[0]}
    results.update(
        measure_cpu_share(duration_s=4.0 if quick else 10.0, warmup_s=3.0 if quick else 4.0)
    )
    results["plant_cpu_target_pct"] = CPU_TARGET_PCT
    results["host_speed_model_step_us"] = host_speed_model_step_us()
    for label, kind, lockstep in (
        ("events_executor", "events", False),
        ("lockstep_events_executor", "events", True),
        ("single_threaded", "single", False),
    ):
        if quick and label != "events_executor":
            continue
        runs = [_fast_rtf_isolated(kind, lockstep) for _ in range(repeats)]
        results[f"fast_rtf_{label}_median"] = statistics.median(r["rtf"] for r in runs)
        results[f"fast_rtf_{label}_runs"] = [round(r["rtf"], 2) for r in runs]
        # sim seconds per CPU second of this process: what the wall-clock factor would be with
        # a core to itself (the machine is shared; wall-clock numbers move with its load)
        results[f"fast_rtf_{label}_per_cpu_median"] = statistics.median(
            r["rtf_per_cpu_s"] for r in runs
        )
        results["manoeuvre"] = f"{runs[0]['scenario']} ({runs[0]['sim_s']:.1f} s)"
    results["fast_rtf_target"] = RTF_TARGET
    return results


def main(argv: list[str] | None = None) -> int:
    """Print the benchmark numbers (JSON with ``--json``)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="shorter runs, one repeat")
    parser.add_argument("--json", action="store_true", help="print JSON")
    parser.add_argument(
        "--one-fast-run",
        nargs=3,
        metavar=("EXECUTOR", "MODE", "DEADLINE_S"),
        help=argparse.SUPPRESS,
    )
    args = parser.parse_args(argv)
    if args.one_fast_run:
        kind, mode, deadline_s = args.one_fast_run
        print(json.dumps(measure_fast_rtf(kind, mode == "lockstep", float(deadline_s))))
        return 0
    results = bench_results(quick=args.quick)
    if args.json:
        print(json.dumps(results, indent=2))
        return 0
    for key, value in results.items():
        text = f"{value:.2f}" if isinstance(value, float) else str(value)
        print(f"{key:45s} {text}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
