"""Command shaping of the kinematics node: acceleration ramps and joint-limit scaling of a twist.

ROS-free (numpy and the model's inverse kinematics only), so it is tested without a graph. The
one owner of this rule: the ``kinematics`` node and the offline closed-loop runner
(:mod:`omni_vehicle.study.runner`) both call it.

Two rules, in this order, every control period:

1. **Acceleration**: the executed twist moves from the previous one towards the target along the
   straight line in twist space, by at most ``max_linear_accel_mps2 * dt`` in |(v_x, v_y)| and
   ``max_angular_accel_radps2 * dt`` in |omega| (one common factor, so the intermediate twists
   are blends of the two: the direction of the *change* is kept).
2. **Joint limits**: if the inverse kinematics of that twist at the current steering angles asks
   any wheel for more than ``max_wheel_speed_radps`` or any steering joint for more than
   ``max_steer_rate_radps``, the whole twist is scaled down by one factor. The setpoints are
   linear in the twist for fixed beta, so every joint scales by the same factor and the
   direction of motion is kept; clipping joints one by one would make the wheels fight.

Joint limits win over acceleration limits: a direction change that needs the pods to swing
around (beta_dot up to |v| / d) slows the vehicle as fast as the steering rate requires.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class LimitedCommand:
    """Result of one control period.

    Attributes
    ----------
    twist_body : ndarray (3,)
        Executed twist (v_x, v_y, omega), m/s and rad/s.
    beta_dot, phi_dot : ndarray (N,)
        Steering and wheel rate setpoints, rad/s.
    scale : float
        Joint-limit factor applied to the ramped twist (1 = not limited).
    limiting : str
        What limited the twist: ``"none"``, ``"acceleration"``, ``"wheel_speed"``,
        ``"steer_rate"``.
    """

    twist_body: np.ndarray
    beta_dot: np.ndarray
    phi_dot: np.ndarray
    scale: float
    limiting: str


def ramp_twist(
    previous: np.ndarray,
    target: np.ndarray,
    dt_s: float,
    max_linear_accel_mps2: float,
    max_angular_accel_radps2: float,
) -> tuple[np.ndarray, bool]:
    """Move ``previous`` towards ``target`` within the acceleration limits.

    Returns
    -------
    twist : ndarray (3,)
    limited : bool
        True if the target was not reached this period.
    """
    # Python floats, not (3,) arrays: the same IEEE operations (no fused multiply-add either
    # way), a fraction of the cost at one call per control period.
    px, py, pz = previous.tolist() if isinstance(previous, np.ndarray) else map(float, previous)
    tx, ty, tz = target.tolist() if isinstance(target, np.ndarray) else map(float, target)
    dx, dy, dz = tx - px, ty - py, tz - pz
    dv = math.hypot(dx, dy)
    dw = abs(dz)
    factor = 1.0
    if dv > max_linear_accel_mps2 * dt_s:
        factor = min(factor, max_linear_accel_mps2 * dt_s / dv)
    if dw > max_angular_accel_radps2 * dt_s:
        factor = min(factor, max_angular_accel_radps2 * dt_s / dw)
    twist = np.array((px + factor * dx, py + factor * dy, pz + factor * dz))
    return twist, factor < 1.0


def _kinematics():
    """The model's ``(InverseKinematics, inverse_kinematics)``, imported on first use.

    Importing this module stays cheap (no compiled model until a command is limited), and a
    control loop pays the import once, not every period.
    """
    global _KINEMATICS
    if _KINEMATICS is None:
        from omni_vehicle.model import InverseKinematics, inverse_kinematics

        _KINEMATICS = (InverseKinematics, inverse_kinematics)
    return _KINEMATICS


_KINEMATICS = None


def limit_command(
    vehicle,
    previous: np.ndarray,
    target: np.ndarray,
    beta: np.ndarray,
    dt_s: float,
    *,
    max_wheel_speed_radps: float,
    max_steer_rate_radps: float,
    max_linear_accel_mps2: float,
    max_angular_accel_radps2: float,
) -> LimitedCommand:
    """One control period: ramp, inverse kinematics at ``beta``, joint-limit scaling.

    Parameters
    ----------
    vehicle : omni_vehicle.model.Vehicle or omni_vehicle.model.InverseKinematics
        The vehicle, or its bound inverse kinematics (the same numbers, much cheaper per
        call: what a control loop passes).
    previous : ndarray (3,)
        Twist executed in the previous period.
    target : ndarray (3,)
        Commanded twist (zero after a timeout).
    beta : ndarray (N,)
        Current steering angles, rad.
    dt_s : float
        Control period, s.

    Returns
    -------
    LimitedCommand
    """
    InverseKinematics, inverse_kinematics = _kinematics()
    twist, ramped = ramp_twist(
        previous, target, dt_s, max_linear_accel_mps2, max_angular_accel_radps2
    )
    if isinstance(vehicle, InverseKinematics):
        beta_dot, phi_dot = vehicle(twist, beta)
    else:
        beta_dot, phi_dot = inverse_kinematics(vehicle, twist, beta)
    # max |.| over N joints: exact either way; Python's max over a short list is cheaper
    peak_wheel = max(map(abs, phi_dot.tolist()))
    peak_steer = max(map(abs, beta_dot.tolist()))
    scale = 1.0
    limiting = "acceleration" if ramped else "none"
    if peak_wheel > max_wheel_speed_radps:
        scale = max_wheel_speed_radps / peak_wheel
        limiting = "wheel_speed"
    if peak_steer * scale > max_steer_rate_radps:
        scale = max_steer_rate_radps / peak_steer
        limiting = "steer_rate"
    if scale < 1.0:
        twist = twist * scale
        beta_dot = beta_dot * scale
        phi_dot = phi_dot * scale
    return LimitedCommand(twist, beta_dot, phi_dot, scale, limiting)


def effective_limits(
    vehicle,
    *,
    max_wheel_speed_radps: float,
    max_steer_rate_radps: float,
    max_linear_accel_mps2: float,
    max_angular_accel_radps2: float,
) -> tuple[dict[str, float], list[str]]:
    """The limits :func:`limit_command` runs with, from the kinematics parameters.

    A joint-rate limit of 0 means the vehicle's slowest motor of that kind; a larger value than
    that motor allows is capped to it (with a warning for the caller to log).

    Returns
    -------
    limits : dict of str to float
        Keyword arguments of :func:`limit_command`.
    warnings : list of str
        One line per capped limit.
    """
    wheel_motor = min(p.wheel_motor.speed_radps for p in vehicle.pods)
    steer_motor = min(p.steer_motor.speed_radps for p in vehicle.pods)
    limits, warnings = {}, []
    for name, value, motor, what in (
        ("max_wheel_speed_radps", max_wheel_speed_radps, wheel_motor, "wheel"),
        ("max_steer_rate_radps", max_steer_rate_radps, steer_motor, "steering"),
    ):
        if value == 0.0:
            value = motor
        elif value > motor:
            warnings.append(
                f"{name} = {value:g} exceeds the {what} motor speed limit {motor:g} rad/s "
                "of the vehicle file; using the motor limit"
            )
            value = motor
        limits[name] = float(value)
    limits["max_linear_accel_mps2"] = max_linear_accel_mps2
    limits["max_angular_accel_radps2"] = max_angular_accel_radps2
    return limits, warnings
