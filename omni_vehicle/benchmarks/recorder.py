"""Recorder benchmark: joint_states at 1 kHz plus odom, traction and diagnostics at 100 Hz.

A recorder process (``python -m omni_vehicle.nodes.recorder``, default parameters: zstd,
0.5 s flush) records what an in-process publisher sends for ``duration_s``; the publisher
catches up on every 1 ms timer tick, so the average rates are exact. Reported: messages
published and recorded per topic (lost = difference; the target is 0), the recorder's CPU
(from ``/proc/<pid>/stat``, per-second samples: median and max, 100 % = one core), bag bytes
per second, and the achieved publish rates. Before counting, every topic is published until it
has reached the bag on disk (so both ends of every DDS match are up); only messages published
after that (by their DDS source timestamp) are counted.

Usage::

    .venv/bin/python -m omni_vehicle.benchmarks.recorder            # 60 s
    .venv/bin/python -m omni_vehicle.benchmarks.recorder --quick    # 5 s
    .venv/bin/python -m omni_vehicle.benchmarks.recorder 20 --json

``bench_results(duration_s) -> dict`` is the entry point for ``omni-vehicle bench``.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from omni_vehicle.benchmarks.process import cpu_seconds, use_ros_env

JOINT_RATE_HZ = 1000.0
SLOW_RATE_HZ = 100.0
N_PODS = 4
TOPICS = ("joint_states", "odom", "traction", "diagnostics")


def _messages():
    """Builders of one message per topic (sizes like the plant's, 4 pods)."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension

    names = [f"pod{i + 1}_{kind}" for i in range(N_PODS) for kind in ("steer", "wheel")]

    def joint_states(stamp, k):
        msg = JointState(name=names)
        msg.header.stamp = stamp
        msg.position = [0.001 * k + j for j in range(2 * N_PODS)]
        msg.velocity = [0.5] * (2 * N_PODS)
        msg.effort = [1.25] * (2 * N_PODS)
        return msg

    def odom(stamp, k):
        msg = Odometry(child_frame_id="base_link")
        msg.header.stamp, msg.header.frame_id = stamp, "odom"
        msg.pose.pose.position.x = 0.01 * k
        return msg

    def traction(stamp, k):
        msg = Float64MultiArray(data=[float(k)] * (N_PODS * 8))
        msg.layout.dim = [MultiArrayDimension(label="pod", size=N_PODS, stride=N_PODS * 8),
                          MultiArrayDimension(label="field", size=8, stride=8)]
        return msg

    def diagnostics(stamp, k):
        msg = DiagnosticArray()
        msg.header.stamp = stamp
        msg.status = [DiagnosticStatus(name=f"omni_vehicle/pod{i + 1}/traction", message="ok",
                                       values=[KeyValue(key="utilization", value=str(k))])
                      for i in range(N_PODS)]
        return msg

    classes = {"joint_states": JointState, "odom": Odometry, "traction": Float64MultiArray,
               "diagnostics": DiagnosticArray}
    return classes, {"joint_states": joint_states, "odom": odom, "traction": traction,
                     "diagnostics": diagnostics}


def bench_results(duration_s: float = 60.0, compression: str = "zstd",
                  keep_bag: str | None = None) -> dict:
    """Run the benchmark for ``duration_s`` of publishing; return the numbers.

    Returns
    -------
    dict
        ``duration_s``, ``published`` and ``recorded`` (per topic), ``lost`` (total),
        ``publish_rate_hz`` (per topic), ``recorder_cpu_percent_median``,
        ``recorder_cpu_percent_max``, ``recorder_cpu_percent_mean``, ``bag_bytes``,
        ``bytes_per_s``, ``messages_per_s``, ``compression``, ``recorder_exit_status``,
        ``bag_complete``. ``keep_bag``: a directory to copy the recorded bag to.
    """
    use_ros_env()
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile

    from omni_vehicle.bag import BagError, BagReader

    namespace = f"/bench{os.getpid()}"
    with tempfile.TemporaryDirectory(prefix="bench_recorder_") as tmp:
        bag_dir = Path(tmp) / "bag"
        topic_names = {t: f"{namespace}/{t}" for t in TOPICS}
        cmd = [sys.executable, "-m", "omni_vehicle.nodes.recorder", "--ros-args",
               "-p", f"topics:=[{','.join(topic_names.values())}]", "-p", f"output:={bag_dir}",
               "-p", f"compression:={compression}", "-p", "discovery_period_s:=0.1"]
        log = open(Path(tmp) / "recorder.log", "wb")  # noqa: SIM115 - closed below
        proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=log,
                                stderr=subprocess.STDOUT, start_new_session=True)
        context = Context()
        rclpy.init(context=context)
        try:
            node = rclpy.create_node("bench_source", context=context)
            executor = SingleThreadedExecutor(context=context)
            executor.add_node(node)
            classes, builders = _messages()
            qos = QoSProfile(depth=1000)
            pubs = {t: node.create_publisher(classes[t], topic_names[t], qos) for t in TOPICS}
            deadline = time.monotonic() + 60.0
            while not all(p.get_subscription_count() >= 1 for p in pubs.values()):
                if time.monotonic() > deadline or proc.poll() is not None:
                    raise RuntimeError("recorder did not subscribe within 60 s:\n"
                                       + (Path(tmp) / "recorder.log").read_text())
                executor.spin_once(timeout_sec=0.05)
            # Warm up until every topic has reached the disk: both ends of every DDS match
            # are then up, and only what is published after that is counted.
            warm = {t: 0 for t in TOPICS}
            deadline = time.monotonic() + 60.0
            next_poll = time.monotonic()
            while True:
                if time.monotonic() > deadline or proc.poll() is not None:
                    raise RuntimeError("recorder recorded nothing within 60 s:\n"
                                       + (Path(tmp) / "recorder.log").read_text())
                stamp = node.get_clock().now().to_msg()
                for topic in TOPICS:
                    pubs[topic].publish(builders[topic](stamp, -1))
                    warm[topic] += 1
                executor.spin_once(timeout_sec=0.02)
                if time.monotonic() >= next_poll:
                    next_poll = time.monotonic() + 0.25
                    try:
                        on_disk = BagReader(bag_dir).topics
                    except BagError:
                        continue
                    if all(on_disk.get(n) and on_disk[n].count for n in topic_names.values()):
                        break
            measure_start_ns = time.time_ns()  # DDS source timestamps use the same clock
            published = dict.fromkeys(TOPICS, 0)
            rates = {t: JOINT_RATE_HZ if t == "joint_states" else SLOW_RATE_HZ for t in TOPICS}
            cpu_samples: list[float] = []
            start = time.monotonic()
            cpu_start = last_cpu = cpu_seconds(proc.pid)
            last_sample = start

            def tick() -> None:
                nonlocal last_cpu, last_sample
                now = time.monotonic()
                elapsed = min(now - start, duration_s)
                stamp = node.get_clock().now().to_msg()
                for topic in TOPICS:
                    due = int(elapsed * rates[topic]) + 1
                    while published[topic] < due:
                        pubs[topic].publish(builders[topic](stamp, published[topic]))
                        published[topic] += 1
                if now - last_sample >= 1.0:
                    cpu = cpu_seconds(proc.pid)
                    cpu_samples.append(100.0 * (cpu - last_cpu) / (now - last_sample))
                    last_cpu, last_sample = cpu, now

            timer = node.create_timer(0.001, tick)
            while time.monotonic() - start < duration_s:
                executor.spin_once(timeout_sec=0.01)
            tick()
            timer.cancel()
            wall = time.monotonic() - start
            cpu_total = cpu_seconds(proc.pid) - cpu_start
            drain_until = time.monotonic() + 1.5  # let the last flush period reach the disk
            while time.monotonic() < drain_until:
                executor.spin_once(timeout_sec=0.05)
            proc.send_signal(signal.SIGINT)
            status = proc.wait(timeout=60)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
            log.close()
            rclpy.try_shutdown(context=context)
        reader = BagReader(bag_dir)
        names = {n: t for t, n in topic_names.items()}
        recorded = dict.fromkeys(TOPICS, 0)
        for msg in reader.messages():
            if msg.publish_time_ns >= measure_start_ns and msg.topic in names:
                recorded[names[msg.topic]] += 1
        bag_bytes = sum(f.stat().st_size for f in bag_dir.iterdir())
        if keep_bag:
            shutil.copytree(bag_dir, keep_bag)
    total = sum(published.values())
    return {
        "duration_s": round(wall, 3),
        "compression": compression,
        "published": published,
        "recorded": recorded,
        "lost": total - sum(recorded.values()),
        "publish_rate_hz": {t: round(published[t] / wall, 1) for t in TOPICS},
        "messages_per_s": round(total / wall, 1),
        "recorder_cpu_percent_median": round(statistics.median(cpu_samples), 1)
        if cpu_samples else round(100.0 * cpu_total / wall, 1),
        "recorder_cpu_percent_max": round(max(cpu_samples), 1) if cpu_samples else None,
        "recorder_cpu_percent_mean": round(100.0 * cpu_total / wall, 1),
        "bag_bytes": bag_bytes,
        "bytes_per_s": round(bag_bytes / wall),
        "recorder_exit_status": status,
        "bag_complete": reader.complete,
    }


def main(argv: list[str] | None = None) -> int:
    """Command line: ``bench_recorder.py [duration_s] [--quick] [--compression C] [--json]``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("duration_s", nargs="?", type=float, default=60.0)
    parser.add_argument("--quick", action="store_true", help="5 s instead of the duration")
    parser.add_argument("--compression", default="zstd", choices=["zstd", "lz4", "none"])
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--keep-bag", metavar="DIR", help="copy the recorded bag to DIR")
    args = parser.parse_args(argv)
    result = bench_results(5.0 if args.quick else args.duration_s, args.compression,
                           args.keep_bag)
    if args.json:
        print(json.dumps(result, indent=2))
        return 0
    print(f"recorder benchmark, {result['duration_s']} s, compression {result['compression']}")
    for topic in TOPICS:
        print(f"  {topic:<13} published {result['published'][topic]:>7}  recorded "
              f"{result['recorded'][topic]:>7}  ({result['publish_rate_hz'][topic]} Hz)")
    print(f"  lost messages        {result['lost']}")
    print(f"  recorder CPU         median {result['recorder_cpu_percent_median']} %  max "
          f"{result['recorder_cpu_percent_max']} %  mean {result['recorder_cpu_percent_mean']} "
          "% of one core")
    print(f"  bag                  {result['bag_bytes']} bytes, {result['bytes_per_s']} B/s, "
          f"{result['messages_per_s']} msg/s")
    print(f"  recorder exit status {result['recorder_exit_status']}, "
          f"bag complete {result['bag_complete']}")
    return 0 if result["lost"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
