"""Benchmarks of the node suite across processes: numbers that are printed, never asserted.

- :mod:`omni_vehicle.benchmarks.latency`: cmd_vel -> pod_setpoints latency of a kinematics
  process (``latency_results``).
- :mod:`omni_vehicle.benchmarks.system`: the load run (three 1 kHz cmd_vel floods against plant,
  kinematics and recorder processes: plant overruns, recorder loss, latency under load;
  ``load_results``) and the as-fast-as-possible real-time factor of the node suite on the
  paper's manoeuvre (``realtime_factor_results``).
- :mod:`omni_vehicle.benchmarks.recorder`: recorder throughput and loss at 1 kHz (the recorder's
  own benchmark).

The plant's CPU share at real time is measured by ``omni_vehicle.benchmarks.plant``
(``measure_cpu_share``), not repeated here.
"""
