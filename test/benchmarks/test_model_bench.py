"""The benchmark module formats its numbers (no timing is asserted anywhere)."""

from __future__ import annotations

from omni_vehicle.benchmarks.model import N_SCALING, format_results, ring_vehicle


def test_ring_vehicles_for_scaling_are_valid():
    for n in N_SCALING:
        assert ring_vehicle(n).n_pods == n


def test_format_results_prints_every_number():
    res = {"step_us": 5.0, "step_cpu_us": 4.0, "compiled_step_us": 1.2,
           "compiled_step_cpu_us": 1.1, "batch_size": 1024, "batch_threads": 2,
           "batch_vsteps_per_s": 1.2e6, "batch_vsteps_per_cpu_s": 7e5,
           "cold_compile_s": 30.0, "cold_compile_cpu_s": 28.0,
           "machine": {"cpu_count": 2, "load_average_1min": 0.5, "python": "3.11",
                       "numba": "0.68"}}
    for metric in ("step_us", "step_cpu_us", "compiled_step_us", "compiled_step_cpu_us",
                   "batch_vsteps_per_s", "batch_vsteps_per_cpu_s"):
        res[f"n_scaling_{metric}"] = {"3": 1.0, "64": 10.0}
    res["n_scaling_batch_vsteps_per_cpu_s"] = {"3": 9e5}  # N = 64 batch skipped (quick)
    text = format_results(res)
    assert "1,200,000" in text and "cold numba compile" in text and "target <= 10 us" in text
