"""Helpers shared by the node tests: spin until something holds, run node processes.

Tests never sleep to wait for something: they spin an executor until a future completes or a
predicate holds, with a deadline, and fail with a message when the deadline passes.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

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


def cli_command(*args: str) -> list[str]:
    """The command line of ``omni-vehicle <args>`` run with this interpreter."""
    return [sys.executable, "-m", "omni_vehicle.cli", *args]


class NodeProcess:
    """A node started as its own process; stops it with SIGINT and checks its exit status."""

    def __init__(
        self, argv: list[str], log_path: Path, env: dict | None = None, cwd: Path | None = None
    ):
        self.log_path = Path(log_path)
        self._log = open(self.log_path, "wb")  # noqa: SIM115 - closed in stop()
        full_env = dict(os.environ)
        full_env.setdefault("PYTHONUNBUFFERED", "1")
        if env:
            full_env.update(env)
        self.proc = subprocess.Popen(
            argv,
            stdin=subprocess.DEVNULL,
            stdout=self._log,
            stderr=subprocess.STDOUT,
            env=full_env,
            cwd=cwd or REPO,
            start_new_session=True,
        )

    def output(self) -> str:
        """Everything the process printed so far (also after :meth:`stop`)."""
        if not self._log.closed:
            self._log.flush()
        return self.log_path.read_text(errors="replace")

    def alive(self) -> bool:
        return self.proc.poll() is None

    def stop(self, sig: int = signal.SIGINT, timeout_s: float = 15.0) -> int:
        """Send ``sig`` and wait for the exit status (killing it after ``timeout_s``)."""
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=5.0)
        self._log.close()
        return self.proc.returncode

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if self.proc.poll() is None:
            self.stop(signal.SIGKILL)
        elif not self._log.closed:
            self._log.close()
