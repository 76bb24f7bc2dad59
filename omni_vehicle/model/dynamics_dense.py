"""Dense reference of the constrained dynamics: M(beta), h(beta, u), Q and the corrected Eq. 20.

The bodies and their Jacobians J_k(beta) are those of :mod:`.dynamics` (chassis, payload, pods,
wheel spins): M = sum m_k J_k^T J_k + sum I_k w_k w_k^T, h = sum m_k J_k^T (dJ_k/dt u + omega
z x V_k). :func:`saddle_point_system` assembles the dense saddle-point system of the corrected
Eq. 20 (ERRATA row layout) and :func:`solve_dynamics_dense` solves it: the reference the fast
solvers of :mod:`.dynamics` are tested against. Also the input checks both modules share.
"""

from __future__ import annotations

import numpy as np

from ._pack import (
    P_ALPHA,
    P_C,
    P_ISPIN,
    P_IYAW,
    P_M,
    P_SX,
    P_SY,
    V_ICH,
    V_IPAY,
    V_MCH,
    V_MPAY,
    V_XC,
    V_YC,
    pack_vehicle,
)
from .geometry import check_array, constraint_matrix, constraint_matrix_rate, heading
from .state import U_OMEGA, U_TWIST, U_VX, U_VY, u_beta_dot, u_phi_dot, u_size
from .vehicle import Vehicle


def _check_inputs(vehicle, beta, u, tau_steer, tau_wheel, wrench_body, tau_roll, tau_turn):
    n = vehicle.n_pods
    beta = check_array("beta", beta, (n,), batch=False)
    u = check_array("u", u, (u_size(n),), batch=False)
    ts = check_array("tau_steer", tau_steer, (n,), batch=False)
    tw = check_array("tau_wheel", tau_wheel, (n,), batch=False)
    wr = check_array("wrench_body", wrench_body, (3,), batch=False)
    tr = np.zeros(n) if tau_roll is None else check_array("tau_roll", tau_roll, (n,), batch=False)
    tt = np.zeros(n) if tau_turn is None else check_array("tau_turn", tau_turn, (n,), batch=False)
    return beta, u, ts, tw, wr, tr, tt


def _check_finite_result(*arrays) -> None:
    """Never hand back NaN/inf silently (finite inputs so large that the solve overflowed)."""
    for a in arrays:
        if not np.all(np.isfinite(a)):
            raise FloatingPointError("dynamics solve overflowed: inputs too large")


def generalized_forces(vehicle: Vehicle, tau_steer, tau_wheel, wrench_body, tau_roll=None,
                       tau_turn=None) -> np.ndarray:
    """Q, shape (3 + 2N,): motor torques, external wrench and tire resistances.

    The turning moment of tire i (about z, on the pod) does work on the pod's absolute yaw rate
    omega + beta_dot_i, so it enters the omega row and the beta_dot_i row.
    """
    n = vehicle.n_pods
    _, _, ts, tw, wr, tr, tt = _check_inputs(vehicle, np.zeros(n), np.zeros(u_size(n)),
                                             tau_steer, tau_wheel, wrench_body, tau_roll,
                                             tau_turn)
    q = np.empty(u_size(n))
    q[U_VX] = wr[0]
    q[U_VY] = wr[1]
    q[U_OMEGA] = wr[2] + tt.sum()
    q[u_beta_dot(n)] = ts + tt
    q[u_phi_dot(n)] = tw + tr
    return q


def _body_jacobians(vehicle: Vehicle, beta: np.ndarray, u: np.ndarray):
    """Yield (mass, J (2, 3+2N), b (2,), yaw_inertia, w (3+2N,)) for every rigid body."""
    n = vehicle.n_pods
    pp, vp = pack_vehicle(vehicle)
    size = u_size(n)
    vx, vy, w = u[U_TWIST]
    zxv = np.array([-vy, vx])
    e_w = np.zeros(size)
    e_w[U_OMEGA] = 1.0
    # chassis
    j = np.zeros((2, size))
    j[0, U_VX] = j[1, U_VY] = 1.0
    yield vp[V_MCH], j, w * zxv, vp[V_ICH], e_w
    # payload
    xc, yc = vp[V_XC], vp[V_YC]
    j = np.zeros((2, size))
    j[0, U_VX] = j[1, U_VY] = 1.0
    j[0, U_OMEGA], j[1, U_OMEGA] = -yc, xc
    yield vp[V_MPAY], j, w * zxv - w * w * np.array([xc, yc]), vp[V_IPAY], e_w
    for i in range(n):
        hx, hy = heading(pp[i, P_ALPHA], beta[i])
        h = np.array([hx, hy])
        nrm = np.array([-hy, hx])
        c = pp[i, P_C]
        q = pp[i, [P_SX, P_SY]] + c * h
        bd = u[u_beta_dot(n).start + i]
        j = np.zeros((2, size))
        j[0, U_VX] = j[1, U_VY] = 1.0
        j[0, U_OMEGA], j[1, U_OMEGA] = -q[1], q[0]
        j[:, u_beta_dot(n).start + i] = c * nrm
        # dJ/dt u = -c beta_dot (omega + beta_dot) h; omega z x V = omega z x v - omega^2 q
        # - omega c beta_dot h.
        b = w * zxv - w * w * q - c * bd * (2.0 * w + bd) * h
        wy = e_w.copy()
        wy[u_beta_dot(n).start + i] = 1.0
        yield pp[i, P_M], j, b, pp[i, P_IYAW], wy
        # wheel spin (a "body" with no translating mass of its own)
        ws = np.zeros(size)
        ws[u_phi_dot(n).start + i] = 1.0
        yield 0.0, np.zeros((2, size)), np.zeros(2), pp[i, P_ISPIN], ws


def mass_matrix(vehicle: Vehicle, beta) -> np.ndarray:
    """M(beta), shape (3 + 2N, 3 + 2N), symmetric positive definite (dense)."""
    n = vehicle.n_pods
    beta = check_array("beta", beta, (n,), batch=False)
    size = u_size(n)
    m = np.zeros((size, size))
    for mass, j, _, inertia, wv in _body_jacobians(vehicle, beta, np.zeros(size)):
        m += mass * j.T @ j + inertia * np.outer(wv, wv)
    return m


def velocity_terms(vehicle: Vehicle, beta, u) -> np.ndarray:
    """h(beta, u), shape (3 + 2N,): centripetal, Coriolis and rotating-frame terms (dense)."""
    n = vehicle.n_pods
    beta = check_array("beta", beta, (n,), batch=False)
    u = check_array("u", u, (u_size(n),), batch=False)
    h = np.zeros(u_size(n))
    for mass, j, b, _, _ in _body_jacobians(vehicle, beta, u):
        h += mass * j.T @ b
    return h


def kinetic_energy(vehicle: Vehicle, beta, u) -> float:
    """T = u^T M(beta) u / 2, J."""
    n = vehicle.n_pods
    u = check_array("u", u, (u_size(n),), batch=False)
    return 0.5 * float(u @ mass_matrix(vehicle, beta) @ u)


def saddle_point_system(vehicle: Vehicle, beta, u, tau_steer, tau_wheel, wrench_body, *,
                        tau_roll=None, tau_turn=None, baumgarte_per_s: float = 0.0):
    """The corrected Eq. 20 as a dense matrix and right-hand side.

    Unknowns ``[zeta_ddot (3), beta_ddot (N), phi_ddot (N), lambda_lat (N), lambda_roll (N)]``
    (lambda_beta = lateral, lambda_phi = rolling, as in the paper); block rows (ERRATA)
    ``[M_zeta, M_zb, 0, -C_1^T, -J_1^T]; [M_zb^T, M_beta, 0, -C_2^T, 0];
    [0, 0, I_phi, 0, -J_2^T]; [C_1, C_2, 0, 0, 0]; [J_1, 0, J_2, 0, 0]``.

    Returns
    -------
    K : ndarray, shape (3 + 4N, 3 + 4N)
    rhs : ndarray, shape (3 + 4N,)
    """
    n = vehicle.n_pods
    beta, u, ts, tw, wr, tr, tt = _check_inputs(vehicle, beta, u, tau_steer, tau_wheel,
                                                wrench_body, tau_roll, tau_turn)
    m = mass_matrix(vehicle, beta)
    h = velocity_terms(vehicle, beta, u)
    q = generalized_forces(vehicle, ts, tw, wr, tr, tt)
    a = constraint_matrix(vehicle, beta)  # rows: rolling 1..N (J), lateral 1..N (C)
    adot_u = constraint_matrix_rate(vehicle, beta, u)
    # Reorder constraint rows to the paper's [C (lateral); J (rolling)].
    order = np.r_[n:2 * n, 0:n]
    a = a[order]
    adot_u = adot_u[order]
    size = u_size(n)
    k = np.zeros((size + 2 * n, size + 2 * n))
    k[:size, :size] = m
    k[:size, size:] = -a.T
    k[size:, :size] = a
    rhs = np.concatenate([q - h, -adot_u - float(baumgarte_per_s) * (a @ u)])
    return k, rhs


def solve_dynamics_dense(vehicle: Vehicle, beta, u, tau_steer, tau_wheel, wrench_body, *,
                         tau_roll=None, tau_turn=None, baumgarte_per_s: float = 0.0):
    """Reference solve of the dense saddle-point system (:func:`saddle_point_system`).

    Same parameters and returns as :func:`solve_dynamics`.
    """
    n = vehicle.n_pods
    k, rhs = saddle_point_system(vehicle, beta, u, tau_steer, tau_wheel, wrench_body,
                                 tau_roll=tau_roll, tau_turn=tau_turn,
                                 baumgarte_per_s=baumgarte_per_s)
    x = np.linalg.solve(k, rhs)
    _check_finite_result(x)
    size = u_size(n)
    return x[:size], x[size + n:size + 2 * n], x[size:size + n]
