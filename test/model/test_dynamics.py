"""Constrained dynamics: fast solve == dense Eq. 20, and the multipliers obey Newton-Euler."""

from __future__ import annotations

import math

import numpy as np
import pytest
from model_cases import random_state

from omni_vehicle.model import (
    Vehicle,
    constraint_matrix,
    mass_matrix,
    solve_dynamics,
    solve_dynamics_dense,
)
from omni_vehicle.model.dynamics import reduced_dynamics
from omni_vehicle.model.dynamics_dense import saddle_point_system


def random_inputs(vehicle, rng):
    n = vehicle.n_pods
    return dict(
        tau_steer=rng.normal(size=n) * 200.0,
        tau_wheel=rng.normal(size=n) * 500.0,
        wrench_body=rng.normal(size=3) * np.array([2000.0, 2000.0, 1000.0]),
        tau_roll=rng.normal(size=n) * 10.0,
        tau_turn=rng.normal(size=n) * 100.0,
    )


def rel_err(a, b):
    return np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300)


@pytest.mark.parametrize("seed", range(6))
def test_fast_solve_equals_dense_saddle_point(vehicle, seed):
    rng = np.random.default_rng(seed)
    beta, u = random_state(vehicle, rng, consistent=seed % 2 == 0)
    kw = random_inputs(vehicle, rng)
    kappa = 0.0 if seed % 2 == 0 else 7.0
    fast = solve_dynamics(vehicle, beta, u, baumgarte_per_s=kappa, **kw)
    dense = solve_dynamics_dense(vehicle, beta, u, baumgarte_per_s=kappa, **kw)
    for f, d in zip(fast, dense, strict=True):
        assert rel_err(f, d) <= 1e-9


@pytest.mark.parametrize("seed", range(4))
def test_twist_space_solve_equals_dense_saddle_point(vehicle, seed):
    """The simulator's per-stage solve (joint rates from the twist) against the dense Eq. 20."""
    rng = np.random.default_rng(20 + seed)
    beta, u = random_state(vehicle, rng)
    kw = random_inputs(vehicle, rng)
    zdd, lam_roll, lam_lat = reduced_dynamics(vehicle, beta, u[:3], **kw)
    u_dot, lr, ll = solve_dynamics_dense(vehicle, beta, u, **kw)
    assert rel_err(zdd, u_dot[:3]) <= 1e-9
    assert rel_err(lam_roll, lr) <= 1e-9
    assert rel_err(lam_lat, ll) <= 1e-9


def test_saddle_point_matrix_is_nonsingular_and_symmetric_blocks(vehicle):
    rng = np.random.default_rng(1)
    beta, u = random_state(vehicle, rng)
    n = vehicle.n_pods
    k, _ = saddle_point_system(vehicle, beta, u, np.zeros(n), np.zeros(n), np.zeros(3))
    m = mass_matrix(vehicle, beta)
    np.testing.assert_allclose(m, m.T, atol=1e-9)
    assert np.linalg.eigvalsh(m).min() > 0
    assert np.linalg.cond(k) < 1e12


def rot(theta):
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s], [s, c]])


def cross(a, b):
    return a[0] * b[1] - a[1] * b[0]


@pytest.mark.parametrize("seed", range(4))
def test_multipliers_satisfy_newton_euler_on_every_free_body(vehicle, seed):
    """Free-body equations written from raw positions, accelerations by finite differences."""
    rng = np.random.default_rng(40 + seed)
    n = vehicle.n_pods
    beta0, u = random_state(vehicle, rng)
    kw = random_inputs(vehicle, rng)
    u_dot, lam_roll, lam_lat = solve_dynamics(vehicle, beta0, u, **kw)
    theta0 = rng.uniform(-math.pi, math.pi)
    v, w = u[0:2], u[2]
    v_dot, w_dot = u_dot[0:2], u_dot[2]
    bd, bdd, pdd = u[3:3 + n], u_dot[3:3 + n], u_dot[3 + n:]

    def theta(t):
        return theta0 + w * t + 0.5 * w_dot * t * t

    def beta(t):
        return beta0 + bd * t + 0.5 * bdd * t * t

    def vel_origin(t):  # world velocity of O
        return rot(theta(t)) @ (v + v_dot * t)

    def rel_pos(t, body_point):  # world offset of a point from O
        return rot(theta(t)) @ body_point(beta(t))

    h_fd = 1e-4

    def accel(body_point):
        a_o = (vel_origin(h_fd) - vel_origin(-h_fd)) / (2 * h_fd)
        r = [rel_pos(t, body_point) for t in (-h_fd, 0.0, h_fd)]
        return a_o + (r[0] - 2 * r[1] + r[2]) / h_fd**2

    def heading_body(p, b):
        a = math.atan2(p.position_m[1], p.position_m[0])
        return np.array([math.cos(a + b), math.sin(a + b)])

    rmat = rot(theta0)
    total_r = np.zeros(2)
    moment_r = 0.0
    for i, p in enumerate(vehicle.pods):
        s = np.array(p.position_m)
        h = heading_body(p, beta0[i])
        nrm = np.array([-h[1], h[0]])
        a_q = accel(lambda b, p=p, s=s, i=i: s + p.com_offset_m * heading_body(p, b[i]))
        ground = rmat @ (lam_roll[i] * h + lam_lat[i] * nrm)
        reaction = p.mass_kg * a_q - ground  # chassis on pod, at the steering axis
        q_w = rmat @ (s + p.com_offset_m * h)
        p_w = rmat @ (s + p.offset_m * h)
        s_w = rmat @ s
        yaw_lhs = p.yaw_inertia_kgm2 * (w_dot + bdd[i])
        yaw_rhs = (kw["tau_steer"][i] + kw["tau_turn"][i] + cross(p_w - q_w, ground)
                   + cross(s_w - q_w, reaction))
        scale = p.yaw_inertia_kgm2 * abs(w_dot + bdd[i]) + abs(kw["tau_steer"][i]) + 100.0
        assert abs(yaw_lhs - yaw_rhs) <= 1e-6 * scale
        spin_lhs = p.spin_inertia_kgm2 * pdd[i]
        spin_rhs = kw["tau_wheel"][i] + kw["tau_roll"][i] - p.wheel_radius_m * lam_roll[i]
        assert abs(spin_lhs - spin_rhs) <= 1e-9 * (abs(kw["tau_wheel"][i]) + 1.0)
        total_r += reaction
        moment_r += cross(s_w, reaction)
    # Chassis (CoM at O) + payload (CoM at c): the reactions act on them with opposite sign.
    c = np.array(vehicle.payload_com_m)
    a_o = accel(lambda b: np.zeros(2))
    a_c = accel(lambda b: c)
    f_ext = rmat @ kw["wrench_body"][0:2]
    lhs = vehicle.chassis_mass_kg * a_o + vehicle.payload_mass_kg * a_c
    rhs = f_ext - total_r
    scale = np.max(np.abs(f_ext)) + np.max(np.abs(total_r)) + 1.0
    np.testing.assert_allclose(lhs, rhs, atol=1e-6 * scale)
    c_w = rmat @ c
    yaw_lhs = ((vehicle.chassis_yaw_inertia_kgm2 + vehicle.payload_yaw_inertia_kgm2) * w_dot
               + cross(c_w, vehicle.payload_mass_kg * a_c))
    yaw_rhs = kw["wrench_body"][2] - kw["tau_steer"].sum() - moment_r
    assert abs(yaw_lhs - yaw_rhs) <= 1e-6 * (abs(yaw_rhs) + abs(moment_r) + 1.0)


def test_acceleration_keeps_contact_velocity_zero(vehicle):
    # d/dt (A u) = 0: advance (beta, u) by a tiny time with the solved u_dot.
    rng = np.random.default_rng(9)
    n = vehicle.n_pods
    beta, u = random_state(vehicle, rng)
    u_dot, _, _ = solve_dynamics(vehicle, beta, u, **random_inputs(vehicle, rng))
    dt = 1e-6
    b1 = beta + dt * u[3:3 + n]
    u1 = u + dt * u_dot
    b0 = beta - dt * u[3:3 + n]
    u0 = u - dt * u_dot
    rate = (constraint_matrix(vehicle, b1) @ u1 - constraint_matrix(vehicle, b0) @ u0) / (2 * dt)
    np.testing.assert_allclose(rate, 0.0, atol=1e-6)


def test_pure_push_accelerates_like_one_rigid_mass():
    # All wheels forward, push forward: a = F / (m + wheel spin inertia / r^2 per wheel).
    v = Vehicle.default()
    beta = np.array([-p.angle_rad for p in v.pods])
    f = 1000.0
    u_dot, lam_roll, lam_lat = solve_dynamics(v, beta, np.zeros(11), np.zeros(4), np.zeros(4),
                                              [f, 0.0, 0.0])
    m_eff = v.total_mass_kg + 4 * 0.6 / 0.2032**2
    assert u_dot[0] == pytest.approx(f / m_eff, rel=1e-12)
    np.testing.assert_allclose(u_dot[1:3], 0.0, atol=1e-12)
    # The ground must spin up each wheel: lambda_roll r = -I_spin phi_ddot (force backwards).
    np.testing.assert_allclose(lam_roll, -0.6 * (f / m_eff / 0.2032) / 0.2032, rtol=1e-12)
    np.testing.assert_allclose(lam_lat, 0.0, atol=1e-9)


def test_bad_input_names_argument():
    v = Vehicle.default()
    z = np.zeros(4)
    with pytest.raises(ValueError, match="u must have shape"):
        solve_dynamics(v, z, np.zeros(10), z, z, np.zeros(3))
    with pytest.raises(ValueError, match="wrench_body"):
        solve_dynamics(v, z, np.zeros(11), z, z, [0.0, np.nan, 0.0])
    with pytest.raises(ValueError, match="tau_steer"):
        solve_dynamics(v, z, np.zeros(11), np.ones(5), z, np.zeros(3))
