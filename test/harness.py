"""Helpers shared by the node tests: spin until something holds, run node processes.

Node processes (:class:`NodeProcess`, :func:`cli_command`, ...) come from
:mod:`omni_vehicle.benchmarks.process`, shared with the benchmarks.

Tests never sleep to wait for something: they spin an executor until a future completes or a
predicate holds, with a deadline, and fail with a message when the deadline passes.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

# The node processes' command lines and lifetime are the benchmarks' too: one owner.
from omni_vehicle.benchmarks.process import NodeProcess, cli_command, node_command, ros_args

__all__ = ["REPO", "NodeProcess", "cli_command", "node_command", "ros_args", "spin_for",
           "spin_until"]

REPO = Path(__file__).resolve().parents[1]


def spin_until(executor, condition, timeout_s: float = 10.0, what: str = "condition") -> None:
    """Spin ``executor`` until ``condition`` holds; raise AssertionError after ``timeout_s``.

    ``condition`` is an rclpy ``Future`` (done) or a callable returning a truthy value.
    """
    done: Callable[[], bool] = condition.done if hasattr(condition, "done") else condition
    deadline = time.monotonic() + timeout_s
    while not done():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")
        executor.spin_once(timeout_sec=0.01)


def spin_for(executor, duration_s: float) -> None:
    """Spin ``executor`` for ``duration_s`` of wall time (to let traffic flow, not to wait)."""
    deadline = time.monotonic() + duration_s
    while time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.01)
