"""Cold start of the compiled model: is the numba cache warm, and warming it.

Every kernel of the model is compiled by numba with ``cache=True``: the first start on a machine
compiles them (tens of seconds), later starts load the machine code from the cache. This module
lets a program say so before it happens (:func:`compile_notice`) and lets an installer pay the
compile once, up front (:func:`warm_up`; ``./run`` calls it when it sets up the venv, and
``python -m omni_vehicle.model._warmup`` does it by hand).

Where the cache lives is numba's rule: ``$NUMBA_CACHE_DIR`` if set; else ``__pycache__`` beside
the model's sources if that is writable; else a per-user cache directory (``~/.cache/numba``, or
``$XDG_CACHE_HOME/numba``, under the sources' absolute path), so a read-only install location
works too. :func:`is_cached` asks each kernel's own numba cache (the one numba will read, in
whichever of these places) whether it holds machine code for the kernel's current source: an
index is valid only for the source file's modification time and size and numba's version, so an
edited or reinstalled model, a new numba or an emptied cache directory all read as cold.

The kernels checked are the model's entry kernels: every compiled function of
``omni_vehicle.model`` (and of the compiled control loop built on it, ``control.kernels`` and
``study._loop``) that Python calls directly (``jit``; the ``ijit`` helpers are inlined into
them and have no cache entries of their own). :func:`warm_up` runs every one of them once; a
test checks that after it :func:`is_cached` is true, so a new kernel cannot be forgotten here.

Private module (numpy/numba only, no ROS): it reads numba's cache objects (``_cache``), which
is numba's internal API; if that changes, :func:`is_cached` answers False (a notice too many,
never a crash).
"""

from __future__ import annotations

import importlib
import sys
import time

import numpy as np

#: Modules holding the model's compiled kernels.
KERNEL_MODULES = (
    "omni_vehicle.model.angles",
    "omni_vehicle.model._stepper",
    "omni_vehicle.model.dynamics",
    "omni_vehicle.model.geometry",
    "omni_vehicle.model.kinematics",
    "omni_vehicle.model.loads",
    "omni_vehicle.model.tire",
    # the compiled control loop: the nodes' per-tick kernels and the offline closed loop
    "omni_vehicle.control.kernels",
    "omni_vehicle.study._loop",
)

#: Wall time of a cold compile of every kernel (:func:`warm_up` on an empty cache), rounded up.
#: The friction contact model made the stepper's kernel larger: measured 2026-12-17 19:34 UTC
#: on the project's 2-vCPU machine, 120-131 s wall (109 s CPU) while the host ran at about
#: 3-4x its normal speed; on an idle host about a minute. The time scales with the host's speed.
COLD_COMPILE_S = 90

NOTICE = "compiling the vehicle model (first start on this machine, about {seconds} s)"


def entry_kernels() -> list:
    """The model's compiled entry kernels (numba dispatchers with ``cache=True``, not inlined).

    Returns
    -------
    list of numba dispatchers, sorted by module and name.
    """
    from numba.core.registry import CPUDispatcher

    found = []
    for name in KERNEL_MODULES:
        module = importlib.import_module(name)
        for attr in sorted(vars(module)):
            obj = getattr(module, attr)
            if (isinstance(obj, CPUDispatcher) and obj.__module__ == name
                    and type(obj._cache).__name__ != "NullCache"  # cache=True
                    and obj.targetoptions.get("inline", "never") == "never"):
                found.append(obj)
    return found


def _has_cached_code(dispatcher) -> bool:
    """True if the dispatcher's numba cache has a valid index with at least one overload."""
    cache = dispatcher._cache
    index = cache._cache_file._load_index()  # {} when missing, stale or of another numba
    return bool(index)


def is_cached() -> bool:
    """True if every entry kernel of the model has machine code in numba's cache.

    Cheap (reads one small index file per kernel; compiles nothing). False when anything is
    missing or stale, and when numba's cache objects cannot be read at all.
    """
    try:
        kernels = entry_kernels()
        return bool(kernels) and all(_has_cached_code(k) for k in kernels)
    except Exception:  # numba internals changed: say "cold", never fail a start-up
        return False


def compile_notice() -> str | None:
    """The line to log before the first use of the model, or None when the cache is warm.

    Returns
    -------
    str or None
        ``"compiling the vehicle model (first start on this machine, about 30 s)"`` when
        :func:`is_cached` is false, else None.
    """
    if is_cached():
        return None
    return NOTICE.format(seconds=COLD_COMPILE_S)


def warm_up() -> float:
    """Compile (or load) every entry kernel of the model; return the wall time taken, s.

    Runs, on the default vehicle: one :class:`Simulator` step, one :class:`BatchSimulator` step
    (one thread), :class:`InverseKinematics`, :func:`inverse_kinematics`,
    :func:`forward_kinematics`, :func:`pod_frames`, :func:`~.angles.wrap_angle`,
    :func:`wheel_loads`, :func:`tire_resistance`, :func:`solve_dynamics`,
    :func:`reduced_dynamics`, and the control loop's kernels through their Python API (a
    world-frame scenario's twist and heading, the heading logic, the limiter) and a short
    offline closed loop. With a warm cache this takes about a second (loading); cold, about
    :data:`COLD_COMPILE_S`.
    """
    t0 = time.perf_counter()
    from . import (
        BatchSimulator,
        InverseKinematics,
        Simulator,
        Vehicle,
        forward_kinematics,
        inverse_kinematics,
        pod_frames,
        reduced_dynamics,
        solve_dynamics,
        tire_resistance,
        wheel_loads,
    )
    from .angles import wrap_angle

    vehicle = Vehicle.default()
    n = vehicle.n_pods
    zeros = np.zeros(n)
    twist = np.array([0.1, 0.0, 0.0])
    Simulator(vehicle).step()
    batch = BatchSimulator(vehicle, 2, threads=1)
    batch.step()
    batch.close()
    beta_dot, phi_dot = InverseKinematics(vehicle)(twist, zeros)
    inverse_kinematics(vehicle, twist, zeros)
    forward_kinematics(vehicle, zeros, beta_dot, phi_dot)
    pod_frames(vehicle, zeros)
    wrap_angle(zeros)
    loads = wheel_loads(vehicle, zeros)
    tire_resistance(vehicle, loads, phi_dot, zeros)
    u = np.concatenate([twist, beta_dot, phi_dot])
    solve_dynamics(vehicle, zeros, u, zeros, zeros, np.zeros(3))
    reduced_dynamics(vehicle, zeros, twist, zeros, zeros, np.zeros(3))
    _warm_control_loop(vehicle)
    return time.perf_counter() - t0


def _warm_control_loop(vehicle) -> None:
    """Every kernel of ``control.kernels`` and ``study._loop``, through the Python API."""
    from omni_vehicle.control import ScenarioHeading, effective_limits, limit_command, ramp_twist
    from omni_vehicle.control.heading import scenario_command
    from omni_vehicle.control.kernels import odom_yaw
    from omni_vehicle.scenario import Scenario
    from omni_vehicle.study.runner import LoopConfig, run_closed_loop

    scenario = Scenario.from_dict({"segments": [
        {"duration_s": 0.05, "frame": "world", "twist": [0.1, 0.0, 0.1]},
        {"duration_s": 0.05, "twist": [0.0, 0.1, 0.0], "blend_s": 0.02}]})
    scenario.twist_body(0.06, 0.1)
    scenario.heading(0.06)
    scenario.segment_index(0.06)
    scenario.target_path(0.05)  # the per-segment twist and yaw kernels
    scenario_command(scenario, 0.01, 0.0)
    headings = ScenarioHeading(scenario, "auto")
    headings.on_odom(0.0, 0)
    headings.start()
    headings.heading(0.01, 0)
    limits, _ = effective_limits(vehicle, max_wheel_speed_radps=0.0, max_steer_rate_radps=0.0,
                                 max_linear_accel_mps2=1.0, max_angular_accel_radps2=1.0)
    zeros = np.zeros(vehicle.n_pods)
    limit_command(vehicle, np.zeros(3), np.array([0.1, 0.0, 0.0]), zeros, 0.01, **limits)
    ramp_twist(np.zeros(3), np.array([0.1, 0.0, 0.0]), 0.01, 1.0, 1.0)
    odom_yaw(0.1)
    run_closed_loop(vehicle, scenario, loop=LoopConfig(hold_s=0.0))


def main(argv: list[str] | None = None) -> int:
    """``python -m omni_vehicle.model._warmup``: warm the cache, saying so in one line.

    Prints the :func:`compile_notice` line (or that the model is already compiled) before the
    work, so a user knows why the next seconds pass; exit status 1 (and a line on stderr) if
    numba's cache is still cold afterwards (no writable cache directory).
    """
    del argv
    notice = compile_notice()
    print(f"omni_vehicle: {notice or 'the vehicle model is already compiled for this machine'}",
          flush=True)
    if notice is None:
        return 0
    seconds = warm_up()
    if not is_cached():
        print(f"omni_vehicle: warm-up ran in {seconds:.0f} s but numba's cache is still cold "
              "(no writable cache directory?); every start will compile", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
