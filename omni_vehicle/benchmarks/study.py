"""Benchmarks of design studies (``omni-vehicle bench --only study``).

Numbers (medians where repeated), all with the host-speed reference ``host_speed_model_step_us``
(one ``Simulator.step()`` of the default vehicle, measured in the same run the way the plant
section does):

- ``case_s_fig14``: one Fig. 14 case in this process (offline closed loop + summary), split
  into ``loop_s`` and ``summary_s``; ``cases_per_s_per_core`` = 1 / case_s_fig14;
- ``model_calls_s``: the model calls of that loop alone (per control period ``step(10)``,
  ``state``, the traction table, the inverse kinematics and ``set_setpoints``, replaying the
  case's own commands): the floor the runner cannot go below without a cheaper model API;
  ``control_logic_s`` = loop_s - model_calls_s is the runner's own share (heading, scenario,
  limiter, bookkeeping);
- ``parallel_efficiency_2_workers``: the same M cases serially in this process (T1) and on a
  warmed-up 2-process LocalCluster (T2, cluster start excluded): T1 / (2 T2);
- ``dask_overhead_per_case_s`` = (2 T2 - T1) / M, and as a fraction of a case;
- ``study_wall_s``: a whole ``run_sweep`` of ``study_cases`` Fig. 14 cases on a fresh 2-worker
  LocalCluster, cluster start and the envelope included (1,000 cases in full mode; quick mode
  runs fewer and also gives the extrapolation to 1,000).
"""

from __future__ import annotations

import os
import statistics
import tempfile
import time
from pathlib import Path

from omni_vehicle.benchmarks.plant import host_speed_model_step_us


def _study_file(d: Path, n_cases: int) -> Path:
    """A study of ``n_cases`` Fig. 14 cases (payload mass over a grid)."""
    masses = [2000.0 + 4000.0 * i / max(n_cases - 1, 1) for i in range(n_cases)]
    p = d / f"bench_{n_cases}.yaml"
    p.write_text("study:\n  name: bench\n  scenarios: [fig14]\n  vary:\n"
                 f"    payload_mass_kg: {masses!r}\n")
    return p


def _warm(_=None) -> bool:
    """Imports and compiled kernels loaded in a worker (what its first case would otherwise
    pay): a 0.1 s closed loop and its summary."""
    from omni_vehicle.model import Vehicle
    from omni_vehicle.scenario import Scenario
    from omni_vehicle.study.cases import evaluate_batch  # noqa: F401 (the task's own imports)
    from omni_vehicle.study.runner import run_closed_loop

    short = Scenario.from_dict({"segments": [{"duration_s": 0.1, "twist": [0.1, 0.0, 0.0]}]})
    run_closed_loop(Vehicle.default(), short).summary()
    return True


def _model_calls_s(vehicle, res) -> float:
    """Seconds of the model calls alone of the closed loop that produced ``res`` (docstring)."""
    import numpy as np

    from omni_vehicle.model import InverseKinematics, Simulator
    from omni_vehicle.study.runner import RECORDED_FIELDS, LoopConfig

    steps = LoopConfig().steps_per_period
    sim, ik = Simulator(vehicle), InverseKinematics(vehicle)
    zeros = np.zeros(vehicle.n_pods)
    sim.set_setpoints(zeros, zeros)
    twists, betas = list(res.limited_twist), list(res.beta)
    t0 = time.perf_counter()
    for twist, beta in zip(twists, betas, strict=True):
        out = sim.step(steps)
        sim.state  # noqa: B018 (the runner reads it every period)
        out.table(RECORDED_FIELDS)
        beta_dot, phi_dot = ik(twist, beta)
        sim.set_setpoints(beta_dot, phi_dot)
    return time.perf_counter() - t0


def bench_results(quick: bool = False) -> dict:
    """All study benchmark numbers; ``quick`` = fewer repeats and a smaller whole study."""
    from dask.distributed import Client, LocalCluster

    from omni_vehicle.model import Vehicle
    from omni_vehicle.scenario import Scenario
    from omni_vehicle.study.runner import run_closed_loop
    from omni_vehicle.study.spec import load_study
    from omni_vehicle.study.sweep import run_sweep

    results: dict = {"host_speed_model_step_us": host_speed_model_step_us()}
    vehicle, scenario = Vehicle.default(), Scenario.default()
    run_closed_loop(vehicle, scenario).summary()  # warm: kernels loaded, imports done
    loops, sums, floors = [], [], []
    for _ in range(2 if quick else 5):
        t0 = time.perf_counter()
        res = run_closed_loop(vehicle, scenario)
        t1 = time.perf_counter()
        res.summary()
        t2 = time.perf_counter()
        loops.append(t1 - t0)
        sums.append(t2 - t1)
        floors.append(_model_calls_s(vehicle, res))  # side by side with the loop it replays
    case_s = statistics.median(a + b for a, b in zip(loops, sums, strict=True))
    results.update(
        scenario=f"fig14 ({scenario.duration_s:.1f} s + 0.5 s hold)",
        case_s_fig14=case_s,
        loop_s=statistics.median(loops),
        summary_s=statistics.median(sums),
        model_calls_s=statistics.median(floors),
        control_logic_s=statistics.median(a - b for a, b in zip(loops, floors, strict=True)),
        cases_per_s_per_core=1.0 / case_s,
        cases_per_s_per_core_target=20.0,
    )

    m = 8 if quick else 16
    with tempfile.TemporaryDirectory(prefix="omni_study_bench_") as tmp:
        tmp = Path(tmp)
        study = load_study(_study_file(tmp, m))
        t0 = time.perf_counter()
        run_sweep(study, tmp / "serial", workers=0, report=False)
        t1_s = time.perf_counter() - t0
        cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                               host="127.0.0.1", dashboard_address=None, silence_logs=40)
        try:
            with Client(cluster) as client:
                client.run(_warm)
                t0 = time.perf_counter()
                run_sweep(study, tmp / "dask", scheduler=cluster.scheduler_address,
                          report=False)
                t2_s = time.perf_counter() - t0
        finally:
            cluster.close()
        results.update(
            parallel_cases=m,
            serial_wall_s=t1_s,
            dask_2_workers_wall_s=t2_s,
            parallel_efficiency_2_workers=t1_s / (2.0 * t2_s),
            parallel_efficiency_target=0.8,
            dask_overhead_per_case_s=(2.0 * t2_s - t1_s) / m,
            dask_overhead_fraction_of_case=(2.0 * t2_s - t1_s) / t1_s,
            dask_overhead_target=0.10,
        )

        n = 20 if quick else 1000
        big = load_study(_study_file(tmp, n))
        t0 = time.perf_counter()
        run_sweep(big, tmp / "big", workers=2)
        wall = time.perf_counter() - t0
        results.update(study_cases=n, study_wall_s=wall, study_workers=2,
                       study_1000_cases_target_s=60.0)
        if n != 1000:
            results["study_1000_cases_wall_s_extrapolated"] = wall * 1000.0 / n
    results["cpus"] = os.cpu_count()
    return results


def main(argv: list[str] | None = None) -> int:
    """Print the numbers (``--quick`` for the short version)."""
    import argparse
    import json

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true")
    opts = p.parse_args(argv)
    print(json.dumps(bench_results(quick=opts.quick), indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
