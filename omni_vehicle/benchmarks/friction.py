"""Benchmarks of the friction contact model against the no-slip step (issue: wheels that slip).

Side by side in one run, on the default 4-pod vehicle at dt = 1 ms (medians of repeats,
wall clock; per step inside one ``Simulator.step(n)`` call):

* ``no_slip_step_us``: the paper's model (``contact_model="no_slip"``) driving a turning twist;
* ``stick_step_us``: the friction model on the same drive, where nothing slides (every step is
  the no-slip step plus the multipliers' disc check);
* ``sliding_step_us``: the friction model with all four pods sliding (a sideways push of twice
  mu m g on mu = 0.1 with the wheels aligned: a steady slide);
* the ratios of the last two to the first (targets: stick <= 1.5x, sliding <= 4x);
* ``batch_friction_vsteps_per_s``: ``BatchSimulator`` at B = 1024 with the friction model on the
  stick-only drive (target >= 0.5 M vehicle-steps/s on 2 cores);
* ``host_speed_model_step_us``: one ``Simulator.step()`` from Python (the host-speed reference
  every absolute number here goes with).
"""

from __future__ import annotations

import statistics
import time

import numpy as np

from omni_vehicle.benchmarks.plant import host_speed_model_step_us
from omni_vehicle.model import (
    BatchSimulator,
    Simulator,
    TireMaterial,
    Vehicle,
    inverse_kinematics,
)

DT = 0.001


def _drive(sim, vehicle: Vehicle) -> None:
    """Setpoints of a turning twist at the current steering angles (consistent: no fighting)."""
    beta = sim.state.beta
    bd, pd = inverse_kinematics(vehicle, np.broadcast_to([0.3, 0.1, 0.2], beta.shape[:-1] + (3,)),
                                beta)
    sim.set_setpoints(bd, pd)


def _per_step_us(sim, steps: int, repeats: int) -> float:
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        sim.step(steps)
        samples.append((time.perf_counter() - t0) / steps * 1e6)
    return statistics.median(samples)




def friction_results(quick: bool = False) -> dict:
    """The numbers of the module docstring, as a dict."""
    steps = 2000 if quick else 10000
    repeats = 5 if quick else 9
    veh = Vehicle.default()
    res: dict = {"host_speed_model_step_us": round(host_speed_model_step_us(), 2)}
    no_slip = Simulator(veh, DT, contact_model="no_slip")
    stick = Simulator(veh, DT, contact_model="friction")
    for sim in (no_slip, stick):
        _drive(sim, veh)
        sim.step(100)
    # sliding: mu = 0.1, wheels aligned with x, pushed sideways at 2 mu m g
    mu = 0.1
    ice = veh.replace(material=TireMaterial(friction_coefficient=mu))
    aligned = np.array([-p.angle_rad for p in ice.pods])
    slide = Simulator(ice, DT, initial_beta=aligned, tire_resistance=False)
    slide.set_setpoints(np.zeros(4), np.zeros(4))
    slide.set_wrench([0.0, 2.0 * mu * ice.total_mass_kg * ice.gravity_mps2, 0.0])
    slide.step(300)
    # Alternate the three so host-speed drift hits each alike.
    t_ns, t_st, t_sl = [], [], []
    for _ in range(repeats):
        t_ns.append(_per_step_us(no_slip, steps, 1))
        t_st.append(_per_step_us(stick, steps, 1))
        t_sl.append(_per_step_us(slide, steps // 4, 1))
    out = slide.step()
    res["sliding_pods_during_measurement"] = int(out.sliding.sum())
    res["stick_pods_sliding"] = int(stick.step().sliding.sum())
    ns, st, sl = (statistics.median(t) for t in (t_ns, t_st, t_sl))
    res["no_slip_step_us"] = round(ns, 3)
    res["stick_step_us"] = round(st, 3)
    res["sliding_step_us"] = round(sl, 3)
    res["stick_over_no_slip"] = round(st / ns, 2)
    res["sliding_over_no_slip"] = round(sl / ns, 2)
    batch = 1024
    bsim = BatchSimulator(veh, batch, DT, contact_model="friction")
    _drive(bsim, veh)
    bsim.step(10)
    bsteps = 200 if quick else 1000
    rates = []
    for _ in range(3 if quick else 5):
        t0 = time.perf_counter()
        bsim.step(bsteps)
        rates.append(batch * bsteps / (time.perf_counter() - t0))
    bsim.close()
    res["batch_friction_vsteps_per_s"] = round(statistics.median(rates))
    res["batch_threads"] = bsim.threads
    return res
