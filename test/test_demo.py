"""The README's first command, end to end on a shortened scenario."""

import json

import numpy as np
from harness import REPO, cli_command

from omni_vehicle.demo import run_demo, truncate_scenario
from omni_vehicle.scenario import Scenario


def test_truncate_scenario_keeps_the_first_seconds():
    full = Scenario.default()
    short = truncate_scenario(full, 10.0)
    assert abs(short.duration_s - 10.0) < 1e-12
    for t in np.linspace(0.0, 9.9, 34):
        np.testing.assert_allclose(short.twist_world(t), full.twist_world(t), atol=1e-12)


def test_progress_bar_shows_scenario_time_and_real_time_factor(capsys):
    from omni_vehicle.demo import _Progress

    bar = _Progress(10.0, enabled=True)
    bar.update(2.5, wall_s=0.5)
    bar.update(2.5, wall_s=0.6)  # no progress: nothing new drawn
    bar.update(20.0, wall_s=4.0)  # clamped to the scenario's length
    bar.close()
    err = capsys.readouterr().err  # tqdm redraws at most every 0.1 s: the last state is shown
    assert "10.0/10.0" in err and "x2.5 real time" in err  # 10 s of scenario in 4 s
    assert "20.0" not in err
    quiet = _Progress(10.0, enabled=False)
    quiet.update(5.0, wall_s=1.0)
    quiet.close()
    assert capsys.readouterr().err == ""


def _trajectory(bag_dir):
    """(stamps ns, poses (K, 3)) of the recorded odometry, by header stamp (sim time)."""
    from nav_msgs.msg import Odometry
    from rclpy.serialization import deserialize_message

    from omni_vehicle.bag import BagReader

    stamps, poses = [], []
    for m in BagReader(bag_dir).messages(["/odom"]):
        msg = deserialize_message(m.data, Odometry)
        stamps.append(msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec)
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        poses.append((p.x, p.y, q.z, q.w))
    return np.array(stamps), np.array(poses)


def test_demo_runs_end_to_end_and_is_deterministic(tmp_path):
    scenario = truncate_scenario(Scenario.default(), 3.0)
    first = run_demo(tmp_path / "a", scenario)
    second = run_demo(tmp_path / "b", scenario, report=False)
    # Every figure of the paper and the summary were written from the bag.
    names = sorted(p.name for p in first.report_dir.glob("fig*.png"))
    assert [n[:5] for n in names] == [f"fig{k}" for k in range(14, 23)]
    summary = json.loads((first.report_dir / "summary.json").read_text())
    assert summary["motors"] and summary["traction"]["min_traction_margin"] is not None
    # The vehicle moved the way the scenario says (+y first), within the tracking error.
    (stamps_a, poses_a), (stamps_b, poses_b) = _trajectory(first.bag_dir), _trajectory(
        second.bag_dir)
    assert poses_a[-1, 1] > 0.3 and abs(poses_a[-1, 0]) < 0.05
    # Lockstep: two runs give identical trajectories, sample by sample at equal sim stamps.
    assert len(stamps_a) > 250 and np.all(np.diff(stamps_a) > 0)
    n = min(len(stamps_a), len(stamps_b))
    np.testing.assert_array_equal(stamps_a[:n], stamps_b[:n])
    np.testing.assert_array_equal(poses_a[:n], poses_b[:n])
    # The report's time base (log time = sim time at DDS receipt) repeats too, so the two
    # runs' analyses agree number for number.
    from omni_vehicle.bag import BagReader
    from omni_vehicle.report.analysis import analyse
    from omni_vehicle.report.loader import load_run

    def log_times(bag_dir):
        times = {}
        for m in BagReader(bag_dir).messages():
            times.setdefault(m.topic, []).append(m.log_time_ns)
        return times

    times_a, times_b = log_times(first.bag_dir), log_times(second.bag_dir)
    assert set(times_a) == set(times_b) and len(times_a) >= 6
    for topic, t in times_a.items():
        k = min(len(t), len(times_b[topic]))
        assert k > 0.9 * len(t), topic
        assert t[:k] == times_b[topic][:k], f"log times of {topic} differ between the runs"
    summary_a = analyse(load_run(first.bag_dir)).summary
    summary_b = analyse(load_run(second.bag_dir)).summary
    assert summary_a["motors"] == summary_b["motors"]
    assert summary_a["tracking"] == summary_b["tracking"]
    assert summary_a["traction"] == summary_b["traction"]


def test_demo_cli_refuses_an_existing_output(tmp_path):
    import subprocess

    (tmp_path / "bag").mkdir()
    out = subprocess.run(cli_command("demo", "--out", str(tmp_path)), capture_output=True,
                         text=True, timeout=120, cwd=REPO)
    assert out.returncode == 2
    assert "already exists" in out.stderr
