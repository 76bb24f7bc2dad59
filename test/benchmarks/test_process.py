"""The process helpers shared by the benchmarks and the system tests."""

from __future__ import annotations

import os
import signal
import subprocess
import sys

from omni_vehicle.benchmarks.process import (
    Processes,
    cpu_seconds,
    isolate_environ,
    node_command,
    ros_args,
    stop_processes,
)


def test_isolate_environ_forces_loopback_and_drops_static_peers():
    env = isolate_environ({"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET", "ROS_STATIC_PEERS": "x"})
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    assert "ROS_STATIC_PEERS" not in env
    assert 10 <= int(env["ROS_DOMAIN_ID"]) <= 99
    assert env["MPLBACKEND"] == "Agg" and env["PYTHONUNBUFFERED"] == "1"


def test_isolate_environ_keeps_a_domain_that_is_set():
    assert isolate_environ({"ROS_DOMAIN_ID": "44"})["ROS_DOMAIN_ID"] == "44"


def test_ros_args_spell_bools_and_lists_the_ros_way():
    assert ros_args("/ns", lockstep=True, topics=["a", "b"], rate_hz=50.0) == [
        "--ros-args", "-r", "__ns:=/ns", "-p", "lockstep:=true", "-p", "topics:=[a, b]",
        "-p", "rate_hz:=50.0"]
    assert node_command("plant", "/ns")[:4] == [sys.executable, "-m", "omni_vehicle.cli",
                                                "plant"]


def test_cpu_seconds_of_this_process_grow_with_work():
    c0 = cpu_seconds(os.getpid())
    x = 0
    while cpu_seconds(os.getpid()) <= c0:  # at least one clock tick of work
        x += sum(range(10000))
    assert cpu_seconds(os.getpid()) > c0 >= 0.0


def test_processes_keep_output_after_stop_and_number_restarts(tmp_path):
    with Processes(tmp_path) as procs:
        argv = [sys.executable, "-c", "print('hello from child')"]
        procs.start("child", argv).proc.wait(timeout=60)
        assert procs.stop("child") == 0
        assert "hello from child" in procs.output("child")
        procs.start("child", argv).proc.wait(timeout=60)
        assert procs.stop("child") == 0
    assert (tmp_path / "child.log").exists() and (tmp_path / "child.2.log").exists()


def test_stop_processes_signals_all_then_kills_one_that_ignores_the_signal():
    # children that only wait for a signal (signal.pause), as a node waits for work
    polite = subprocess.Popen([sys.executable, "-c", "import signal; signal.pause()"])
    stubborn = subprocess.Popen([sys.executable, "-c", (
        "import signal; signal.signal(signal.SIGINT, signal.SIG_IGN); "
        "print('ready', flush=True)\nwhile True: signal.pause()")], stdout=subprocess.PIPE,
        text=True)
    assert stubborn.stdout.readline().strip() == "ready"  # its handler is installed
    stop_processes((polite, None, stubborn), timeout_s=2.0)
    assert polite.returncode != 0 and polite.returncode != -signal.SIGKILL  # SIGINT ended it
    assert stubborn.returncode == -signal.SIGKILL
