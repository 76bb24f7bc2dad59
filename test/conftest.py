"""Session-wide isolation and rclpy fixtures.

DDS must never leave loopback and runs on the same machine must not hear each other: the
environment is fixed here, at import time, before any test imports rclpy, and subprocesses
inherit it.
"""

import os

from omni_vehicle.benchmarks.process import isolate_environ

# Loopback DDS, a random domain unless one is set, headless plotting: in this process and in
# every subprocess (the benchmarks' own rule).
isolate_environ(os.environ)

import pytest  # noqa: E402


@pytest.fixture
def ros_context():
    """A fresh rclpy Context for one test, shut down afterwards."""
    import rclpy
    from rclpy.context import Context

    ctx = Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.try_shutdown(context=ctx)


@pytest.fixture
def executor(ros_context):
    """A SingleThreadedExecutor on the test's own context; its nodes are destroyed afterwards."""
    from rclpy.executors import SingleThreadedExecutor

    ex = SingleThreadedExecutor(context=ros_context)
    yield ex
    for node in list(ex.get_nodes()):
        ex.remove_node(node)
        node.destroy_node()
    ex.shutdown(timeout_sec=1.0)
