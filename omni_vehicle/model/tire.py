"""Tire rolling and turning resistance (paper Sec. 4.1, Eq. 22-30 with the ERRATA).

Per wheel with normal load F > 0 (N), spin rate phi_dot and absolute yaw rate
psi_dot = theta_dot + beta_dot_i:

* Eq. 24: delta_max = (F (R_o - R_i) / (E w sqrt(2 R_o)))^(2/3); contact half-length
  x_0 = sqrt(2 R_o delta_max) (the unstated relation).
* Eq. 25: rolling resistance tau_r = k h cbrt(F^4 R_o (R_o - R_i) / (E w)) with k = 2^(-5/3)
  (derived, default) or 2^(-2/3) (printed), see ``Vehicle.rolling_coefficient``.
* Eq. 26: twist angle delta_t = |psi_dot| x_0 / (|phi_dot| R_o).
* Eq. 28 (integrand |x|): shear turning resistance w G delta_t x_0^2, G = E / (2 (1 + nu)).
* Corrected Eq. 30: sliding turning friction (4 / pi) (1 - 2 / pi) mu F x_0.
* Turning resistance = min(shear, friction) (the paper's rule); as phi_dot -> 0 it tends to the
  friction value and stays finite (the division is never formed when it would exceed it).

Both act against the motion through a smooth sign x / sqrt(x^2 + eps^2) (eps =
``Vehicle.resistance_smoothing_radps``): continuous at zero speed, so no chattering, and
dissipative (torque * rate <= 0) everywhere. Zero or negative load gives zero resistance.
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import ijit, jit
from ._pack import P_KFRIC, P_KROLL, P_KSHEAR, P_KX0, V_EPS, pack_vehicle
from .geometry import check_array
from .vehicle import Vehicle


@ijit
def smooth_sign(x, eps):
    """x / sqrt(x^2 + eps^2): a smooth, odd, bounded sign (compiled)."""
    return x / math.sqrt(x * x + eps * eps)


@ijit
def load_constants(kx0, kroll, kfric, kshear, fz):
    """Load-dependent tire terms of one wheel (compiled).

    Returns ``(tau_roll, tau_fric, shear_k)``: rolling resistance (Eq. 25), sliding turning
    friction (corrected Eq. 30), both N m, and shear_k = w G x_0^3 / R_o (N m s... per unit
    |yaw| / |spin|, Eq. 26 + 28), all zero for F <= 0 (an unloaded wheel).
    """
    if not fz > 0.0:
        return 0.0, 0.0, 0.0
    c = np.cbrt(fz)
    x0 = kx0 * c  # Eq. 24 + x_0 = sqrt(2 R_o delta_max)
    return kroll * fz * c, kfric * fz * x0, kshear * x0 * x0 * x0


@ijit
def resistance_from_constants(troll, tfric, shear_k, spin, yaw, eps):
    """Signed ``(tau_roll, tau_turn)`` from :func:`load_constants` and the rates (compiled).

    Turning = min(shear, friction), with shear = shear_k |yaw| / |spin|; the division is only
    formed when the shear value is below the friction value, so phi_dot -> 0 gives the
    friction value, finite.
    """
    ay = abs(yaw)
    aspin = abs(spin)
    num = shear_k * ay
    if num >= tfric * aspin:
        tturn = tfric
    else:
        tturn = num / aspin
    return -troll * smooth_sign(spin, eps), -tturn * smooth_sign(yaw, eps)


@ijit
def wheel_resistance(pp, i, fz, spin, yaw, eps):
    """Signed resistive torques ``(tau_roll, tau_turn)`` on wheel i, N m (compiled).

    ``tau_roll`` acts on the wheel's spin (opposes phi_dot), ``tau_turn`` about z on the pod
    (opposes theta_dot + beta_dot_i).
    """
    troll, tfric, shear_k = load_constants(pp[i, P_KX0], pp[i, P_KROLL], pp[i, P_KFRIC],
                                           pp[i, P_KSHEAR], fz)
    return resistance_from_constants(troll, tfric, shear_k, spin, yaw, eps)


@jit
def _tire_kernel(pp, vp, fz, spin, yaw, troll, tturn):
    nb, n = fz.shape
    eps = vp[V_EPS]
    for b in range(nb):
        for i in range(n):
            troll[b, i], tturn[b, i] = wheel_resistance(pp, i, fz[b, i], spin[b, i], yaw[b, i],
                                                        eps)


def tire_resistance(vehicle: Vehicle, F_z, phi_dot, yaw_rate):
    """Rolling and turning resistance torques of every wheel (Eq. 22-30, ERRATA).

    Parameters
    ----------
    vehicle : Vehicle
    F_z : array_like, shape (N,) or (B, N)
        Normal loads, N (<= 0 means unloaded: zero resistance).
    phi_dot : array_like, shape (N,) or (B, N)
        Wheel spin rates, rad/s.
    yaw_rate : array_like, shape (N,) or (B, N)
        Absolute wheel yaw rates theta_dot + beta_dot_i, rad/s.

    Returns
    -------
    tau_roll : ndarray, shape like ``F_z``
        Rolling-resistance torque on the wheel spin, N m; sign opposite to ``phi_dot``.
    tau_turn : ndarray, shape like ``F_z``
        Turning-resistance moment about z on the pod, N m; sign opposite to ``yaw_rate``.
        Its magnitude is min(shear Eq. 28, friction Eq. 30).
    """
    n = vehicle.n_pods
    fz = check_array("F_z", F_z, (n,))
    spin = check_array("phi_dot", phi_dot, (n,))
    yaw = check_array("yaw_rate", yaw_rate, (n,))
    shape = np.broadcast_shapes(fz.shape, spin.shape, yaw.shape)
    pp, vp = pack_vehicle(vehicle)
    args = [np.ascontiguousarray(np.broadcast_to(a, shape).reshape(-1, n)) for a in (fz, spin, yaw)]
    troll = np.empty_like(args[0])
    tturn = np.empty_like(args[0])
    _tire_kernel(pp, vp, *args, troll, tturn)
    return troll.reshape(shape), tturn.reshape(shape)


def turning_friction_limit(vehicle: Vehicle, F_z) -> np.ndarray:
    """Sliding turning friction (corrected Eq. 30) of every wheel, N m, shape like ``F_z``."""
    n = vehicle.n_pods
    fz = check_array("F_z", F_z, (n,))
    pp, _ = pack_vehicle(vehicle)
    fzc = np.maximum(fz, 0.0)
    return pp[:, P_KFRIC] * fzc * pp[:, P_KX0] * np.cbrt(fzc)
