"""Helpers of the system tests: node processes by console script, a short scenario, a probe.

Every node runs as ``omni-vehicle <node> --ros-args ...`` in its own process (:class:`Suite`
starts them, stops them with SIGINT and collects the exit statuses); the test's own process
watches the graph through a :class:`Probe` node spun in the test's executor. Each test uses its
own namespace so that topics never mix; ``/clock`` and ``/diagnostics`` are absolute names, and
the session's random ``ROS_DOMAIN_ID`` (test/conftest.py) keeps other runs out.
"""

from __future__ import annotations

import math
from pathlib import Path

import yaml
from harness import spin_until

from omni_vehicle import interfaces
from omni_vehicle.benchmarks.process import Processes, node_command, ros_args

__all__ = ["SUITE_TOPICS", "Probe", "Suite", "node_command", "odom_speed", "ros_args",
           "write_short_scenario"]

#: Topics the end-to-end bag must hold (the demo's list: everything the report reads).
SUITE_TOPICS = interfaces.SUITE_TOPICS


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


#: Node processes started by name; :meth:`~Processes.stop_all` returns ``{name: exit status}``,
#: a restart gets its own log file (``plant.2.log``).
Suite = Processes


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

