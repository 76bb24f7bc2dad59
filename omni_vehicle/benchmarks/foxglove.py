"""Benchmark of the Foxglove bridge: its CPU at real time, and the plant's overruns beside it.

One real-time plant process (dt 1 ms, 100 Hz) driven by a kinematics process runs through three
windows of equal length, side by side in one run: without the bridge, with a bridge process and
one WebSocket client subscribed to every channel it advertises (all bridged topics, ``/tf``,
``/scene``), and without it again. Per window: the plant's step overruns (from its
``/diagnostics`` counter), the plant's CPU share, and in the bridge window the bridge's CPU share
(``/proc/<pid>/stat``), split by thread name (``python``: the executor's thread, where the
bridge's own code runs; ``dds.*``: Fast DDS's receive threads; ``tokio-rt-worker``: the SDK's
WebSocket server), and the frames (in all and per topic) and bytes the client received.
Target (issue 15): the bridge <= 10 % of one core, and no more plant overruns than without it.

Run ``omni-vehicle bench --only foxglove``; :func:`bench_results` returns the numbers, with the
host-speed reference ``host_speed_model_step_us`` (one ``Simulator.step()``, measured here).
"""

from __future__ import annotations

import json
import os
import socket
import struct
import subprocess
import threading
import time

from omni_vehicle.benchmarks.plant import host_speed_model_step_us
from omni_vehicle.benchmarks.process import (
    REPO,
    cpu_seconds,
    node_command,
    stop_processes,
    use_ros_env,
)

BRIDGE_CPU_TARGET_PCT = 10.0


def _threadcpu_seconds(pid: int) -> dict[str, float]:
    """User + system CPU time of each thread of a process by thread name (digits dropped), s."""
    from pathlib import Path

    out: dict[str, float] = {}
    for task in Path(f"/proc/{pid}/task").iterdir():
        try:
            name = (task / "comm").read_text().strip().rstrip("0123456789-.")
            fields = (task / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:  # the thread ended
            continue
        ticks = int(fields[11]) + int(fields[12])
        out[name] = out.get(name, 0.0) + ticks / os.sysconf("SC_CLK_TCK")
    return out


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class _Client:
    """A Foxglove WebSocket client subscribing to every advertised channel; counts frames."""

    def __init__(self, port: int, deadline_s: float = 20.0):
        from websockets.sync.client import connect

        end = time.monotonic() + deadline_s
        while True:
            try:
                self.ws = connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1"],
                                  open_timeout=5, max_size=None)
                break
            except OSError:
                if time.monotonic() > end:
                    raise
                time.sleep(0.2)  # the bridge process is still starting (not a test)
        self.frames = 0
        self.bytes = 0
        self.by_topic: dict[str, int] = {}
        self._topics: dict[int, str] = {}  # subscription id -> topic
        self._next_sub = 1
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()

    def _read(self):
        try:
            for message in self.ws:
                if isinstance(message, str):
                    op = json.loads(message)
                    if op.get("op") == "advertise":
                        subs = []
                        for ch in op["channels"]:
                            subs.append({"id": self._next_sub, "channelId": ch["id"]})
                            self._topics[self._next_sub] = ch["topic"].rsplit("/", 1)[-1]
                            self._next_sub += 1
                        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
                elif message[0] == 0x01:
                    sub, _ = struct.unpack_from("<IQ", message, 1)
                    topic = self._topics.get(sub, "?")
                    self.by_topic[topic] = self.by_topic.get(topic, 0) + 1
                    self.frames += 1
                    self.bytes += len(message)
        except Exception:  # noqa: BLE001 - closed at the end of the window
            return

    def close(self):
        self.ws.close()
        self._thread.join(timeout=5)


def bench_results(window_s: float = 10.0, warmup_s: float = 4.0) -> dict:
    """Plant overruns without / with / without the bridge, and the bridge's CPU share."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import Twist
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    from omni_vehicle.interfaces import VEHICLE_STATUS_NAME

    env = use_ros_env()  # this process and the plant and bridge it starts: loopback, own domain
    ns = f"/bench_fox_{os.getpid()}"

    def start(node: str, **params) -> subprocess.Popen:
        return subprocess.Popen(node_command(node, ns, **params), env=env,
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=REPO)

    results: dict = {"window_s": window_s, "load_average_1min": os.getloadavg()[0]}
    results["host_speed_model_step_us"] = host_speed_model_step_us()
    plant = start("plant", real_time_factor=1.0)
    kinematics = start("kinematics", cmd_vel_timeout_s=0.0)
    bridge = None
    ctx = Context()
    rclpy.init(context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    node = rclpy.create_node("bench_fox_driver", namespace=ns, context=ctx)
    overruns = {"value": None}

    def on_diag(msg: DiagnosticArray) -> None:
        for status in msg.status:
            if status.name == VEHICLE_STATUS_NAME:
                for kv in status.values:
                    if kv.key == "step_overruns":
                        overruns["value"] = int(kv.value)

    node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 10)
    cmd_pub = node.create_publisher(Twist, "cmd_vel", 10)
    executor.add_node(node)
    command = Twist()
    command.linear.x = 0.2
    command.angular.z = 0.1

    def spin(seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            cmd_pub.publish(command)
            executor.spin_once(timeout_sec=0.05)

    def window(label: str, extra_pid: int | None = None) -> None:
        o0 = overruns["value"]
        t0, c0 = time.monotonic(), cpu_seconds(plant.pid)
        e0 = cpu_seconds(extra_pid) if extra_pid else 0.0
        th0 = _threadcpu_seconds(extra_pid) if extra_pid else {}
        spin(window_s)
        t1, c1 = time.monotonic(), cpu_seconds(plant.pid)
        results[f"{label}_plant_overruns"] = (overruns["value"] or 0) - (o0 or 0)
        results[f"{label}_plant_cpu_pct"] = round(100.0 * (c1 - c0) / (t1 - t0), 2)
        if extra_pid:
            results[f"{label}_bridge_cpu_pct"] = round(
                100.0 * (cpu_seconds(extra_pid) - e0) / (t1 - t0), 2)
            th1 = _threadcpu_seconds(extra_pid)
            results[f"{label}_bridge_threads_cpu_pct"] = {
                name: round(100.0 * (sec - th0.get(name, 0.0)) / (t1 - t0), 1)
                for name, sec in sorted(th1.items()) if sec > th0.get(name, 0.0)}

    client = None
    try:
        end = time.monotonic() + 60.0  # process start-up: imports, compiled kernels, discovery
        while overruns["value"] is None and time.monotonic() < end:
            spin(0.2)
        if overruns["value"] is None:
            raise RuntimeError("the plant's /diagnostics did not arrive within 60 s")
        spin(warmup_s)
        window("without_bridge")
        port = _free_port()
        bridge = start("foxglove", port=port)
        client = _Client(port)
        spin(warmup_s)
        f0, b0, by0 = client.frames, client.bytes, dict(client.by_topic)
        window("with_bridge", bridge.pid)
        results["with_bridge_client_frames_per_s"] = round((client.frames - f0) / window_s, 1)
        results["with_bridge_client_frames_per_s_by_topic"] = {
            topic: round((n - by0.get(topic, 0)) / window_s, 1)
            for topic, n in sorted(client.by_topic.items())}
        results["with_bridge_client_kB_per_s"] = round((client.bytes - b0) / window_s / 1e3, 1)
        client.close()
        client = None
        stop_processes((bridge,))
        bridge = None
        spin(1.0)
        window("without_bridge_again")
    finally:
        if client is not None:
            client.close()
        stop_processes((bridge, kinematics, plant))
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    results["bridge_cpu_target_pct"] = BRIDGE_CPU_TARGET_PCT
    return results


if __name__ == "__main__":
    print(json.dumps(bench_results(), indent=2))
