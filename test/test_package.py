"""The package as a user installs it: ROS-free boundary, CLI, colcon / ros2-run layout."""

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from harness import REPO, NodeProcess, spin_until

EXECUTABLES = ["kinematics", "plant", "recorder", "replay", "maneuver", "vehicle", "omni-vehicle"]


@pytest.mark.parametrize(
    "module", ["omni_vehicle.model", "omni_vehicle.bag", "omni_vehicle.scenario"]
)
def test_ros_free_floor_does_not_import_rclpy(module):
    code = (
        f"import sys, {module}\n"
        "bad = sorted(m for m in sys.modules if m.split('.')[0] in ('rclpy', 'rosidl_parser'))\n"
        "assert not bad, bad\n"
        "print('clean')\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=REPO
    )
    assert out.returncode == 0, out.stderr
    assert "clean" in out.stdout


def test_cli_help_lists_every_subcommand():
    out = subprocess.run(
        [sys.executable, "-m", "omni_vehicle.cli", "--help"],
        capture_output=True, text=True, timeout=60, cwd=REPO,
    )
    assert out.returncode == 0
    for name in ["kinematics", "plant", "recorder", "replay", "maneuver", "vehicle", "demo",
                 "report", "bag", "bench"]:
        assert f"  {name}" in out.stdout


def test_cli_rejects_an_unknown_command():
    out = subprocess.run(
        [sys.executable, "-m", "omni_vehicle.cli", "fly"],
        capture_output=True, text=True, timeout=60, cwd=REPO,
    )
    assert out.returncode == 2
    assert "unknown command 'fly'" in out.stderr


@pytest.fixture(scope="module")
def colcon_install(tmp_path_factory):
    """Build the package with colcon into a temporary workspace; return the install prefix."""
    ws = tmp_path_factory.mktemp("colcon_ws")
    colcon = Path(sys.executable).parent / "colcon"
    out = subprocess.run(
        [str(colcon), "build", "--base-paths", str(REPO), "--build-base", str(ws / "build"),
         "--install-base", str(ws / "install"), "--event-handlers", "console_direct-"],
        capture_output=True, text=True, timeout=300, cwd=ws,
    )
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    return ws / "install" / "omni_vehicle"


def _install_env(prefix: Path) -> dict:
    """What sourcing install/setup.bash would set for this package."""
    pyver = f"python{sys.version_info.major}.{sys.version_info.minor}"
    site = prefix / "lib" / pyver / "site-packages"
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(site), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    env["AMENT_PREFIX_PATH"] = os.pathsep.join(
        [str(prefix), env.get("AMENT_PREFIX_PATH", "")]
    ).rstrip(os.pathsep)
    return env


def test_colcon_installs_the_ros2_run_layout(colcon_install):
    prefix = colcon_install
    for name in EXECUTABLES:
        exe = prefix / "lib" / "omni_vehicle" / name
        assert exe.is_file() and os.access(exe, os.X_OK), exe
    index = prefix / "share" / "ament_index" / "resource_index" / "packages"
    assert (index / "omni_vehicle").is_file()
    assert (prefix / "share" / "omni_vehicle" / "package.xml").is_file()
    shipped = sorted(p.name for p in (REPO / "config").glob("*.yaml"))
    share = prefix / "share" / "omni_vehicle"
    installed = sorted(p.name for p in (share / "config").glob("*.yaml"))
    assert shipped and installed == shipped


def test_colcon_installed_cli_runs_from_the_install_tree(colcon_install):
    exe = colcon_install / "lib" / "omni_vehicle" / "omni-vehicle"
    code = "import omni_vehicle, sys; print(omni_vehicle.__file__)"
    # Run outside the source tree, as a user of the install would (cwd is on sys.path for -c).
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=_install_env(colcon_install), timeout=60, cwd=colcon_install)
    assert str(colcon_install) in out.stdout, "the installed package must shadow the source"
    out = subprocess.run([str(exe), "--help"], capture_output=True, text=True,
                         env=_install_env(colcon_install), timeout=60, cwd=colcon_install)
    assert out.returncode == 0 and "plant" in out.stdout


def test_colcon_installed_plant_publishes_and_exits_cleanly_on_sigint(
    colcon_install, executor, tmp_path
):
    from rclpy.node import Node
    from sensor_msgs.msg import JointState

    probe = Node("probe", context=executor.context)
    executor.add_node(probe)
    got = []
    probe.create_subscription(JointState, "joint_states", got.append, 10)
    exe = colcon_install / "lib" / "omni_vehicle" / "plant"
    argv = [str(exe), "--ros-args", "-p", "real_time_factor:=1.0"]
    env = _install_env(colcon_install)
    with NodeProcess(argv, tmp_path / "plant.log", env=env, cwd=tmp_path) as plant:
        # A fresh install compiles the model's numba kernels on first start (about 20 s of CPU).
        spin_until(executor, lambda: len(got) >= 3 or not plant.alive(), 240.0,
                   "joint_states from the installed plant")
        assert plant.alive(), plant.output()
        assert len(got[-1].name) == 8
        code = plant.stop(signal.SIGINT)
    assert code == 0, plant.output()
