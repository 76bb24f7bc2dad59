"""Inverse and forward kinematics of the pods (corrected Eq. 4-6).

Inverse kinematics solves each pod's two no-slip rows (``geometry``) for its joint rates:
phi_dot_i = (h_i . v + omega s_i x h_i) / r_i and
beta_dot_i = -(n_i . v + omega (s_i . h_i + d_i)) / d_i (Eq. 6 with the sign of the ERRATA).
Forward kinematics is the least-squares body twist that best explains measured joint rates
(2N rows, 3 unknowns); its residual says how much the pods disagree.
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import ijit, jit
from ._linalg import solve3
from ._pack import P_ALPHA, P_D, P_INVD, P_INVR, P_R, P_SX, P_SY, pack_vehicle
from .geometry import check_array, heading, joint_rates, omega_coefficients, row_residuals
from .vehicle import Vehicle


@ijit
def _ik_pods(pp, vx, vy, w, beta, beta_dot, phi_dot):
    """Joint rates of every pod for one twist: (N,) beta in, (N,) rates written (Eq. 6)."""
    for i in range(beta.shape[0]):
        hx, hy = heading(pp[i, P_ALPHA], beta[i])
        beta_dot[i], phi_dot[i] = joint_rates(pp[i, P_SX], pp[i, P_SY], pp[i, P_D],
                                              pp[i, P_INVD], pp[i, P_INVR], hx, hy, vx, vy, w)


@jit
def _ik_kernel(pp, twist, beta, beta_dot, phi_dot):
    for b in range(beta.shape[0]):
        _ik_pods(pp, twist[b, 0], twist[b, 1], twist[b, 2], beta[b], beta_dot[b], phi_dot[b])


@jit
def _fk_kernel(pp, beta, beta_dot, phi_dot, twist, residual):
    nb, n = beta.shape
    for b in range(nb):
        # Normal equations G^T G z = G^T y of the 2N rows (rolling: [h, s x h] z = r phi_dot;
        # lateral: [n, s . h + d] z = -d beta_dot).
        g00 = g01 = g02 = g11 = g12 = g22 = 0.0
        y0 = y1 = y2 = 0.0
        for i in range(n):
            hx, hy = heading(pp[i, P_ALPHA], beta[b, i])
            rw, lw = omega_coefficients(pp[i, P_SX], pp[i, P_SY], pp[i, P_D], hx, hy)
            yr = pp[i, P_R] * phi_dot[b, i]
            yl = -pp[i, P_D] * beta_dot[b, i]
            nx = -hy
            ny = hx
            g00 += hx * hx + nx * nx
            g01 += hx * hy + nx * ny
            g02 += hx * rw + nx * lw
            g11 += hy * hy + ny * ny
            g12 += hy * rw + ny * lw
            g22 += rw * rw + lw * lw
            y0 += hx * yr + nx * yl
            y1 += hy * yr + ny * yl
            y2 += rw * yr + lw * yl
        z0, z1, z2, _ = solve3(g00, g01, g02, g01, g11, g12, g02, g12, g22, y0, y1, y2)
        twist[b, 0] = z0
        twist[b, 1] = z1
        twist[b, 2] = z2
        res = 0.0
        for i in range(n):
            hx, hy = heading(pp[i, P_ALPHA], beta[b, i])
            er, el = row_residuals(pp[i, P_SX], pp[i, P_SY], pp[i, P_D], pp[i, P_R], hx, hy,
                                   z0, z1, z2, beta_dot[b, i], phi_dot[b, i])
            res = max(res, abs(er), abs(el))
        residual[b] = res


def _broadcast_batch(arrays: dict[str, np.ndarray], tails: dict[str, int]):
    """Broadcast (k,) / (B, k) arrays to a common (B, k); returns (arrays2d, batched)."""
    batched = any(a.ndim == 2 for a in arrays.values())
    nb = max((a.shape[0] for a in arrays.values() if a.ndim == 2), default=1)
    out = {}
    for name, a in arrays.items():
        if a.ndim == 2 and a.shape[0] != nb:
            raise ValueError(f"{name} has batch size {a.shape[0]}, expected {nb}")
        out[name] = np.ascontiguousarray(np.broadcast_to(a, (nb, tails[name])))
    return out, batched


def inverse_kinematics(vehicle: Vehicle, twist_body, beta):
    """Joint rates that realise a body twist without slip (corrected Eq. 4-6).

    Parameters
    ----------
    vehicle : Vehicle
    twist_body : array_like, shape (3,) or (B, 3)
        (v_x, v_y, omega): velocity of O in body axes (m/s) and yaw rate (rad/s).
    beta : array_like, shape (N,) or (B, N)
        Current steering angles, rad.

    Returns
    -------
    beta_dot : ndarray, shape (N,) or (B, N)
        Steering rates, rad/s.
    phi_dot : ndarray, shape (N,) or (B, N)
        Wheel rates, rad/s (positive rolls the wheel along +h_i).
    """
    n = vehicle.n_pods
    twist = check_array("twist_body", twist_body, (3,))
    beta = check_array("beta", beta, (n,))
    a, batched = _broadcast_batch({"twist_body": twist, "beta": beta},
                                  {"twist_body": 3, "beta": n})
    pp, _ = pack_vehicle(vehicle)
    nb = a["beta"].shape[0]
    bd = np.empty((nb, n))
    fd = np.empty((nb, n))
    _ik_kernel(pp, a["twist_body"], a["beta"], bd, fd)
    if not batched:
        return bd[0], fd[0]
    return bd, fd


@jit
def _ik_one_kernel(pp, twist, beta, beta_dot, phi_dot):
    """One (3,) twist and (N,) beta; returns False (outputs undefined) if an input is not finite."""
    ok = math.isfinite(twist[0]) and math.isfinite(twist[1]) and math.isfinite(twist[2])
    for i in range(beta.shape[0]):
        ok = ok and math.isfinite(beta[i])
    _ik_pods(pp, twist[0], twist[1], twist[2], beta, beta_dot, phi_dot)
    return ok


class InverseKinematics:
    """:func:`inverse_kinematics` bound to one vehicle, for a control loop's single twist.

    Same rows and the same numbers (corrected Eq. 4-6), without the batch broadcasting and
    the per-call packing of the vehicle, so a call costs about a microsecond instead of tens:
    what a controller at hundreds of hertz, or a simulation far faster than real time, wants.

    Parameters
    ----------
    vehicle : Vehicle

    Examples
    --------
    >>> ik = InverseKinematics(vehicle)
    >>> beta_dot, phi_dot = ik([0.4, 0.0, 0.0], beta)   # doctest: +SKIP
    """

    def __init__(self, vehicle: Vehicle):
        self.vehicle = vehicle
        self.n_pods = vehicle.n_pods
        self._pp, _ = pack_vehicle(vehicle)
        self(np.zeros(3), np.zeros(self.n_pods))  # compile (or load from the cache) now

    @property
    def packed_pods(self) -> np.ndarray:
        """The vehicle's packed pod table, as the compiled kernels read it (read-only use)."""
        return self._pp

    def __call__(self, twist_body, beta) -> tuple[np.ndarray, np.ndarray]:
        """``(beta_dot (N,), phi_dot (N,))`` for a (3,) body twist at (N,) steering angles.

        Raises
        ------
        ValueError
            Wrong shapes or non-finite values (naming which).
        """
        twist = np.asarray(twist_body, dtype=np.float64)
        beta = np.asarray(beta, dtype=np.float64)
        n = self.n_pods
        if twist.shape != (3,) or beta.shape != (n,):
            raise ValueError(f"twist_body must have shape (3,) and beta ({n},), got "
                             f"{twist.shape} and {beta.shape}")
        beta_dot = np.empty(n)
        phi_dot = np.empty(n)
        if not _ik_one_kernel(self._pp, twist, beta, beta_dot, phi_dot):
            raise ValueError(f"twist_body and beta must be finite, got {twist!r} and {beta!r}")
        return beta_dot, phi_dot


def forward_kinematics(vehicle: Vehicle, beta, beta_dot, phi_dot):
    """Least-squares body twist from joint rates (odometry).

    Parameters
    ----------
    vehicle : Vehicle
    beta, beta_dot, phi_dot : array_like, shape (N,) or (B, N)
        Steering angles (rad), steering rates (rad/s), wheel rates (rad/s).

    Returns
    -------
    twist_body : ndarray, shape (3,) or (B, 3)
        (v_x, v_y, omega) minimising the 2-norm of the 2N no-slip rows.
    residual_mps : float or ndarray, shape (B,)
        Largest remaining row, m/s: the worst slip speed (rolling or lateral) any wheel would
        need for the measured rates; 0 for consistent rates.
    """
    n = vehicle.n_pods
    arrays = {
        "beta": check_array("beta", beta, (n,)),
        "beta_dot": check_array("beta_dot", beta_dot, (n,)),
        "phi_dot": check_array("phi_dot", phi_dot, (n,)),
    }
    a, batched = _broadcast_batch(arrays, dict.fromkeys(arrays, n))
    pp, _ = pack_vehicle(vehicle)
    nb = a["beta"].shape[0]
    twist = np.empty((nb, 3))
    res = np.empty(nb)
    _fk_kernel(pp, a["beta"], a["beta_dot"], a["phi_dot"], twist, res)
    if not batched:
        return twist[0], float(res[0])
    return twist, res
