"""The node suite under load, across processes, and its as-fast-as-possible real-time factor.

Load run (:func:`run_load`, numbers from :func:`load_results`): plant (real time, wall clock),
kinematics and recorder each in their own process; three *flood* processes (``python -m
omni_vehicle.benchmarks.system flood ...``, :func:`flood`) publish ``cmd_vel`` at 1 kHz each with
QoS reliable, transient local, keep-last 10000 (the recorder's default ``qos_depth`` is 10000
too: a reliable keep-last writer overwrites unacknowledged samples once its history is full, so
the history must cover the longest stall of a CPU-starved subscriber, here 10 s), after both
subscribers (recorder and kinematics) have matched, and wait for every message to be
acknowledged before they exit. Transient local because matching is not symmetric: a writer
counts a reader as matched as soon as it has discovered it, but the reader may discover the
writer later (on a loaded host, hundreds of ms later), and a volatile reader drops what was
sent before; with transient local on both sides (the recorder requests it where every publisher
does, as rosbag2 does) that first stretch comes from the writer's history.
Each command is numbered (``linear.z`` = index, ``angular.x`` = flood id; both
ignored by the planar kinematics), so the recorder's loss is exact: messages published minus
distinct (id, index) pairs in the bag. The commands alternate every ``switch_s`` between the two
twists of :mod:`omni_vehicle.benchmarks.latency` (all floods switch on the same wall-clock
boundaries), which gives the cmd_vel -> pod_setpoints latency under load: from the first
publication of a new twist by any flood to the first setpoint message reflecting it (includes
up to one kinematics period). Plant overruns come from its ``/diagnostics`` vehicle status
(``step_overruns``: timer calls that had to catch up more than one period, per period run).

Real-time factor (:func:`realtime_factor_results`): the one-process demo (kinematics, plant in
lockstep as fast as possible, recorder, manoeuvre) on the paper's full manoeuvre; sim time over
wall time of the run (report excluded). :func:`system_results` gives both to
``omni-vehicle bench``.

The plant's CPU share at real time is ``omni_vehicle.benchmarks.plant``'s ``measure_cpu_share`` (not
repeated here). ``python -m omni_vehicle.benchmarks.system [load|rtf|all] [--json]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import signal
import sys
import tempfile
import time
from pathlib import Path

from omni_vehicle.benchmarks.latency import (
    FAST_KINEMATICS,
    TWIST_A,
    TWIST_B,
    percentile,
    setpoint_sign,
)
from omni_vehicle.benchmarks.process import Processes, node_command, use_ros_env

#: Topics the load run records.
LOAD_TOPICS = ("cmd_vel", "pod_setpoints", "joint_states", "odom")
#: QoS depth of the floods' publishers and of the recorder's subscriptions (10 s at 1 kHz).
FLOOD_DEPTH = 10000
#: The plant's publish_rate_hz in the load run (its default): periods per second of sim time.
PLANT_RATE_HZ = 100.0


# --------------------------------------------------------------------------------------------
# The flood publisher (run as its own process)
# --------------------------------------------------------------------------------------------
def flood(namespace: str, flood_id: int, rate_hz: float, duration_s: float, switch_s: float,
          expect_subscribers: int, go_file: str = "", wait_s: float = 120.0) -> dict:
    """Publish numbered ``cmd_vel`` at ``rate_hz`` for ``duration_s``; return what was sent.

    Waits (up to ``wait_s``) for ``expect_subscribers`` matched subscriptions, prints
    ``FLOOD_READY``, then waits for ``go_file`` to exist (the orchestrator creates it once every
    flood is ready, so that all of them publish at the same time; '' = no wait), publishes
    from a 1 ms steady timer that catches up by the wall clock (the average rate is exact even
    when the timer is late), then waits for every message to be acknowledged.

    Returns
    -------
    dict
        ``id``, ``published``, ``t_start``/``t_end`` (``time.time()``), ``acked`` (bool),
        ``phase_first_publish``: {phase index: time.time() of its first message}.
    """
    import rclpy
    from geometry_msgs.msg import Twist
    from rclpy.clock import Clock, ClockType
    from rclpy.context import Context
    from rclpy.duration import Duration
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    ctx = Context()
    rclpy.init(context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    node = rclpy.create_node(f"flood_{flood_id}", namespace=namespace, context=ctx)
    ex.add_node(node)
    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=FLOOD_DEPTH,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
    pub = node.create_publisher(Twist, "cmd_vel", qos)
    result = {"id": flood_id, "published": 0, "t_start": None, "t_end": None, "acked": False,
              "phase_first_publish": {}}
    try:
        end = time.monotonic() + wait_s
        while pub.get_subscription_count() < expect_subscribers:
            if time.monotonic() > end:
                result["error"] = (f"only {pub.get_subscription_count()} of "
                                   f"{expect_subscribers} subscribers matched in {wait_s} s")
                return result
            ex.spin_once(timeout_sec=0.05)
        print("FLOOD_READY", flush=True)
        while go_file and not os.path.exists(go_file):
            if time.monotonic() > end:
                result["error"] = f"no go signal ({go_file}) within {wait_s} s"
                return result
            ex.spin_once(timeout_sec=0.005)
        msg = Twist()
        msg.angular.x = float(flood_id)
        t0 = time.monotonic()
        result["t_start"] = time.time()
        first = result["phase_first_publish"]

        def on_timer() -> None:
            due = min(int((time.monotonic() - t0) * rate_hz) + 1, int(duration_s * rate_hz))
            while result["published"] < due:
                now = time.time()
                phase = int(now / switch_s)
                twist = TWIST_A if phase % 2 == 0 else TWIST_B
                msg.linear.x, msg.linear.y, msg.angular.z = twist
                msg.linear.z = float(result["published"])
                pub.publish(msg)
                first.setdefault(phase, now)
                result["published"] += 1

        node.create_timer(0.001, on_timer, clock=Clock(clock_type=ClockType.STEADY_TIME))
        target = int(duration_s * rate_hz)
        while result["published"] < target:
            ex.spin_once(timeout_sec=0.01)
        result["t_end"] = time.time()
        # generous: a CPU-starved subscriber (2 cores, 6 processes) may take seconds to catch up
        result["acked"] = bool(pub.wait_for_all_acked(Duration(seconds=30.0)))
        return result
    finally:
        ex.remove_node(node)
        node.destroy_node()
        ex.shutdown(timeout_sec=1.0)
        rclpy.try_shutdown(context=ctx)


def _flood_main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(prog="omni_vehicle.benchmarks.system flood")
    p.add_argument("--namespace", required=True)
    p.add_argument("--id", type=int, required=True)
    p.add_argument("--rate-hz", type=float, default=1000.0)
    p.add_argument("--duration-s", type=float, default=10.0)
    p.add_argument("--switch-s", type=float, default=0.2)
    p.add_argument("--expect-subscribers", type=int, default=2)
    p.add_argument("--go-file", default="")
    a = p.parse_args(argv)
    try:
        result = flood(a.namespace, a.id, a.rate_hz, a.duration_s, a.switch_s,
                       a.expect_subscribers, a.go_file)
    except KeyboardInterrupt:
        return 130
    print("FLOOD_RESULT " + json.dumps(result), flush=True)
    return 0 if "error" not in result else 1


# --------------------------------------------------------------------------------------------
# The load run
# --------------------------------------------------------------------------------------------
@dataclasses.dataclass
class LoadRun:
    """Raw facts of one load run (the test asserts on them, :func:`load_results` sums them)."""

    floods: list[dict]
    #: Distinct (flood id, index) pairs of cmd_vel in the bag, and all cmd_vel messages.
    recorded_pairs: set
    recorded_cmd_vel: int
    #: Messages per topic in the bag.
    bag_counts: dict
    #: (DDS receive time, time.time() base; message) of pod_setpoints / joint_states here.
    setpoints: list
    joint_states: list
    #: (time.time() at receipt, values) of the plant's vehicle status.
    plant_status: list
    exit_codes: dict
    logs: dict
    bag_dir: Path

    @property
    def published(self) -> int:
        return sum(f["published"] for f in self.floods)

    @property
    def window(self) -> tuple[float, float]:
        """Wall-clock interval (time.time()) during which every flood was publishing."""
        return (max(f["t_start"] for f in self.floods), min(f["t_end"] for f in self.floods))


def _received_s(info) -> float:
    """DDS receive time of a message (``time.time()`` seconds), or now if rmw gave none."""
    stamp = info.get("received_timestamp") if isinstance(info, dict) else None
    return stamp * 1e-9 if stamp else time.time()


def _wait(ex, condition, timeout_s: float, what: str, procs: Processes, watch=()) -> None:
    end = time.monotonic() + timeout_s
    while not condition():
        for name in watch:
            if name in procs.procs and not procs.procs[name].alive():
                raise RuntimeError(f"{name} exited while waiting for {what}:\n"
                                   f"{procs.output(name)}")
        if time.monotonic() > end:
            raise RuntimeError(f"timed out after {timeout_s} s waiting for {what}")
        ex.spin_once(timeout_sec=0.01)


def run_load(out_dir: Path, duration_s: float = 10.0, n_floods: int = 3,
             rate_hz: float = 1000.0, switch_s: float = 0.2, namespace: str | None = None,
             startup_timeout_s: float = 120.0) -> LoadRun:
    """Run plant, kinematics, recorder and ``n_floods`` flood processes; collect the facts."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import Twist
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState

    from omni_vehicle.bag import BagReader
    from omni_vehicle.interfaces import VEHICLE_STATUS_NAME
    from omni_vehicle.ros.diagnostics import status_values

    env = use_ros_env()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    ns = namespace or f"/load_{os.getpid()}"
    bag_dir = out_dir / "bag"
    setpoints: list = []
    joint_states: list = []
    plant_status: list = []

    def on_diagnostics(msg) -> None:
        for s in msg.status:
            if s.name == VEHICLE_STATUS_NAME:
                plant_status.append((time.time(), status_values(s)))

    ctx = Context()
    rclpy.init(context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    node = rclpy.create_node("load_probe", namespace=ns, context=ctx)
    ex.add_node(node)
    # Receipt times are the DDS receive stamps (system clock, like the floods' time.time()):
    # the probe's own executor delay under load is not the kinematics node's latency.
    node.create_subscription(JointState, "pod_setpoints",
                             lambda m, info: setpoints.append((_received_s(info), m)), 1000)
    node.create_subscription(JointState, "joint_states",
                             lambda m, info: joint_states.append((_received_s(info), m)), 1000)
    node.create_subscription(DiagnosticArray, "/diagnostics", on_diagnostics, 100)
    floods: list[dict] = []
    logs: dict = {}
    try:
        with Processes(out_dir, env) as procs:
            procs.start("plant", node_command("plant", ns, real_time_factor=1.0,
                                              publish_rate_hz=PLANT_RATE_HZ))
            procs.start("kinematics", node_command("kinematics", ns, **FAST_KINEMATICS))
            procs.start("recorder", node_command(
                "recorder", ns, output=bag_dir, topics=list(LOAD_TOPICS),
                qos_depth=FLOOD_DEPTH, discovery_period_s=0.05))
            suite = ("plant", "kinematics", "recorder")
            _wait(ex, lambda: setpoints and joint_states and all(
                f"recording {ns}/{t} " in procs.output("recorder") for t in LOAD_TOPICS[1:]),
                startup_timeout_s, "plant, kinematics and recorder to be up", procs, suite)
            flood_names = [f"flood{i}" for i in range(n_floods)]
            go_file = out_dir / "go"
            for i, name in enumerate(flood_names):
                procs.start(name, [
                    sys.executable, "-m", "omni_vehicle.benchmarks.system", "flood",
                    "--namespace", ns, "--id", str(i), "--rate-hz", str(rate_hz),
                    "--duration-s", str(duration_s), "--switch-s", str(switch_s),
                    "--expect-subscribers", "2", "--go-file", str(go_file)])
            _wait(ex, lambda: all("FLOOD_READY" in procs.output(n) for n in flood_names),
                  startup_timeout_s, "every flood to match both subscribers", procs,
                  suite + tuple(flood_names))
            go_file.touch()  # all floods start within a few ms of each other
            _wait(ex, lambda: all(not procs.procs[n].alive() for n in flood_names),
                  startup_timeout_s + duration_s + 30.0, "the floods to finish", procs, suite)
            # The recorder has every acknowledged message; a last spin lets the probe settle.
            exit_codes = {}
            for name in flood_names:
                exit_codes[name] = procs.stop(name)
                lines = [ln for ln in procs.output(name).splitlines()
                         if ln.startswith("FLOOD_RESULT ")]
                if not lines:
                    raise RuntimeError(f"{name} printed no result:\n{procs.output(name)}")
                floods.append(json.loads(lines[-1][len("FLOOD_RESULT "):]))
            for name in ("recorder", "kinematics", "plant"):
                logs[name] = procs.output(name)
                exit_codes[name] = procs.stop(name, signal.SIGINT)
                logs[name] = procs.output(name)
    finally:
        ex.remove_node(node)
        node.destroy_node()
        ex.shutdown(timeout_sec=1.0)
        rclpy.try_shutdown(context=ctx)
    for f in floods:
        if "error" in f:
            raise RuntimeError(f"flood {f['id']}: {f['error']}")
    reader = BagReader(bag_dir)
    pairs = set()
    recorded = 0
    for m in reader.messages([f"{ns}/cmd_vel"]):
        msg = deserialize_message(m.data, Twist)
        pairs.add((int(msg.angular.x), int(msg.linear.z)))
        recorded += 1
    counts = {name: info.count for name, info in reader.topics.items()}
    return LoadRun(floods, pairs, recorded, counts, setpoints, joint_states, plant_status,
                   exit_codes, logs, bag_dir)


def load_latencies(run: LoadRun, switch_s: float = 0.2) -> list[float]:
    """cmd_vel -> pod_setpoints latencies (ms) of the twist switches inside the load window."""
    from omni_vehicle.model import Vehicle

    vehicle = Vehicle.default()
    start, end = run.window
    firsts: dict[int, float] = {}
    for f in run.floods:
        for phase, t in f["phase_first_publish"].items():
            phase = int(phase)
            firsts[phase] = min(t, firsts.get(phase, t))
    signs = [(t, setpoint_sign(m, vehicle)) for t, m in run.setpoints]
    latencies = []
    for phase in sorted(firsts):
        t_switch = firsts[phase]
        if t_switch < start + switch_s or t_switch > end - switch_s:
            continue  # the first (partial) phase and the tail are not switches under load
        want = 1 if phase % 2 == 0 else -1
        t_next = firsts.get(phase + 1, t_switch + 2 * switch_s)
        hit = next((t for t, s in signs if t >= t_switch and s == want), None)
        if hit is not None and hit < t_next:
            latencies.append((hit - t_switch) * 1e3)
    return latencies


def _status_number(status: dict, key: str) -> float:
    try:
        return float(status[key])
    except (KeyError, ValueError):
        return float("nan")


def load_results(duration_s: float = 10.0, n_floods: int = 3, rate_hz: float = 1000.0) -> dict:
    """Plant overruns %, recorder loss, kinematics latency under ``n_floods`` cmd_vel floods.

    Returns
    -------
    dict
        ``published``, ``recorded``, ``recorder_lost``, ``recorder_duplicates``,
        ``plant_overruns_pct`` (overrun timer calls per period run during the floods),
        ``plant_overruns``, ``plant_lost_time_s``, ``plant_real_time_factor``,
        ``latency_p50_ms``, ``latency_p99_ms``, ``latency_samples``,
        ``setpoints_per_s`` and ``joint_states_per_s`` received during the floods,
        ``exit_codes``.
    """
    with tempfile.TemporaryDirectory(prefix="omni_load_") as tmp:
        run = run_load(Path(tmp), duration_s=duration_s, n_floods=n_floods, rate_hz=rate_hz)
    start, end = run.window
    span = max(end - start, 1e-9)
    # The statuses just before and just after the floods bracket the loaded periods.
    before = [v for t, v in run.plant_status if t <= start] or [run.plant_status[0][1]]
    after = [v for t, v in run.plant_status if t >= end] or [run.plant_status[-1][1]]
    first, last = before[-1], after[0]
    periods = (_status_number(last, "sim_time_s") - _status_number(first, "sim_time_s"))
    periods *= PLANT_RATE_HZ
    overruns = _status_number(last, "step_overruns") - _status_number(first, "step_overruns")
    latencies = load_latencies(run)
    return {
        "floods": n_floods,
        "flood_rate_hz": rate_hz,
        "duration_s": duration_s,
        "published": run.published,
        "recorded": len(run.recorded_pairs),
        "recorder_lost": run.published - len(run.recorded_pairs),
        "recorder_duplicates": run.recorded_cmd_vel - len(run.recorded_pairs),
        "plant_overruns": int(overruns),
        "plant_overruns_pct": round(100.0 * overruns / periods, 3) if periods > 0 else None,
        "plant_lost_time_s": _status_number(last, "lost_time_s"),
        "plant_real_time_factor": _status_number(last, "real_time_factor"),
        "latency_p50_ms": round(percentile(latencies, 50), 3),
        "latency_p99_ms": round(percentile(latencies, 99), 3),
        "latency_samples": len(latencies),
        "setpoints_per_s": round(sum(start <= t <= end for t, _ in run.setpoints) / span, 1),
        "joint_states_per_s": round(sum(start <= t <= end for t, _ in run.joint_states) / span,
                                    1),
        "exit_codes": run.exit_codes,
    }


# --------------------------------------------------------------------------------------------
# Real-time factor of the node suite
# --------------------------------------------------------------------------------------------
def realtime_factor_results(scenario=None) -> dict:
    """As-fast-as-possible real-time factor of the node suite on the paper's manoeuvre.

    The one-process demo (:func:`omni_vehicle.demo.run_demo`, lockstep, recorder included, no
    report): ``sim_time_s / wall_time_s``.
    """
    use_ros_env()
    from omni_vehicle.demo import run_demo

    with tempfile.TemporaryDirectory(prefix="omni_rtf_") as tmp:
        result = run_demo(Path(tmp) / "demo", scenario, report=False)
    return {
        "sim_time_s": round(result.sim_time_s, 3),
        "wall_time_s": round(result.wall_time_s, 3),
        "suite_real_time_factor": round(result.sim_time_s / max(result.wall_time_s, 1e-9), 2),
    }


def system_results(quick: bool = False) -> dict:
    """Both system numbers for ``omni-vehicle bench``: real-time factor and the flood.

    ``quick``: the first 10 s of the manoeuvre and a 3 s flood instead of the whole manoeuvre
    and 10 s.
    """
    scenario = None
    if quick:
        from omni_vehicle.demo import truncate_scenario
        from omni_vehicle.scenario import Scenario

        scenario = truncate_scenario(Scenario.default(), 10.0)
    return {
        "realtime_factor": realtime_factor_results(scenario),
        "load": load_results(duration_s=3.0 if quick else 10.0),
    }


def main(argv: list[str] | None = None) -> int:
    """``python -m omni_vehicle.benchmarks.system [load|rtf|all|flood ...] [--json]``."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] == "flood":
        return _flood_main(argv[1:])
    p = argparse.ArgumentParser(prog="omni_vehicle.benchmarks.system")
    p.add_argument("what", nargs="?", choices=("load", "rtf", "all"), default="all")
    p.add_argument("--duration-s", type=float, default=10.0, help="load duration (10 s)")
    p.add_argument("--json", action="store_true", help="print JSON")
    args = p.parse_args(argv)
    results = {}
    if args.what in ("load", "all"):
        results["load"] = load_results(duration_s=args.duration_s)
    if args.what in ("rtf", "all"):
        results["realtime_factor"] = realtime_factor_results()
    if args.json:
        print(json.dumps(results, indent=2))
        return 0
    if "load" in results:
        r = results["load"]
        print(f"load: {r['floods']} x {r['flood_rate_hz']:g} Hz cmd_vel for {r['duration_s']:g} s")
        print(f"  recorder: {r['recorded']} of {r['published']} recorded, lost "
              f"{r['recorder_lost']}")
        print(f"  plant: overruns {r['plant_overruns_pct']} % ({r['plant_overruns']}), lost "
              f"time {r['plant_lost_time_s']} s, real-time factor {r['plant_real_time_factor']}")
        print(f"  kinematics: cmd_vel -> pod_setpoints p50 {r['latency_p50_ms']} ms, p99 "
              f"{r['latency_p99_ms']} ms ({r['latency_samples']} switches, includes up to one "
              f"10 ms period); {r['setpoints_per_s']} setpoints/s")
    if "realtime_factor" in results:
        r = results["realtime_factor"]
        print(f"node suite as fast as possible: {r['sim_time_s']} s simulated in "
              f"{r['wall_time_s']} s = {r['suite_real_time_factor']} x real time")
    return 0


if __name__ == "__main__":
    sys.exit(main())
