"""Studies: validation, the case list, and sweeps that give the same bytes wherever they run."""

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from study_support import write_tiny_study

from omni_vehicle.study.spec import StudyError, load_study
from omni_vehicle.study.sweep import run_sweep


def _study(tmp_path, body: str) -> Path:
    p = tmp_path / "s.yaml"
    p.write_text("study:\n" + body)
    return p


@pytest.mark.parametrize("body, message", [
    ("  vary: {payload_mass: [1.0]}\n", r"study.vary.payload_mass: payload_mass is not in"),
    ("  vary: {payload_mass_kg: ['x']}\n",
     r"study.vary.payload_mass_kg\[0\]: payload_mass_kg takes a finite number, got 'x'"),
    ("  vary: {payload_com_m: [[0.1]]}\n", r"payload_com_m takes a list of 2 finite numbers"),
    ("  vary: {payload_com_m: {low: 0, high: 1}}\n", r"only a number can take a range"),
    ("  vary: {payload_mass_kg: {low: 2, high: 1}}\n", r"low < high"),
    ("  vary: {material: [1.0]}\n", r"material is a mapping; vary one of its fields"),
    ("  sizing: peak\n", r"study.sizing: must be one of \('limits', 'demand'\)"),
    ("  scenarios: [nowhere]\n", r"study.scenarios\[0\]: no shipped scenario maneuver_nowhere"),
    ("  samples: {method: random}\n", r"study.samples.method: must be one of"),
    ("  kinematics: {rate_hz: 300.0}\n", r"study.kinematics: 1 / rate_hz must be a whole"),
    ("  controller: {wheel_kp: 1.0}\n", r"study.controller: .*wheel_kp"),
    ("  colour: red\n", r"study: unknown key\(s\) \['colour'\]"),
])
def test_study_validation_names_the_path_and_the_rule(tmp_path, body, message):
    with pytest.raises(StudyError, match=message):
        load_study(_study(tmp_path, body))


def test_cases_are_the_full_factorial_times_seeded_samples_times_scenarios(tmp_path):
    p = _study(tmp_path, """  scenarios: [fig14, short]
  vary:
    payload_mass_kg: [2000.0, 3000.0, 4000.0]
    payload_com_m[0]: [-0.3, 0.3]
    material.friction_coefficient: {low: 0.3, high: 0.9}
  samples: {method: lhs, n: 4, seed: 11}
""")
    cases = load_study(p).cases()
    assert len(cases) == 3 * 2 * 4 * 2
    assert [c.case_id for c in cases] == list(range(48))
    mus = sorted({c.values["material.friction_coefficient"] for c in cases})
    assert len(mus) == 4 and all(0.3 <= m <= 0.9 for m in mus)
    # Latin hypercube: one point in each quarter of the range
    assert sorted(int((m - 0.3) / 0.15) for m in mus) == [0, 1, 2, 3]
    assert [c.values for c in load_study(p).cases()] == [c.values for c in cases]  # seeded
    assert {c.scenario for c in cases} == {"fig14", "short"}


def _serial(tmp_path, study):
    return run_sweep(study, tmp_path / "serial", workers=0, report=False)


def _csv(result) -> bytes:
    return (result.out_dir / "results.csv").read_bytes()


def test_sweep_is_bit_identical_serial_local_cluster_and_external_scheduler(tmp_path,
                                                                         monkeypatch):
    """Serial, 2 local processes (one of them killed holding a batch), 2 external workers."""
    import cloudpickle
    import study_support

    cloudpickle.register_pickle_by_value(study_support)
    marker = tmp_path / "crashed"
    monkeypatch.setenv("STUDY_TEST_CRASH_MARKER", str(marker))
    study = write_tiny_study(tmp_path)
    serial = _serial(tmp_path, study)
    rows = serial.rows
    assert [r["status"] for r in rows] == ["ok", "ok", "ok", "ok", "invalid", "invalid"]
    assert "payload_mass_kg must be >= 0" in rows[4]["reason"]
    assert all(r["wheel_peak_torque_Nm"] > 0 for r in rows[:4])
    header = _csv(serial).decode().splitlines()[0].split(",")
    for col in ("case_id", "payload_mass_kg", "pods.defaults.offset_m", "scenario",
                "wheel_peak_torque_Nm", "steer_energy_J", "min_traction_margin",
                "peak_internal_force_N", "max_tracking_error_m", "saturated", "status"):
        assert col in header
    # the worker holding case 1 dies mid-batch: its batch is retried elsewhere, nothing is lost
    local = run_sweep(study, tmp_path / "local", workers=2, report=False,
                      evaluate=study_support.crash_once)
    assert marker.exists()  # a worker process did die holding case 1
    assert local.workers == 2 and local.batches_run == 6
    assert [r["case_id"] for r in local.rows] == list(range(6))  # each case once
    assert _csv(local) == _csv(serial)

    env = dict(os.environ)
    sched_file = tmp_path / "scheduler.json"
    dask = [sys.executable, "-m", "distributed.cli.dask_scheduler"]
    procs = [subprocess.Popen([*dask, "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                               "--scheduler-file", str(sched_file)], env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        from dask.distributed import Client

        # the client waits (with this deadline) for the scheduler to write its file
        client = Client(scheduler_file=str(sched_file), timeout="60s")
        procs.append(subprocess.Popen(
            [sys.executable, "-m", "distributed.cli.dask_worker", "--scheduler-file",
             str(sched_file), "--nworkers", "2", "--nthreads", "1", "--no-dashboard",
             "--host", "127.0.0.1"], env=env, stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL))
        client.wait_for_workers(2, timeout=60)
        address = client.scheduler.address
        remote = run_sweep(study, tmp_path / "remote", scheduler=address, report=False)
        assert remote.workers == 2
        assert _csv(remote) == _csv(serial)
        # the workers ran the closed loop and its summary without ever loading rclpy
        loaded = client.run(lambda: ("omni_vehicle.study.runner" in sys.modules,
                                     "rclpy" in sys.modules))
        assert sorted(loaded.values()) == [(True, False), (True, False)]
        client.close()
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            p.wait(timeout=30)


def test_rerun_skips_finished_batches_and_redoes_only_what_is_missing(tmp_path):
    study = write_tiny_study(tmp_path)
    first = _serial(tmp_path, study)
    before = _csv(first)
    batches = sorted((first.out_dir / "batches").glob("batch_*.json"))
    assert len(batches) == 6
    batches[2].unlink()  # as if killed before batch 2 arrived
    (first.out_dir / "batches" / "batch_00002.json.tmp").write_text('{"rows": [')  # torn write
    calls = []

    def counting(payload, cases):
        from omni_vehicle.study.cases import evaluate_batch

        calls.append([c.case_id for c in cases])
        return evaluate_batch(payload, cases)

    again = run_sweep(study, first.out_dir, workers=0, evaluate=counting, report=False)
    assert calls == [[2]]
    assert (again.batches_skipped, again.batches_run) == (5, 1)
    assert _csv(again) == before
    # another study in the same directory is refused, naming the directory
    (tmp_path / "o").mkdir()
    other = write_tiny_study(tmp_path / "o", extra="  sizing: demand\n")
    with pytest.raises(StudyError, match="holds the results of another study"):
        run_sweep(other, first.out_dir, workers=0)


def test_sweep_cli_runs_a_study_and_rejects_a_bad_one(tmp_path):
    from harness import REPO, cli_command

    from omni_vehicle.study.cli import main

    study = write_tiny_study(tmp_path)
    assert main([str(study), "--out", str(tmp_path / "cli"), "--workers", "0"]) == 0
    summary = json.loads((tmp_path / "cli" / "sweep.json").read_text())
    assert summary["cases"] == 6 and summary["ok"] == 4 and len(summary["invalid"]) == 2
    assert summary["ratings"]["wheel"]["peak_torque_Nm"]["case_id"] in range(4)
    assert (tmp_path / "cli" / "sweep.md").read_text().startswith("# Study tiny")
    assert (tmp_path / "cli" / "figures" / "traction_margin.png").is_file()
    bad = _study(tmp_path, "  sizing: peak\n")
    out = subprocess.run(cli_command("sweep", str(bad), "--out", str(tmp_path / "x")),
                         capture_output=True, text=True, timeout=120, cwd=REPO)
    assert out.returncode == 2
    assert out.stderr.count("\n") == 1 and "study.sizing: must be one of" in out.stderr


def test_demand_sizing_lifts_every_motor_torque_and_power_limit_but_not_speed(tmp_path):
    from omni_vehicle.model import Vehicle
    from omni_vehicle.study.spec import DEMAND_LIMIT, vehicle_variant

    study = load_study(_study(tmp_path, "  sizing: demand\n"))
    v = Vehicle.from_dict(vehicle_variant(study.base_vehicle, {}, study.sizing))
    base = Vehicle.from_dict(study.base_vehicle)
    for pod, pod0 in zip(v.pods, base.pods, strict=True):
        for motor, motor0 in ((pod.wheel_motor, pod0.wheel_motor),
                              (pod.steer_motor, pod0.steer_motor)):
            assert motor.torque_Nm == DEMAND_LIMIT and motor.power_W == DEMAND_LIMIT
            assert motor.speed_radps == motor0.speed_radps


def test_a_case_the_model_refuses_is_recorded_invalid_with_the_reason(tmp_path):
    from omni_vehicle.study.cases import evaluate_case
    from omni_vehicle.study.sweep import payload_of

    study = load_study(_study(tmp_path, "  simulator: {contact_model: ice}\n"))
    row = evaluate_case(payload_of(study), study.cases()[0])
    assert row["status"] == "invalid" and "contact_model" in row["reason"]
    assert row["case_id"] == 0 and row["scenario"] == "fig14"


def test_the_shipped_payload_studies_load_and_make_90_cases():
    from harness import REPO

    for name in ("study_payload.yaml", "study_payload_demand.yaml"):
        study = load_study(REPO / "config" / name)
        cases = study.cases()
        assert len(cases) == 90
        assert list(study.scenarios) == ["fig14", "study_scenario_hard"]
        assert study.sizing == ("demand" if "demand" in name else "limits")
        assert {c.values["payload_com_m[0]"] for c in cases} == {-0.6, -0.3, 0.0, 0.3, 0.6}


def test_the_sweeps_own_local_cluster_runs_its_workers_with_the_quiet_settings():
    """The LocalCluster a sweep starts hands LOCAL_CLUSTER_CONFIG (no profiler, slower health
    ticks) to its worker processes, which start without Dask's MALLOC_TRIM_THRESHOLD_ (and
    still with its OMP_NUM_THREADS=1), and this process's Dask settings are left as they were."""
    import os

    import dask
    from dask.distributed import Client

    from omni_vehicle.study.sweep import LOCAL_CLUSTER_CONFIG, _local_cluster

    def environment():
        return os.environ.get("MALLOC_TRIM_THRESHOLD_"), os.environ.get("OMP_NUM_THREADS")

    before = {k: dask.config.get(k) for k in LOCAL_CLUSTER_CONFIG}
    cluster = _local_cluster(1)
    try:
        with Client(cluster) as client:
            seen = client.run(lambda: {k: dask.config.get(k) for k in LOCAL_CLUSTER_CONFIG})
            env = client.run(environment)
    finally:
        cluster.close()
    assert list(seen.values()) == [LOCAL_CLUSTER_CONFIG]
    assert list(env.values()) == [(None, "1")]
    assert {k: dask.config.get(k) for k in LOCAL_CLUSTER_CONFIG} == before
    assert before["distributed.worker.profile.enabled"] is True  # the library default
    assert before["distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_"] == 65536


def test_default_batches_give_each_worker_about_32_tasks_of_4_to_64_cases(tmp_path):
    """Small batches keep the sweep's tail short (a worker waits for the others for at most one
    batch), but not under 4 cases (each task has a cost of its own) unless a worker would get
    nothing; a study file's batch_size wins."""
    study = load_study(_study(tmp_path, "  vary: {payload_mass_kg: [3000.0]}\n"))
    assert study.batch_size_for(1000, 2) == 16
    assert study.batch_size_for(100_000, 2) == 64
    assert study.batch_size_for(1000, 1) == 32  # one worker, or in process
    assert study.batch_size_for(40, 2) == 4
    assert study.batch_size_for(6, 2) == 3  # both workers get a batch
    assert study.batch_size_for(1, 8) == 1
    fixed = load_study(_study(tmp_path, "  batch_size: 5\n  vary: {payload_mass_kg: [1.0]}\n"))
    assert fixed.batch_size_for(1000, 2) == 5


def test_a_failing_cluster_shutdown_is_raised_after_the_results_are_written(tmp_path,
                                                                           monkeypatch):
    """The cluster closes while the results are written; if closing fails, the caller hears of
    it, and results.csv and the envelope are on disk all the same."""
    import omni_vehicle.study.sweep as sweep

    real_close = sweep._close

    def failing_close(client, cluster):
        real_close(client, cluster)
        raise OSError("shutdown failed")

    monkeypatch.setattr(sweep, "_close", failing_close)
    with pytest.raises(OSError, match="shutdown failed"):
        run_sweep(write_tiny_study(tmp_path), tmp_path / "out", workers=1)
    text = (tmp_path / "out" / "results.csv").read_text().splitlines()
    assert len(text) == 1 + 6
    assert (tmp_path / "out" / "sweep.md").is_file()


def test_a_failing_results_file_is_raised_after_the_cluster_has_closed(tmp_path, monkeypatch):
    """If writing results.csv fails, the sweep still waits for its cluster to close before the
    error reaches the caller (no worker processes left behind), and every finished batch stays
    on disk for the rerun."""
    import threading

    import omni_vehicle.study.sweep as sweep

    real_close = sweep._close
    events = []
    writing_failed = threading.Event()

    def recording_close(client, cluster):
        assert writing_failed.wait(timeout=60)  # close only once the writing has failed
        real_close(client, cluster)
        events.append(("closed", cluster.status.name))

    def failing_results_csv(*args, **kwargs):
        events.append("results.csv")
        writing_failed.set()
        raise OSError("disk full")

    monkeypatch.setattr(sweep, "_close", recording_close)
    monkeypatch.setattr(sweep, "results_csv", failing_results_csv)
    with pytest.raises(OSError, match="disk full"):
        run_sweep(write_tiny_study(tmp_path), tmp_path / "out", workers=1)
    events.append("raised")
    assert events == ["results.csv", ("closed", "closed"), "raised"]
    assert not (tmp_path / "out" / "results.csv").exists()
    monkeypatch.undo()
    again = run_sweep(write_tiny_study(tmp_path), tmp_path / "out", workers=0)
    assert (again.batches_skipped, again.batches_run) == (again.batches_total, 0)
    assert len((tmp_path / "out" / "results.csv").read_text().splitlines()) == 1 + 6


def test_progress_bar_counts_cases_done_and_failed_with_an_eta_and_starts_at_a_rerun(
        tmp_path, capsys):
    study = write_tiny_study(tmp_path)
    run_sweep(study, tmp_path / "out", workers=0, report=False, progress=True)
    frames = capsys.readouterr().err.replace("\r", "\n").split("\n")
    last = [f for f in frames if f.startswith("sweep")][-1]
    assert "6/6" in last and "failed=2" in last  # the two invalid vehicles
    assert re.search(r"\[\d\d:\d\d<\d\d:\d\d", last)  # elapsed < remaining (the ETA)
    (tmp_path / "out" / "batches" / "batch_00003.json").unlink()
    run_sweep(study, tmp_path / "out", workers=0, report=False, progress=True)
    frames = [f for f in capsys.readouterr().err.replace("\r", "\n").split("\n")
              if f.startswith("sweep")]
    assert "5/6" in frames[0] and "6/6" in frames[-1]  # the finished batches count from start
    run_sweep(study, tmp_path / "out", workers=0, report=False)
    assert capsys.readouterr().err == ""  # no bar unless asked for
