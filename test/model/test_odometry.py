"""Wheel odometry (omni_vehicle.model.odometry): analytic motions, the exact arc, bad input and
the covariance from the least-squares residual. Joint rates come from inverse kinematics (the
no-slip rows), so the pods agree exactly unless a test perturbs them."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from omni_vehicle.model import Vehicle, constraint_matrix, inverse_kinematics
from omni_vehicle.model.odometry import DEFAULT_ROW_NOISE_MPS, WheelOdometry, arc_displacement


def _beta(vehicle: Vehicle, seed: int = 3) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-2.5, 2.5, vehicle.n_pods)


def _drive(odo: WheelOdometry, vehicle, twist, dts, beta=None):
    """Feed the joint rates that realise ``twist`` (at fixed steering angles) for each dt."""
    beta = _beta(vehicle) if beta is None else beta
    beta_dot, phi_dot = inverse_kinematics(vehicle, np.asarray(twist, float), beta)
    for dt in dts:
        odo.update(beta, beta_dot, phi_dot, dt)
    return beta, beta_dot, phi_dot


def test_pure_x_drives_a_straight_line_along_the_heading(vehicle):
    odo = WheelOdometry(vehicle, pose_world=(1.0, -2.0, 0.5))
    _drive(odo, vehicle, (0.4, 0.0, 0.0), [0.01] * 250)
    # 0.4 m/s for 2.5 s along a heading of 0.5 rad
    np.testing.assert_allclose(odo.pose_world,
                               [1.0 + 1.0 * math.cos(0.5), -2.0 + 1.0 * math.sin(0.5), 0.5],
                               atol=1e-12)
    np.testing.assert_allclose(odo.twist_body, [0.4, 0.0, 0.0], atol=1e-12)
    assert odo.residual_mps < 1e-12 and odo.updates == 250


def test_pure_y_strafes_left_of_the_heading(vehicle):
    odo = WheelOdometry(vehicle)
    _drive(odo, vehicle, (0.0, -0.3, 0.0), [0.02] * 100)
    np.testing.assert_allclose(odo.pose_world, [0.0, -0.6, 0.0], atol=1e-12)


def test_pure_rotation_turns_in_place(vehicle):
    odo = WheelOdometry(vehicle, pose_world=(0.5, 0.5, 0.0))
    _drive(odo, vehicle, (0.0, 0.0, 0.25), [0.01] * 400)
    np.testing.assert_allclose(odo.pose_world, [0.5, 0.5, 1.0], atol=1e-12)


@pytest.mark.parametrize("seed", [0, 1])
def test_constant_twist_gives_the_exact_circle_whatever_the_steps(vehicle, seed):
    rng = np.random.default_rng(seed)
    vx, vy, w = 0.35, -0.12, 0.4
    x0, y0, th0 = 2.0, -1.0, 0.7
    dts = rng.uniform(0.001, 0.3, 60)  # irregular stamps, some long: exact integration
    odo = WheelOdometry(vehicle, pose_world=(x0, y0, th0))
    beta = _beta(vehicle, seed)
    beta_dot, phi_dot = inverse_kinematics(vehicle, np.array([vx, vy, w]), beta)
    t, poses = 0.0, []
    for dt in dts:
        odo.update(beta, beta_dot, phi_dot, dt)
        t += dt
        poses.append(odo.pose_world.copy())
    # Closed form of X' = vx cos(theta) - vy sin(theta), Y' = vx sin(theta) + vy cos(theta),
    # theta = th0 + w t:
    th = th0 + w * t
    x = x0 + (vx * (math.sin(th) - math.sin(th0)) + vy * (math.cos(th) - math.cos(th0))) / w
    y = y0 + (-vx * (math.cos(th) - math.cos(th0)) + vy * (math.sin(th) - math.sin(th0))) / w
    np.testing.assert_allclose(odo.pose_world, [x, y, th], atol=1e-11)
    # Every sample lies on the circle of radius |v| / |w| around the centre
    # c = p0 + R(th0) (-vy, vx) / w.
    cx = x0 + (-vy * math.cos(th0) - vx * math.sin(th0)) / w
    cy = y0 + (-vy * math.sin(th0) + vx * math.cos(th0)) / w
    radius = np.hypot(*(np.array(poses)[:, :2] - (cx, cy)).T)
    np.testing.assert_allclose(radius, math.hypot(vx, vy) / abs(w), atol=1e-11)


def test_a_yaw_rate_ramp_integrates_exactly_with_the_mean_of_the_interval_ends(vehicle):
    # omega(t) = a t sampled every dt: the mean of the ends is the interval's mean rate, so
    # theta(T) = a T^2 / 2 exactly (holding the newest sample alone would give a T (T + dt) / 2)
    a, dt, k = 0.05, 0.02, 200
    beta = _beta(vehicle)
    odo = WheelOdometry(vehicle)
    odo.start(beta, *inverse_kinematics(vehicle, np.zeros(3), beta))
    for j in range(1, k + 1):
        odo.update(beta, *inverse_kinematics(vehicle, np.array([0.0, 0.0, a * j * dt]), beta),
                   dt)
    np.testing.assert_allclose(odo.pose_world, [0.0, 0.0, a * (k * dt) ** 2 / 2], atol=1e-12)


def test_arc_step_is_smooth_through_zero_yaw_rate():
    # the exact arc at omega -> 0 tends to the straight line (no branch, no 0/0)
    straight = arc_displacement((0.0, 0.0, 0.3), (1.0, 0.5, 0.0), 2.0)
    tiny = arc_displacement((0.0, 0.0, 0.3), (1.0, 0.5, 1e-12), 2.0)
    c, s = math.cos(0.3), math.sin(0.3)
    np.testing.assert_allclose(straight, [2 * (c - 0.5 * s), 2 * (s + 0.5 * c), 0.3], atol=1e-15)
    np.testing.assert_allclose(tiny, straight, atol=1e-11)


@pytest.mark.parametrize("dt", [0.0, -0.01, math.nan, math.inf, -math.inf, "soon", None])
def test_update_rejects_a_bad_dt_and_keeps_the_state(dt):
    vehicle = Vehicle.default()
    odo = WheelOdometry(vehicle)
    beta, beta_dot, phi_dot = _drive(odo, vehicle, (0.2, 0.1, 0.05), [0.1])
    before = (odo.pose_world.copy(), odo.pose_covariance.copy(), odo.updates)
    with pytest.raises(ValueError, match="dt_s must be"):
        odo.update(beta, beta_dot, phi_dot, dt)
    np.testing.assert_array_equal(odo.pose_world, before[0])
    np.testing.assert_array_equal(odo.pose_covariance, before[1])
    assert odo.updates == before[2]


def test_update_rejects_wrong_lengths_and_non_finite_rates():
    vehicle = Vehicle.default()
    odo = WheelOdometry(vehicle)
    z = np.zeros(4)
    with pytest.raises(ValueError, match=r"beta must have shape \(4,\)"):
        odo.update(np.zeros(3), z, z, 0.01)
    with pytest.raises(ValueError, match="phi_dot must be finite"):
        odo.update(z, z, [0.0, math.nan, 0.0, 0.0], 0.01)
    with pytest.raises(ValueError, match="row_noise_mps"):
        WheelOdometry(vehicle, row_noise_mps=0.0)
    assert odo.updates == 0


def _rows(vehicle, beta, beta_dot, phi_dot):
    """G (2N, 3) and y (2N,) of the no-slip rows G z = y (twist part / joint part of A)."""
    a = constraint_matrix(vehicle, beta)
    return a[:, :3], -a[:, 3:] @ np.concatenate((beta_dot, phi_dot))


def test_twist_covariance_is_the_noise_floor_when_the_wheels_agree(vehicle):
    odo = WheelOdometry(vehicle)
    beta = _beta(vehicle)
    beta_dot, phi_dot = inverse_kinematics(vehicle, np.array([0.3, -0.2, 0.1]), beta)
    twist, residual, cov = odo.twist(beta, beta_dot, phi_dot)
    g, _ = _rows(vehicle, beta, beta_dot, phi_dot)
    np.testing.assert_allclose(twist, [0.3, -0.2, 0.1], atol=1e-12)
    assert residual < 1e-12
    np.testing.assert_allclose(cov, DEFAULT_ROW_NOISE_MPS**2 * np.linalg.inv(g.T @ g),
                               rtol=1e-9, atol=1e-18)


def test_covariance_grows_with_the_disagreement_of_the_wheels(vehicle):
    beta = _beta(vehicle)
    beta_dot, phi_dot = inverse_kinematics(vehicle, np.array([0.3, 0.0, 0.05]), beta)
    traces, pose_traces = [], []
    for spin in (0.0, 0.2, 1.0):  # pod 1's wheel spins this much faster than rolling (slip)
        slipping = phi_dot.copy()
        slipping[0] += spin
        odo = WheelOdometry(vehicle)
        twist, residual, cov = odo.twist(beta, beta_dot, slipping)
        g, y = _rows(vehicle, beta, beta_dot, slipping)
        # independent least squares of the 2N rows; sigma^2 = sigma_0^2 + |e|^2 / (2N - 3)
        z, *_ = np.linalg.lstsq(g, y, rcond=None)
        e = g @ z - y
        sigma2 = DEFAULT_ROW_NOISE_MPS**2 + e @ e / max(2 * vehicle.n_pods - 3, 1)
        np.testing.assert_allclose(twist, z, atol=1e-12)
        assert residual == pytest.approx(np.max(np.abs(e)), abs=1e-12)
        np.testing.assert_allclose(cov, sigma2 * np.linalg.inv(g.T @ g), rtol=1e-9, atol=1e-18)
        for _ in range(50):
            odo.update(beta, beta_dot, slipping, 0.02)
        traces.append(np.trace(cov))
        pose_traces.append(np.trace(odo.pose_covariance))
        if spin > 0.0:
            assert residual > 1e-3 * spin
    assert traces[0] < traces[1] < traces[2]
    assert 0.0 < pose_traces[0] < pose_traces[1] < pose_traces[2]


def test_pose_covariance_of_a_straight_run_grows_like_a_random_walk():
    # No rotation: F = I, so P after k steps is k dt^2 R Sigma_z R^T (heading 0: R = I).
    vehicle = Vehicle.default()
    odo = WheelOdometry(vehicle)
    beta = np.zeros(4)
    beta_dot, phi_dot = inverse_kinematics(vehicle, np.array([0.4, 0.0, 0.0]), beta)
    _, _, cov = odo.twist(beta, beta_dot, phi_dot)
    for _ in range(10):
        odo.update(beta, beta_dot, phi_dot, 0.1)
    f_last = np.array([[1, 0, 0], [0, 1, 0.04], [0, 0, 1.0]])  # dX = 0.04 per step
    p = np.zeros((3, 3))
    for _ in range(10):
        p = f_last @ p @ f_last.T + 0.01 * cov
    np.testing.assert_allclose(odo.pose_covariance, p, rtol=1e-9, atol=1e-20)


def test_start_takes_the_first_twist_without_moving():
    vehicle = Vehicle.default()
    odo = WheelOdometry(vehicle, pose_world=(1.0, 2.0, 3.0))
    beta = np.zeros(4)
    odo.start(beta, *inverse_kinematics(vehicle, np.array([0.1, 0.2, 0.3]), beta))
    np.testing.assert_allclose(odo.twist_body, [0.1, 0.2, 0.3], atol=1e-12)
    np.testing.assert_array_equal(odo.pose_world, [1.0, 2.0, 3.0])
    assert odo.updates == 0


def test_odometry_module_does_not_import_rclpy():
    code = ("import sys, omni_vehicle.model.odometry; "
            "assert 'rclpy' not in sys.modules, 'rclpy imported'")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 0, proc.stderr
