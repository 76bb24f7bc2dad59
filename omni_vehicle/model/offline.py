"""Offline manoeuvres: :func:`simulate` runs a whole manoeuvre and returns named time series.

Each step the joint setpoints come from a twist command (its inverse kinematics at the current
steering angles, what the kinematics node does) or directly from a setpoint function; the
samples (:class:`~omni_vehicle.model.outputs.SimResult`) are taken at step starts.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from .geometry import check_array
from .kinematics import inverse_kinematics
from .motors import ControllerConfig
from .outputs import OUTPUT_FIELDS, SimResult
from .simulator import Simulator, check_dt
from .state import SimState
from .vehicle import Vehicle


def simulate(vehicle: Vehicle, *, twist_fn: Callable[[float], object] | None = None,
             setpoint_fn: Callable[[float, SimState], tuple] | None = None,
             duration_s: float, dt_s: float = 0.001, controller: ControllerConfig | None = None,
             record_every: int = 1, **sim_kwargs) -> SimResult:
    """Run a manoeuvre offline and return named time series.

    Parameters
    ----------
    vehicle : Vehicle
    twist_fn : callable ``t_s -> (v_x, v_y, omega)``, optional
        Commanded body twist; each step the joint setpoints are its inverse kinematics at the
        current steering angles (what the kinematics node does).
    setpoint_fn : callable ``(t_s, SimState) -> (beta_dot_sp, phi_dot_sp)``, optional
        Direct joint setpoints instead of ``twist_fn`` (exactly one of the two).
    duration_s : float
        Simulated time, s.
    dt_s : float
        Step, s.
    controller : ControllerConfig, optional
    record_every : int
        Record every k-th step (setpoints are still updated every step). Samples are taken at
        step starts, so the last one is at ``duration_s - dt_s`` (or earlier).
    **sim_kwargs
        Passed to :class:`Simulator` (``initial_pose``, ``initial_beta``, ...).
    """
    if (twist_fn is None) == (setpoint_fn is None):
        raise ValueError("give exactly one of twist_fn or setpoint_fn")
    dt = check_dt(dt_s)
    if not (isinstance(duration_s, (int, float)) and math.isfinite(duration_s)
            and duration_s > 0):
        raise ValueError(f"duration_s must be a positive number of seconds, got {duration_s!r}")
    if not isinstance(record_every, int) or record_every < 1:
        raise ValueError(f"record_every must be an int >= 1, got {record_every!r}")
    sim = Simulator(vehicle, dt, controller, **sim_kwargs)
    nsteps = max(1, int(round(duration_s / dt)))
    rows = []
    st = sim.state
    cmd = np.full(3, np.nan)
    for k in range(nsteps):
        t = k * dt
        if twist_fn is not None:
            cmd = check_array("twist_fn(t)", twist_fn(t), (3,), batch=False)
            bd, pd = inverse_kinematics(vehicle, cmd, st.beta)
        else:
            bd, pd = setpoint_fn(t, st)
        sim.set_setpoints(bd, pd)
        out = sim.step()  # describes time t: state st, torques held over [t, t + dt)
        if k % record_every == 0:
            rows.append((st, cmd, out))
        st = sim.state
    outputs = {name: np.array([o.as_dict()[name] for _, _, o in rows])
               for name in (*OUTPUT_FIELDS, "constraint_residual_mps")}
    return SimResult(
        t_s=np.array([s.t_s for s, _, _ in rows]),
        pose_world=np.array([s.pose_world for s, _, _ in rows]),
        beta=np.array([s.beta for s, _, _ in rows]),
        phi=np.array([s.phi for s, _, _ in rows]),
        u=np.array([s.u for s, _, _ in rows]),
        twist_cmd=np.array([c for _, c, _ in rows]),
        outputs=outputs,
    )
