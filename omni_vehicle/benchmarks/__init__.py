"""Benchmarks of the model and of the node suite: numbers that are printed, never asserted.

- :mod:`omni_vehicle.benchmarks.model`: one ``Simulator.step()``, batch throughput, cost
  against the number of pods, cold compile (``bench_results``);
- :mod:`omni_vehicle.benchmarks.plant`, :mod:`~omni_vehicle.benchmarks.friction`,
  :mod:`~omni_vehicle.benchmarks.foxglove`, :mod:`~omni_vehicle.benchmarks.study`: the plant
  node, the friction contact model, the Foxglove bridge, design studies.
- :mod:`omni_vehicle.benchmarks.latency`: cmd_vel -> pod_setpoints latency of a kinematics
  process (``latency_results``).
- :mod:`omni_vehicle.benchmarks.system`: the load run (three 1 kHz cmd_vel floods against plant,
  kinematics and recorder processes: plant overruns, recorder loss, latency under load;
  ``load_results``) and the as-fast-as-possible real-time factor of the node suite on the
  paper's manoeuvre (``realtime_factor_results``).
- :mod:`omni_vehicle.benchmarks.recorder`: recorder throughput and loss at 1 kHz (the recorder's
  own benchmark).

The plant's CPU share at real time is measured by ``omni_vehicle.benchmarks.plant``
(``measure_cpu_share``), not repeated here. Node processes (isolated environment, command lines,
CPU time, lifetime) are :mod:`omni_vehicle.benchmarks.process`, shared with the system tests.
"""
