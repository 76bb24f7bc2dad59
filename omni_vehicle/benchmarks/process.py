"""Node processes for the benchmarks and the system tests: environment, command lines, lifetime.

One owner for what every cross-process run needs (the benchmarks of this package, and the tests
of ``test/system`` and ``test/harness.py``, which import it):

- :func:`isolate_environ`, :func:`ros_env`, :func:`use_ros_env`: DDS on loopback
  (``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``, no static peers), a random ``ROS_DOMAIN_ID``
  unless one is set (so runs on one machine never hear each other), headless plotting and
  unbuffered output for child processes;
- :func:`cli_command`, :func:`ros_args`, :func:`node_command`: ``omni-vehicle <node> --ros-args
  -r __ns:=<ns> -p name:=value ...`` run with this interpreter;
- :func:`cpu_seconds`: user + system CPU time of a process (Linux ``/proc``);
- :class:`NodeProcess` (one process, its output in a log file, SIGINT to stop) and
  :class:`Processes` (named ones, restarts numbered, all killed on exit).

No ROS import here: the environment must be fixed before rclpy is imported.
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
from collections.abc import MutableMapping
from pathlib import Path

#: Working directory of child processes (the checkout, or wherever the package is installed).
REPO = Path(__file__).resolve().parents[2]

#: The variables that keep DDS traffic on this machine and in this run's own domain.
ISOLATION_KEYS = ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_DOMAIN_ID")


def isolate_environ(environ: MutableMapping[str, str]) -> MutableMapping[str, str]:
    """Make ``environ`` (modified in place, and returned) an isolated ROS environment.

    Loopback discovery, a random ``ROS_DOMAIN_ID`` in 10..99 unless one is set, no
    ``ROS_STATIC_PEERS``; ``MPLBACKEND=Agg`` and ``PYTHONUNBUFFERED=1`` unless set.
    """
    environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    environ.setdefault("ROS_DOMAIN_ID", str(random.SystemRandom().randint(10, 99)))
    environ.pop("ROS_STATIC_PEERS", None)
    environ.setdefault("MPLBACKEND", "Agg")
    environ.setdefault("PYTHONUNBUFFERED", "1")
    return environ


def ros_env() -> dict[str, str]:
    """A copy of this process's environment, isolated (:func:`isolate_environ`)."""
    return dict(isolate_environ(dict(os.environ)))


def use_ros_env() -> dict[str, str]:
    """Isolate this process's own environment (before rclpy is initialised); return a copy."""
    return dict(isolate_environ(os.environ))


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of process ``pid``, s (fields 14 and 15 of /proc/<pid>/stat)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def cli_command(*args: str) -> list[str]:
    """The command line of ``omni-vehicle <args>`` run with this interpreter."""
    return [sys.executable, "-m", "omni_vehicle.cli", *args]


def ros_args(namespace: str, **params) -> list[str]:
    """``--ros-args -r __ns:=<namespace> -p name:=value ...`` (bools and lists in ROS spelling)."""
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


def stop_processes(procs, sig: int = signal.SIGINT, timeout_s: float = 10.0) -> None:
    """Send ``sig`` to every running ``subprocess.Popen`` of ``procs`` (None skipped), then wait.

    All get the signal first, so they shut down in parallel; one that is still running after
    ``timeout_s`` is killed.
    """
    procs = [p for p in procs if p is not None]
    for proc in procs:
        if proc.poll() is None:
            proc.send_signal(sig)
    for proc in procs:
        try:
            proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=5.0)


class NodeProcess:
    """A node started as its own process; stops it with SIGINT and returns its exit status.

    Parameters
    ----------
    argv : list of str
        Command line.
    log_path : path
        File that receives the process's stdout and stderr.
    env : dict, optional
        Variables set on top of this process's environment (``PYTHONUNBUFFERED=1`` by default).
    cwd : path, optional
        Working directory, :data:`REPO` by default.
    """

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

    @property
    def pid(self) -> int:
        """Process id."""
        return self.proc.pid

    def output(self) -> str:
        """Everything the process printed so far (also after :meth:`stop`)."""
        if not self._log.closed:
            self._log.flush()
        return self.log_path.read_text(errors="replace")

    def alive(self) -> bool:
        """True while the process runs."""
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


class Processes:
    """Named :class:`NodeProcess` es with their logs in ``log_dir``; all killed on exit.

    Parameters
    ----------
    log_dir : path
        Directory of the logs: ``<name>.log``, a restart's ``<name>.2.log``, ...
    env : dict, optional
        Environment overrides of every process (e.g. :func:`ros_env`).
    """

    def __init__(self, log_dir: Path, env: dict | None = None):
        self.log_dir = Path(log_dir)
        self.env = env
        self.procs: dict[str, NodeProcess] = {}
        self._starts: dict[str, int] = {}
        self._logs: dict[str, Path] = {}

    def start(self, name: str, argv: list[str]) -> NodeProcess:
        """Start ``name``; a restart gets its own log file (``plant.2.log``, ...)."""
        self._starts[name] = self._starts.get(name, 0) + 1
        suffix = "" if self._starts[name] == 1 else f".{self._starts[name]}"
        self._logs[name] = self.log_dir / f"{name}{suffix}.log"
        proc = NodeProcess(argv, self._logs[name], env=self.env)
        self.procs[name] = proc
        return proc

    def output(self, name: str) -> str:
        """What the latest process ``name`` printed so far (also after :meth:`stop`)."""
        if name in self.procs:
            return self.procs[name].output()
        return self._logs[name].read_text(errors="replace")

    def check_alive(self, *names: str) -> None:
        """Fail with the process's output if one of ``names`` (default: all) has exited."""
        for name in names or tuple(self.procs):
            proc = self.procs[name]
            if not proc.alive():
                raise AssertionError(f"{name} exited with {proc.proc.returncode}:\n{proc.output()}")

    def stop(self, name: str, sig: int = signal.SIGINT, timeout_s: float = 15.0) -> int:
        """Stop ``name`` (:meth:`NodeProcess.stop`) and forget it; its exit status."""
        return self.procs.pop(name).stop(sig, timeout_s)

    def stop_all(self, sig: int = signal.SIGINT) -> dict[str, int]:
        """Stop every process; ``{name: exit status}``."""
        return {name: self.stop(name, sig) for name in list(self.procs)}

    def logs(self) -> str:
        """The logs of every running process, each under a ``----- name`` line."""
        return "\n".join(
            f"----- {name}\n{p.log_path.read_text(errors='replace')}"
            for name, p in self.procs.items()
        )

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        for proc in self.procs.values():
            proc.__exit__(*exc)  # SIGKILL whatever is still running
        self.procs.clear()
