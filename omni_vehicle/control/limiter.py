"""Command shaping of the kinematics node: acceleration ramps and joint-limit scaling of a twist.

ROS-free (numpy and the model's inverse kinematics only), so it is tested without a graph. The
one owner of this rule is its compiled kernel (:func:`omni_vehicle.control.kernels.limit_twist`):
the ``kinematics`` node calls it through :func:`limit_command` every period, the offline closed
loop (:mod:`omni_vehicle.study.runner`) from compiled code.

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

from dataclasses import dataclass

import numpy as np

from omni_vehicle.control import kernels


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
    """Move ``previous`` towards ``target`` within the acceleration limits (rule 1).

    Returns
    -------
    twist : ndarray (3,)
    limited : bool
        True if the target was not reached this period.
    """
    twist = np.empty(3)
    limited = kernels.ramp_twist(_twist3("previous", previous), _twist3("target", target),
                                 float(dt_s), float(max_linear_accel_mps2),
                                 float(max_angular_accel_radps2), twist)
    return twist, bool(limited)


def _twist3(name: str, value) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != (3,):
        raise ValueError(f"{name} must have shape (3,), got {arr.shape}")
    return arr


def _packed_pods(vehicle) -> np.ndarray:
    """The packed pod table the compiled inverse kinematics reads, from a vehicle or its bound
    :class:`~omni_vehicle.model.InverseKinematics` (which already holds it)."""
    from omni_vehicle.model import InverseKinematics
    from omni_vehicle.model._pack import pack_vehicle

    if isinstance(vehicle, InverseKinematics):
        return vehicle.packed_pods
    return pack_vehicle(vehicle)[0]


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

    Compiled: :func:`omni_vehicle.control.kernels.limit_twist`, which the offline closed loop
    runs too.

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

    Raises
    ------
    ValueError
        Wrong shapes, or a non-finite twist or ``beta``.
    """
    pp = _packed_pods(vehicle)
    n = pp.shape[0]
    beta = np.asarray(beta, dtype=np.float64)
    if beta.shape != (n,):
        raise ValueError(f"beta must have shape ({n},), got {beta.shape}")
    previous, target = _twist3("previous", previous), _twist3("target", target)
    twist, beta_dot, phi_dot = np.empty(3), np.empty(n), np.empty(n)
    scale, limiting, ok = kernels.limit_twist(
        pp, previous, target, beta, float(dt_s), float(max_linear_accel_mps2),
        float(max_angular_accel_radps2), float(max_wheel_speed_radps),
        float(max_steer_rate_radps), twist, beta_dot, phi_dot)
    if not ok:
        raise ValueError(f"twist_body and beta must be finite, got {twist!r} and {beta!r}")
    return LimitedCommand(twist, beta_dot, phi_dot, float(scale),
                          kernels.LIMITING_NAMES[limiting])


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
