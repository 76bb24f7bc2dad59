"""Benchmarks of design studies (``omni-vehicle bench --only study``).

Numbers (medians where repeated), all with the host-speed reference ``host_speed_model_step_us``
(one ``Simulator.step()`` of the default vehicle, measured the way the plant section does: here
the median of three readings, at the section's start, after the case timings and after the
rounds, all printed in ``host_speed_readings_us``):

- ``case_s_fig14``: one Fig. 14 case in this process (offline closed loop + summary), split
  into ``loop_s`` (the compiled closed loop: model steps and the per-tick control kernels) and
  ``summary_s``; ``cases_per_s_per_core`` = 1 / case_s_fig14; ``worker_case_s``: a case as a
  worker runs it (:func:`omni_vehicle.study.cases.evaluate_batch`: the vehicle variant built
  from its YAML mapping, the loop, the summary and the result row);
- steady-state parallel costs: ``m_large`` cases evaluated in this process
  (:func:`~omni_vehicle.study.cases.evaluate_batch`, no batch files: the strict serial
  baseline), sweeps of ``m_small`` and ``m_large`` cases on a warmed-up 2-process LocalCluster
  (cluster start and the workers' first kernel load excluded), and the ``m_large`` cases in two
  plain processes (below); in 3 ``rounds`` (serial, plain, Dask, then Dask, plain, serial, then
  the first order again, so that a drift of the host's speed weighs on all three alike; the
  median rejects one round hit by the host's noise; ``m_large`` = 120 in full mode, 64 in quick
  mode). Per
  case ``serial_case_s`` = T1(m_large) / m_large and ``dask_case_s`` = (T2(m_large) -
  T2(m_small)) / (m_large - m_small) (the wall time one more case adds on 2 workers); the
  fixed cost of a sweep on a running cluster (client connection, payload scatter, the result
  table) ``dask_sweep_fixed_s`` = T2(m_small) - m_small * dask_case_s;
  ``parallel_efficiency_2_workers`` = serial_case_s / (2 dask_case_s);
- the same ``m_large`` cases in two plain spawned processes, half each, started together
  (``plain_case_s`` = their wall time / m_large; no scheduler, no Dask): what the two cores
  give without Dask. ``dask_overhead_fraction_of_case`` = dask_case_s / plain_case_s - 1: the
  time Dask adds to a case (its worker threads, scheduling, the results' transfer), the
  machine's own cost of running two at once (``plain_parallel_efficiency`` =
  serial_case_s / (2 plain_case_s)) aside; ``parallel_loss_fraction_of_case`` =
  2 dask_case_s / serial_case_s - 1 is the two together;
- ``study_wall_s``: a whole ``run_sweep`` of ``study_cases`` Fig. 14 cases on a fresh 2-worker
  LocalCluster, cluster start, the workers' first kernel load and the envelope (figures)
  included: 1,000 cases in full mode; quick mode runs 100 and extrapolates to 1,000 as
  study_wall_s + 900 dask_case_s (the fixed costs once);
- the issue's targets were set on a host where a 39.5 s Fig. 14 run took 0.095 s in a Python
  loop over ``Simulator.step`` (``ISSUE_HOST_STEP_US`` = 0.095 s / 39,500 steps = 2.41 us a
  step). ``host_slowdown_vs_issue_host`` = host_speed_model_step_us / ISSUE_HOST_STEP_US, and
  the two absolute targets scaled by it: ``cases_per_s_per_core_at_issue_host_speed`` and
  ``study_1000_cases_wall_s_at_issue_host_speed`` (ratios, not measurements of another host).
"""

from __future__ import annotations

import os
import statistics
import tempfile
import time
from pathlib import Path

from omni_vehicle.benchmarks.plant import host_speed_model_step_us

#: One ``Simulator.step()`` on the host the issue's targets were written for, us: "a Fig. 14 run
#: of 39.5 s takes 0.095 s in a plain Python loop over Simulator.step" (39,500 steps of 1 ms).
ISSUE_HOST_STEP_US = 0.095 / 39_500 * 1e6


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


_BARRIER = None


def _plain_init(barrier) -> None:
    global _BARRIER
    _BARRIER = barrier
    _warm()


def _plain_half(payload, cases) -> tuple[float, float]:
    """One plain process's half of the cases: waits until the other process holds its half
    (so the two run together, each process one half), then runs them; (start, end) on the
    system's monotonic clock."""
    from omni_vehicle.study.cases import evaluate_batch

    _BARRIER.wait()
    t0 = time.perf_counter()
    evaluate_batch(payload, cases)
    return t0, time.perf_counter()


def _plain_pool():
    """Two plain spawned processes with the kernels loaded (a ``multiprocessing`` pool)."""
    import multiprocessing

    ctx = multiprocessing.get_context("spawn")
    return ctx.Pool(2, initializer=_plain_init, initargs=(ctx.Barrier(2),))


def _plain_processes_s(pool, payload, cases) -> float:
    """``cases`` in the two processes of ``pool``, half each, run together: the wall time from
    the first start to the last end, s."""
    half = len(cases) // 2
    spans = pool.starmap(_plain_half, [(payload, cases[:half]), (payload, cases[half:])],
                         chunksize=1)
    return max(e for _, e in spans) - min(s for s, _ in spans)


def _sweep_s(study, out: Path, **kw) -> float:
    from omni_vehicle.study.sweep import run_sweep

    t0 = time.perf_counter()
    run_sweep(study, out, report=False, **kw)
    return time.perf_counter() - t0


def bench_results(quick: bool = False) -> dict:
    """All study benchmark numbers; ``quick`` = fewer repeats and a smaller whole study."""
    from dask.distributed import Client

    from omni_vehicle.model import Vehicle
    from omni_vehicle.scenario import Scenario
    from omni_vehicle.study.cases import evaluate_batch
    from omni_vehicle.study.runner import run_closed_loop
    from omni_vehicle.study.spec import load_study
    from omni_vehicle.study.sweep import _local_cluster, payload_of, run_sweep

    # The host-speed reference: the median of three readings, at the start, after the case
    # timings and after the rounds (one reading can fall in a burst of the shared host's noise).
    host = [host_speed_model_step_us()]
    results: dict = {}
    vehicle, scenario = Vehicle.default(), Scenario.default()
    run_closed_loop(vehicle, scenario).summary()  # warm: kernels loaded, imports done
    loops, sums = [], []
    for _ in range(3 if quick else 7):
        t0 = time.perf_counter()
        res = run_closed_loop(vehicle, scenario)
        t1 = time.perf_counter()
        res.summary()
        t2 = time.perf_counter()
        loops.append(t1 - t0)
        sums.append(t2 - t1)
    case_s = statistics.median(a + b for a, b in zip(loops, sums, strict=True))
    results.update(
        scenario=f"fig14 ({scenario.duration_s:.1f} s + 0.5 s hold)",
        case_s_fig14=case_s,
        loop_s=statistics.median(loops),
        summary_s=statistics.median(sums),
        cases_per_s_per_core=1.0 / case_s,
        cases_per_s_per_core_target=20.0,
    )
    host.append(host_speed_model_step_us())

    m_small, m_large = (16, 64) if quick else (16, 120)
    with tempfile.TemporaryDirectory(prefix="omni_study_bench_") as tmp:
        tmp = Path(tmp)
        small, large = load_study(_study_file(tmp, m_small)), load_study(_study_file(tmp, m_large))
        payload, cases = payload_of(large), large.cases()
        t0 = time.perf_counter()
        evaluate_batch(payload, cases[:m_small])
        results["worker_case_s"] = (time.perf_counter() - t0) / m_small
        # serial, plain processes and Dask, in rounds: ABC, CBA, ABC (a drift of the host's
        # speed over the rounds then weighs on all three alike); medians over the rounds
        rounds = 3
        order = ("serial", "plain", "dask")
        per_case: dict[str, list[float]] = {"serial": [], "plain": [], "dask": [], "fixed": []}
        cluster = _local_cluster(2)  # the sweep's own LocalCluster, started here to warm it
        try:
            with Client(cluster) as client, _plain_pool() as pool:
                client.run(_warm)
                address = cluster.scheduler_address
                for r in range(rounds):
                    for what in order if r % 2 == 0 else order[::-1]:
                        if what == "serial":
                            t0 = time.perf_counter()
                            evaluate_batch(payload, cases)
                            per_case["serial"].append((time.perf_counter() - t0) / m_large)
                        elif what == "plain":
                            per_case["plain"].append(_plain_processes_s(pool, payload, cases)
                                                     / m_large)
                        else:
                            t2_small = _sweep_s(small, tmp / f"dask_small_{r}", scheduler=address)
                            t2_large = _sweep_s(large, tmp / f"dask_large_{r}", scheduler=address)
                            dask = (t2_large - t2_small) / (m_large - m_small)
                            per_case["dask"].append(dask)
                            per_case["fixed"].append(t2_small - m_small * dask)
        finally:
            cluster.close()
        host.append(host_speed_model_step_us())
        serial_case, plain_case, dask_case, fixed = (
            statistics.median(per_case[k]) for k in ("serial", "plain", "dask", "fixed"))
        results.update(
            m_small=m_small,
            m_large=m_large,
            serial_case_s=serial_case,
            dask_case_s=dask_case,
            dask_sweep_fixed_s=fixed,
            rounds=rounds,
            parallel_efficiency_2_workers=serial_case / (2.0 * dask_case),
            parallel_efficiency_target=0.8,
            plain_case_s=plain_case,
            plain_parallel_efficiency=serial_case / (2.0 * plain_case),
            dask_overhead_fraction_of_case=dask_case / plain_case - 1.0,
            dask_overhead_target=0.10,
            parallel_loss_fraction_of_case=(2.0 * dask_case - serial_case) / serial_case,
        )

        n = 100 if quick else 1000
        big = load_study(_study_file(tmp, n))
        t0 = time.perf_counter()
        run_sweep(big, tmp / "big", workers=2)
        wall = time.perf_counter() - t0
        results.update(study_cases=n, study_wall_s=wall, study_workers=2,
                       study_1000_cases_target_s=60.0)
        if n != 1000:
            results["study_1000_cases_wall_s_extrapolated"] = wall + (1000 - n) * dask_case
    results = {"host_speed_model_step_us": statistics.median(host),  # printed first
               "host_speed_readings_us": [round(h, 3) for h in host], **results}
    slow = results["host_speed_model_step_us"] / ISSUE_HOST_STEP_US
    wall_1000 = results.get("study_1000_cases_wall_s_extrapolated", results["study_wall_s"])
    results.update(
        issue_host_step_us=ISSUE_HOST_STEP_US,
        host_slowdown_vs_issue_host=slow,
        cases_per_s_per_core_at_issue_host_speed=results["cases_per_s_per_core"] * slow,
        study_1000_cases_wall_s_at_issue_host_speed=wall_1000 / slow,
        cpus=os.cpu_count(),
    )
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
