"""Joint motors: limits and per-joint PI velocity controllers.

Every joint (steering and wheel of each pod) has a PI velocity loop run once per simulator step
(zero-order hold: the torque is held over the step). Output limits, in order:

1. torque: |tau| <= torque_Nm;
2. power: |tau * rate| <= power_W (the motor's mechanical power, motoring or braking);
3. speed: at |rate| >= speed_radps no torque that drives the joint further past it.

Setpoints are clamped to +/- speed_radps. Anti-windup by back-calculation: the integrator is
driven by ``ki e + k_aw (tau_applied - tau_unlimited)``, so it stops growing while the output is
limited and recovers without overshoot when the limit releases.

Default gains (``ControllerConfig``), from the default vehicle: each wheel sees about a quarter of
the vehicle through its rolling row, a reflected inertia J_w = m r^2 / N + I_spin =
6804 * 0.2032^2 / 4 + 0.6 = 71 kg m^2; a steering joint moving its contact point sideways pushes
its share of the vehicle through the lever d, J_s = (m / N) d^2 + I_yaw + m_pod c^2 =
1701 * 0.15^2 + 4.0 + 2.6 = 45 kg m^2. On J s^2 + Kp s + Ki we put the proportional bandwidth at
Kp / J = 40 rad/s and the PI zero at Ki / Kp = 2 rad/s, next to the slow closed-loop pole (-2.1),
so the zero adds almost no overshoot (a PI with a double pole at -10 overshoots 13 %):
Kp = 2800 N m s, Ki = 5600 N m (wheel); Kp = 1800 N m s, Ki = 3600 N m (steer). Kp dt / J stays
<= 0.3 even for a bare pod (6.6 kg m^2) at dt = 1 ms. Measured on the default vehicle: a 1 mph
forward step from rest is torque-limited at 1000 N m for ~0.15 s (4.9 kN at the tread, traction
utilisation <= 0.6), reaches 98 % of the setpoint in 0.5 s without overshoot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from ._jit import ijit


@dataclass(frozen=True)
class ControllerConfig:
    """Gains of the per-joint PI velocity controllers (same for all pods).

    Attributes
    ----------
    steer_kp_Nms_per_rad, steer_ki_Nm_per_rad : float
        Steering loop gains (>= 0): tau = kp e + ki integral(e), e in rad/s.
    wheel_kp_Nms_per_rad, wheel_ki_Nm_per_rad : float
        Wheel loop gains (>= 0).
    anti_windup_per_s : float
        Back-calculation gain k_aw (>= 0), 1/s; default 2 ki / kp = 4.
    steer_position_gain_per_s : float
        When steering-angle setpoints are given (``set_setpoints(..., beta_sp=...)``), the rate
        setpoint becomes beta_dot_sp + k (beta_sp - beta) (wrapped), correcting drift (>= 0).
    limit_torque_mode : bool
        Apply the motor limits (torque, power, speed) to commanded torques in torque mode too.
    project_integrators : bool
        Keep only the part of the PI integrators that moves the vehicle (their projection onto
        the range of the joint-rate map T of corrected Eq. 6). False (default, the paper's
        independent joint loops): integrators of an over-actuated vehicle (2N motors, 3 DOF)
        keep internal torques that make the pods push against each other, also at rest. True:
        a coordinated control law whose integral action never fights; the proportional parts
        still do during transients.
    """

    steer_kp_Nms_per_rad: float = 1800.0
    steer_ki_Nm_per_rad: float = 3600.0
    wheel_kp_Nms_per_rad: float = 2800.0
    wheel_ki_Nm_per_rad: float = 5600.0
    anti_windup_per_s: float = 4.0
    steer_position_gain_per_s: float = 2.0
    limit_torque_mode: bool = True
    project_integrators: bool = False

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name in ("limit_torque_mode", "project_integrators"):
                if not isinstance(v, bool):
                    raise ValueError(f"{f.name} must be a bool, got {v!r}")
                continue
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"{f.name} must be a finite number, got {v!r}")
            if v < 0:
                raise ValueError(f"{f.name} must be >= 0, got {v!r}")
            object.__setattr__(self, f.name, float(v))


@ijit
def limit_torque(tau, rate, tmax, wmax, pmax):
    """Apply torque, power and speed limits to a joint torque (compiled)."""
    if tau > tmax:
        tau = tmax
    elif tau < -tmax:
        tau = -tmax
    arate = abs(rate)
    if abs(tau) * arate > pmax:
        tau = math.copysign(pmax / arate, tau)
    if arate >= wmax and tau * rate > 0.0:
        tau = 0.0
    return tau


@ijit
def pi_step(sp, rate, integ, kp, ki, kaw, tmax, wmax, pmax, dt):
    """One PI update; returns ``(tau_applied, new_integrator)`` (compiled)."""
    if sp > wmax:
        sp = wmax
    elif sp < -wmax:
        sp = -wmax
    e = sp - rate
    tu = kp * e + integ
    tau = limit_torque(tu, rate, tmax, wmax, pmax)
    integ += dt * (ki * e + kaw * (tau - tu))
    return tau, integ
