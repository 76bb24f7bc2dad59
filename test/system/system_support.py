"""Helpers of the system tests: node processes by console script, a short scenario, a probe.

Every node runs as ``omni-vehicle <node> --ros-args ...`` in its own process (:class:`Suite`
starts them, stops them with SIGINT and collects the exit statuses); the test's own process
watches the graph through a :class:`Probe` node spun in the test's executor. Each test uses its
own namespace so that topics never mix; ``/clock`` and ``/diagnostics`` are absolute names, and
the session's random ``ROS_DOMAIN_ID`` (test/conftest.py) keeps other runs out.
"""

from __future__ import annotations

import math
import signal
from pathlib import Path

import yaml
from harness import NodeProcess, cli_command, spin_until

from omni_vehicle import interfaces

#: Topics the end-to-end bag must hold (the demo's list: everything the report reads).
SUITE_TOPICS = interfaces.SUITE_TOPICS


def ros_args(namespace: str, **params) -> list[str]:
    """``--ros-args -r __ns:=<namespace> -p name:=value ...`` (bools in ROS spelling)."""
    args = ["--ros-args", "-r", f"__ns:={namespace}"]
    for name, value in params.items():
        if isinstance(value, bool):
            value = "true" if value else "false"
        elif isinstance(value, (list, tuple)):
            value = "[" + ", ".join(str(v) for v in value) + "]"
        args += ["-p", f"{name}:={value}"]
    return args


def node_command(node: str, namespace: str, **params) -> list[str]:
    """The command line of ``omni-vehicle <node>`` in ``namespace`` with ``params``."""
    return cli_command(node, *ros_args(namespace, **params))


def write_short_scenario(path: Path, segment_s: float = 1.0) -> Path:
    """A scenario of the Fig. 14 kinds (+y world, +x world, rotation, stop), 4 segments.

    Speeds stay well inside the kinematics node's default acceleration limits so the vehicle
    follows closely; the file layout is that of :mod:`omni_vehicle.scenario`.
    """
    blend_s = min(0.5, segment_s)
    doc = {
        "scenario": {
            "name": "system_short",
            "description": "short cross-process manoeuvre",
            "blend_shape": "cosine",
            "segments": [
                {"name": "move_y", "duration_s": segment_s, "frame": "world",
                 "twist": {"v_y": 0.3}, "blend_s": blend_s},
                {"name": "move_x", "duration_s": segment_s, "frame": "world",
                 "twist": {"v_x": 0.3}, "blend_s": blend_s},
                {"name": "rotate", "duration_s": segment_s, "frame": "body",
                 "twist": {"omega": 0.2}, "blend_s": blend_s},
                {"name": "stop", "duration_s": segment_s, "frame": "body",
                 "twist": {}, "blend_s": blend_s},
            ],
        }
    }
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


class Suite:
    """Node processes started by name; :meth:`stop_all` returns ``{name: exit status}``."""

    def __init__(self, log_dir: Path):
        self.log_dir = Path(log_dir)
        self.procs: dict[str, NodeProcess] = {}
        self._starts: dict[str, int] = {}

    def start(self, name: str, argv: list[str]) -> NodeProcess:
        """Start ``name``; a restart gets its own log file (``plant.2.log``, ...)."""
        self._starts[name] = self._starts.get(name, 0) + 1
        suffix = "" if self._starts[name] == 1 else f".{self._starts[name]}"
        proc = NodeProcess(argv, self.log_dir / f"{name}{suffix}.log")
        self.procs[name] = proc
        return proc

    def check_alive(self, *names: str) -> None:
        """Fail with the process's output if one of ``names`` (default: all) has exited."""
        for name in names or tuple(self.procs):
            proc = self.procs[name]
            assert proc.alive(), f"{name} exited with {proc.proc.returncode}:\n{proc.output()}"

    def stop(self, name: str, sig: int = signal.SIGINT) -> int:
        return self.procs.pop(name).stop(sig)

    def stop_all(self, sig: int = signal.SIGINT) -> dict[str, int]:
        return {name: self.stop(name, sig) for name in list(self.procs)}

    def logs(self) -> str:
        return "\n".join(
            f"----- {name}\n{p.log_path.read_text(errors='replace')}"
            for name, p in self.procs.items()
        )

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        for proc in self.procs.values():
            proc.__exit__(*exc)  # SIGKILL whatever is still running


class Probe:
    """A node in the test process that keeps every message of the topics it is asked for."""

    def __init__(self, executor, ros_context, namespace: str, name: str = "system_probe"):
        import rclpy

        self.node = rclpy.create_node(name, namespace=namespace, context=ros_context)
        self.executor = executor
        self.messages: dict[str, list] = {}
        executor.add_node(self.node)

    def listen(self, msg_type, topic: str, depth: int = 100, qos=None) -> list:
        box = self.messages.setdefault(topic, [])
        self.node.create_subscription(msg_type, topic, box.append, qos or depth)
        return box

    def publisher(self, msg_type, topic: str, depth: int = 10):
        return self.node.create_publisher(msg_type, topic, depth)

    def spin_until(self, condition, timeout_s: float, what: str, suite: Suite | None = None):
        """Spin until ``condition()`` holds, failing early if a suite process died."""
        def check():
            if suite is not None:
                suite.check_alive()
            return condition()

        spin_until(self.executor, check, timeout_s, what)


def odom_speed(msg) -> float:
    """|(v_x, v_y)| plus |omega| of an Odometry twist (a scalar "is it moving" measure)."""
    t = msg.twist.twist
    return math.hypot(t.linear.x, t.linear.y) + abs(t.angular.z)

