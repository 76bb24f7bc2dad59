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


def _trajectory(bag_dir):
    from omni_vehicle.report import load_run

    run = load_run(bag_dir)
    return run.odom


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
    a, b = _trajectory(first.bag_dir), _trajectory(second.bag_dir)
    assert a.pose_world[-1, 1] > 0.3 and abs(a.pose_world[-1, 0]) < 0.05
    # Lockstep: two runs give identical trajectories, sample by sample.
    n = min(len(a.t_s), len(b.t_s))
    assert n > 250
    np.testing.assert_array_equal(a.t_s[:n], b.t_s[:n])
    np.testing.assert_array_equal(a.pose_world[:n], b.pose_world[:n])


def test_demo_cli_refuses_an_existing_output(tmp_path):
    import subprocess

    (tmp_path / "bag").mkdir()
    out = subprocess.run(cli_command("demo", "--out", str(tmp_path)), capture_output=True,
                         text=True, timeout=120, cwd=REPO)
    assert out.returncode == 2
    assert "already exists" in out.stderr
