"""Pod geometry: the one owner of headings, contact points and the constraint rows A(beta).

Conventions (docs/model.md, binding): pod i has its steering axis at s_i = L_i (cos a_i, sin a_i) in
the body frame; beta_i is counter-clockwise from the radial direction a_i. The heading
h_i = (cos(a_i + beta_i), sin(a_i + beta_i)) points from the steering axis to the wheel contact
point p_i = s_i + d_i h_i and is the rolling direction; n_i = z x h_i.

No-slip constraints of pod i (corrected Eq. 4; a positive phi_dot rolls the wheel along +h_i):

* rolling row:  h_i . v + omega (s_i x h_i)       - r_i phi_dot_i = 0   (s x h = L sin beta)
* lateral row:  n_i . v + omega (s_i . h_i + d_i) + d_i beta_dot_i = 0  (s . h = L cos beta)

Each row is the velocity of the wheel material at the contact point, projected on h_i or n_i.
Kinematics, odometry, dynamics, the contact model and wheel loads all call the helpers here;
nothing else writes these sin/cos terms, the rows' residual (:func:`row_residuals`) or the rows
of T (:func:`joint_rate_rows`). The scalar helpers are compiled (numba) so that the kernels
share them.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ._jit import ijit, jit
from ._pack import P_ALPHA, P_D, P_R, P_SX, P_SY, pack_vehicle
from .state import U_OMEGA, U_TWIST, U_VX, U_VY, u_beta_dot, u_phi_dot, u_size
from .vehicle import Vehicle


@ijit
def heading(alpha, beta):
    """Heading h = (cos(a + beta), sin(a + beta)) of one pod (compiled)."""
    ang = alpha + beta
    return math.cos(ang), math.sin(ang)


@ijit
def omega_coefficients(sx, sy, d, hx, hy):
    """Yaw-rate coefficients of the rolling and the lateral row of one pod (compiled).

    Returns ``(s x h, s . h + d)``: the omega columns of the rolling and the lateral constraint
    rows (corrected Eq. 4: L sin(beta) and L cos(beta) + d).
    """
    return sx * hy - sy * hx, sx * hx + sy * hy + d


@ijit
def contact_point(sx, sy, d, hx, hy):
    """Contact point p = s + d h in the body frame, m (compiled)."""
    return sx + d * hx, sy + d * hy


@ijit
def joint_rates(sx, sy, d, inv_d, inv_r, hx, hy, vx, vy, w):
    """Joint rates ``(beta_dot, phi_dot)`` of one pod that satisfy both rows (compiled).

    Corrected Eq. 6: phi_dot = (h . v + omega s x h) / r,
    beta_dot = -(n . v + omega (s . h + d)) / d; ``inv_d = 1 / d``, ``inv_r = 1 / r``
    (precomputed: a multiplication is several times cheaper than a division).
    """
    rw, lw = omega_coefficients(sx, sy, d, hx, hy)
    return -(-hy * vx + hx * vy + w * lw) * inv_d, (hx * vx + hy * vy + w * rw) * inv_r


@ijit
def row_residuals(sx, sy, d, r, hx, hy, vx, vy, w, bd, pd):
    """``(rolling, lateral)``: the pod's two rows of A u, m/s (corrected Eq. 4; compiled).

    The velocity of the wheel material at the contact point along +h and +n: zero for a
    rolling wheel, the slip velocity of a sliding one, the constraint residual otherwise.
    Every residual of the model (forward kinematics, the dynamics' stabilisation term, the
    contact model's slip) is this function.
    """
    rw, lw = omega_coefficients(sx, sy, d, hx, hy)
    return hx * vx + hy * vy + w * rw - r * pd, -hy * vx + hx * vy + w * lw + d * bd


@ijit
def joint_rate_rows(sx, sy, d, inv_d, inv_r, hx, hy):
    """The pod's two rows of T = d(joint rates)/d(body twist) (compiled).

    ``(b0, b1, b2, f0, f1, f2)`` with beta_dot = (b0, b1, b2) . (v_x, v_y, omega) and
    phi_dot = (f0, f1, f2) . (v_x, v_y, omega): the coefficients of :func:`joint_rates`
    (corrected Eq. 6), for code that needs T itself rather than the rates.
    """
    rw, lw = omega_coefficients(sx, sy, d, hx, hy)
    return hy * inv_d, -hx * inv_d, -lw * inv_d, hx * inv_r, hy * inv_r, rw * inv_r


@ijit
def row_rates(sx, sy, hx, hy, vx, vy, w, bd):
    """``(dA/dt u)`` of the rolling and the lateral row of one pod (compiled).

    With dh/dt = beta_dot n and dn/dt = -beta_dot h (body axes):
    d/dt(rolling row) u = beta_dot (n . v + omega s . h),
    d/dt(lateral row) u = -beta_dot (h . v + omega s x h).
    """
    nx = -hy
    ny = hx
    s_dot_h = sx * hx + sy * hy
    s_cross_h = sx * hy - sy * hx
    return bd * (nx * vx + ny * vy + w * s_dot_h), -bd * (hx * vx + hy * vy + w * s_cross_h)


@jit
def _frames_kernel(pp, beta, out):
    """Fill ``out[b, i] = (hx, hy, nx, ny, px, py, roll_w, lat_w)`` for beta (B, N)."""
    nb, n = beta.shape
    for b in range(nb):
        for i in range(n):
            sx = pp[i, P_SX]
            sy = pp[i, P_SY]
            d = pp[i, P_D]
            hx, hy = heading(pp[i, P_ALPHA], beta[b, i])
            px, py = contact_point(sx, sy, d, hx, hy)
            rw, lw = omega_coefficients(sx, sy, d, hx, hy)
            out[b, i, 0] = hx
            out[b, i, 1] = hy
            out[b, i, 2] = -hy
            out[b, i, 3] = hx
            out[b, i, 4] = px
            out[b, i, 5] = py
            out[b, i, 6] = rw
            out[b, i, 7] = lw


class PodFrames(NamedTuple):
    """Per-pod geometry at one steering configuration (arrays with beta's leading shape).

    Attributes
    ----------
    heading : ndarray, shape (..., N, 2)
        h_i in body axes.
    normal : ndarray, shape (..., N, 2)
        n_i = z x h_i.
    contact_m : ndarray, shape (..., N, 2)
        Contact points p_i = s_i + d_i h_i, m.
    roll_omega_m : ndarray, shape (..., N)
        s_i x h_i: omega coefficient of the rolling row, m.
    lat_omega_m : ndarray, shape (..., N)
        s_i . h_i + d_i: omega coefficient of the lateral row, m.
    """

    heading: np.ndarray
    normal: np.ndarray
    contact_m: np.ndarray
    roll_omega_m: np.ndarray
    lat_omega_m: np.ndarray


def check_array(name: str, value, shape_tail: tuple[int, ...], *, batch: bool = True):
    """Return ``value`` as a finite float64 array of shape ``(*lead, *shape_tail)``.

    ``lead`` may be ``()`` or ``(B,)`` if ``batch``. Raises ``ValueError`` naming ``name``.
    """
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a float array of shape (..., "
                         f"{', '.join(map(str, shape_tail))}), got {value!r}") from None
    k = len(shape_tail)
    ok = arr.shape[arr.ndim - k:] == shape_tail and (arr.ndim == k or (batch and arr.ndim == k + 1))
    if not ok:
        want = f"{shape_tail}" + (f" or (B, {', '.join(map(str, shape_tail))})" if batch else "")
        raise ValueError(f"{name} must have shape {want}, got {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} must be finite, got {arr!r}")
    return arr


def pod_frames(vehicle: Vehicle, beta) -> PodFrames:
    """Headings, normals, contact points and row coefficients at steering angles ``beta``.

    Parameters
    ----------
    vehicle : Vehicle
    beta : array_like, shape (N,) or (B, N)
        Steering angles, rad.

    Returns
    -------
    PodFrames
    """
    n = vehicle.n_pods
    beta = check_array("beta", beta, (n,))
    pp, _ = pack_vehicle(vehicle)
    b2 = np.ascontiguousarray(beta.reshape(-1, n))
    out = np.empty((b2.shape[0], n, 8))
    _frames_kernel(pp, b2, out)
    out = out.reshape(beta.shape + (8,))
    return PodFrames(out[..., 0:2], out[..., 2:4], out[..., 4:6], out[..., 6], out[..., 7])


def constraint_matrix(vehicle: Vehicle, beta) -> np.ndarray:
    """The constraint matrix A(beta), shape (2N, 3 + 2N), with ``A u = 0`` for rolling wheels.

    Rows ``0..N-1`` are the rolling rows of pods 1..N, rows ``N..2N-1`` the lateral rows; columns
    follow ``u = [v_x, v_y, omega, beta_dot_1..N, phi_dot_1..N]``. Each row maps ``u`` to the
    velocity (m/s) of the wheel material at the contact point, along h_i or n_i: so the
    generalised force of the ground forces (lambda_roll along h_i, lambda_lat along n_i) is
    ``A^T [lambda_roll; lambda_lat]``.

    Parameters
    ----------
    vehicle : Vehicle
    beta : array_like, shape (N,)
        Steering angles, rad.
    """
    n = vehicle.n_pods
    fr = pod_frames(vehicle, check_array("beta", beta, (n,), batch=False))
    pp, _ = pack_vehicle(vehicle)
    a = np.zeros((2 * n, u_size(n)))
    idx = np.arange(n)
    a[idx, U_VX] = fr.heading[:, 0]
    a[idx, U_VY] = fr.heading[:, 1]
    a[idx, U_OMEGA] = fr.roll_omega_m
    a[idx, u_phi_dot(n).start + idx] = -pp[:, P_R]
    a[n + idx, U_VX] = fr.normal[:, 0]
    a[n + idx, U_VY] = fr.normal[:, 1]
    a[n + idx, U_OMEGA] = fr.lat_omega_m
    a[n + idx, u_beta_dot(n).start + idx] = pp[:, P_D]
    return a


def constraint_matrix_rate(vehicle: Vehicle, beta, u) -> np.ndarray:
    """dA/dt u, shape (2N,): the velocity-product term of the acceleration constraint.

    Parameters
    ----------
    vehicle : Vehicle
    beta : array_like, shape (N,)
        Steering angles, rad.
    u : array_like, shape (3 + 2N,)
        Generalised velocities.
    """
    n = vehicle.n_pods
    beta = check_array("beta", beta, (n,), batch=False)
    u = check_array("u", u, (u_size(n),), batch=False)
    pp, _ = pack_vehicle(vehicle)
    beta_dot = u[u_beta_dot(n)]
    out = np.empty(2 * n)
    for i in range(n):
        hx, hy = heading(pp[i, P_ALPHA], beta[i])
        out[i], out[n + i] = row_rates(pp[i, P_SX], pp[i, P_SY], hx, hy, u[U_VX], u[U_VY],
                                       u[U_OMEGA], beta_dot[i])
    return out


def joint_rate_matrix(vehicle: Vehicle, beta) -> np.ndarray:
    """T(beta), shape (3 + 2N, 3): u = T zeta_dot satisfies A u = 0 (corrected Eq. 6).

    ``T = [I_3; -Pi^-1 Gamma]`` with Pi = diag(d_i) on beta_dot and diag(-r_i) on phi_dot.
    """
    n = vehicle.n_pods
    a = constraint_matrix(vehicle, beta)
    pp, _ = pack_vehicle(vehicle)
    t = np.zeros((u_size(n), 3))
    t[U_TWIST] = np.eye(3)
    # lateral rows: d beta_dot = -(lateral row . zeta_dot); rolling rows: r phi_dot = rolling .
    t[u_beta_dot(n)] = -a[n:, U_TWIST] / pp[:, P_D, None]
    t[u_phi_dot(n)] = a[:n, U_TWIST] / pp[:, P_R, None]
    return t
