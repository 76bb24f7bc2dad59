"""ros.runner.run_node: the one main() of every node, with its hooks (done, spin, exit_status,
start errors), each run in a process of its own (run_node owns rclpy.init and the signals)."""

from __future__ import annotations

import signal
import subprocess
import sys
import textwrap

import pytest

pytest.importorskip("rclpy")

PRELUDE = textwrap.dedent("""
    import sys, threading
    from rclpy.node import Node
    from rclpy.task import Future
    from omni_vehicle.ros.params import ConfigError
    from omni_vehicle.ros.runner import run_node

    class Worker(Node):
        def __init__(self):
            super().__init__("runner_test_worker")
            self.finished = Future()
            self.ticks = 0
            self.create_timer(0.01, self.tick)

        def tick(self):
            self.ticks += 1
            if self.ticks == 5 and not self.finished.done():
                self.finished.set_result(self.ticks)

        def destroy_node(self):
            print("destroyed", flush=True)
            super().destroy_node()
""")


def _run(body: str, *, timeout: float = 60.0) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", PRELUDE + textwrap.dedent(body)],
                          capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize("executor", ["single", "events"])
def test_done_ends_the_run_and_exit_status_is_asked_after_the_node_is_destroyed(executor):
    result = _run(f"""
        def status(node):
            print("status", node.ticks, flush=True)
            return 3
        sys.exit(run_node(Worker, ["prog"], done=lambda n: n.finished, exit_status=status,
                          executor={executor!r}))
    """)
    assert result.returncode == 3, result.stderr
    assert result.stdout.split() == ["destroyed", "status", "5"], result.stdout


def test_a_config_error_or_a_declared_start_error_is_one_line_and_status_2():
    for raised, extra in (("ConfigError('rate_hz must be > 0')", "()"),
                          ("FileNotFoundError('no bag here')", "(FileNotFoundError,)")):
        result = _run(f"""
            def factory():
                raise {raised}
            sys.exit(run_node(factory, ["prog"], start_errors={extra},
                              error_prefix="worker: error: "))
        """)
        lines = [ln for ln in result.stderr.splitlines() if ln.strip()]
        assert result.returncode == 2, result.stderr
        assert len(lines) == 1 and lines[0].startswith("worker: error: "), result.stderr


def test_sigterm_ends_a_custom_spin_hook_and_destroys_the_node():
    proc = subprocess.Popen([sys.executable, "-c", PRELUDE + textwrap.dedent("""
        def spin(executor, node, stop):
            print("spinning", flush=True)
            while not stop.is_set():
                executor.spin_once(timeout_sec=0.05)
                stop.wait(0.01)
            print("stopped", flush=True)
        sys.exit(run_node(Worker, ["prog"], spin=spin, executor="single"))
    """)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "spinning"
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == 0, err
    assert out.split() == ["stopped", "destroyed"], out
