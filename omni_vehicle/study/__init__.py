"""Design studies: many closed-loop runs of the vehicle over an envelope, and what they size.

- :mod:`omni_vehicle.study.runner`: the node suite's closed loop offline (no ROS), whose summary
  equals the lockstep demo's;
- :mod:`omni_vehicle.study.spec`: study files (``vary:`` grids and sampled ranges) and cases;
- :mod:`omni_vehicle.study.sweep`: running the cases serially or on Dask, resumably;
- :mod:`omni_vehicle.study.envelope`: ``results.csv``, ``sweep.md`` / ``sweep.json``, figures.

See ``docs/studies.md``.
"""

from omni_vehicle.study.runner import ClosedLoopResult, LoopConfig, run_closed_loop

__all__ = ["ClosedLoopResult", "LoopConfig", "run_closed_loop"]
