"""Kinematics from first principles: contact-point velocities from raw positions."""

from __future__ import annotations

import math

import numpy as np
import pytest
from model_cases import random_state

from omni_vehicle.model import (
    constraint_matrix,
    forward_kinematics,
    inverse_kinematics,
    pod_frames,
)


def rot(theta: float) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s], [s, c]])


def contact_world(pod, pose, beta_i):
    """World position of the pod's contact point, written from the raw geometry."""
    x, y, theta = pose
    s = np.array(pod.position_m)
    a = math.atan2(s[1], s[0])
    h = np.array([math.cos(a + beta_i), math.sin(a + beta_i)])
    return np.array([x, y]) + rot(theta) @ (s + pod.offset_m * h), rot(theta) @ h


@pytest.mark.parametrize("seed", range(5))
def test_contact_point_moves_along_heading_at_r_phi_dot(vehicle, seed):
    rng = np.random.default_rng(seed)
    n = vehicle.n_pods
    pose = rng.uniform(-2, 2, 3)
    beta = rng.uniform(-math.pi, math.pi, n)
    twist = rng.normal(size=3) * np.array([0.5, 0.5, 0.4])
    beta_dot, phi_dot = inverse_kinematics(vehicle, twist, beta)
    pose_rate = np.r_[rot(pose[2]) @ twist[:2], twist[2]]
    eps = 1e-6
    for i, pod in enumerate(vehicle.pods):
        p_plus, _ = contact_world(pod, pose + eps * pose_rate, beta[i] + eps * beta_dot[i])
        p_minus, _ = contact_world(pod, pose - eps * pose_rate, beta[i] - eps * beta_dot[i])
        vel = (p_plus - p_minus) / (2 * eps)  # velocity of the pod point above the contact
        _, h_world = contact_world(pod, pose, beta[i])
        n_world = np.array([-h_world[1], h_world[0]])
        # The wheel centre moves along +h at r phi_dot (positive phi_dot rolls along +h) ...
        np.testing.assert_allclose(vel @ h_world, pod.wheel_radius_m * phi_dot[i], atol=1e-8)
        # ... and not sideways.
        np.testing.assert_allclose(vel @ n_world, 0.0, atol=1e-8)


@pytest.mark.parametrize("seed", range(5))
def test_forward_of_inverse_is_identity(vehicle, seed):
    rng = np.random.default_rng(100 + seed)
    beta = rng.uniform(-math.pi, math.pi, vehicle.n_pods)
    twist = rng.normal(size=3)
    bd, pd = inverse_kinematics(vehicle, twist, beta)
    est, res = forward_kinematics(vehicle, beta, bd, pd)
    np.testing.assert_allclose(est, twist, rtol=1e-12, atol=1e-12)
    assert res <= 1e-12


def test_ik_rows_satisfy_the_constraint_matrix(vehicle):
    rng = np.random.default_rng(3)
    beta, _ = random_state(vehicle, rng)
    twist = rng.normal(size=3)
    bd, pd = inverse_kinematics(vehicle, twist, beta)
    u = np.concatenate([twist, bd, pd])
    np.testing.assert_allclose(constraint_matrix(vehicle, beta) @ u, 0.0, atol=1e-12)


def test_batch_matches_single(vehicle):
    rng = np.random.default_rng(4)
    beta = rng.uniform(-3, 3, (7, vehicle.n_pods))
    twist = rng.normal(size=(7, 3))
    bd, pd = inverse_kinematics(vehicle, twist, beta)
    assert bd.shape == pd.shape == (7, vehicle.n_pods)
    for k in range(7):
        b1, p1 = inverse_kinematics(vehicle, twist[k], beta[k])
        np.testing.assert_array_equal(bd[k], b1)
        np.testing.assert_array_equal(pd[k], p1)
    tw, res = forward_kinematics(vehicle, beta, bd, pd)
    assert tw.shape == (7, 3) and res.shape == (7,)
    np.testing.assert_allclose(tw, twist, atol=1e-12)
    # one twist, many steering configurations (broadcast)
    bd2, _ = inverse_kinematics(vehicle, twist[0], beta)
    assert bd2.shape == (7, vehicle.n_pods)


def test_pure_strafe_with_wheels_aligned(vehicle):
    # Wheels pointing along +y (heading angle pi/2): strafing left is pure rolling.
    beta = np.array([math.pi / 2 - p.angle_rad for p in vehicle.pods])
    v = 0.447
    bd, pd = inverse_kinematics(vehicle, [0.0, v, 0.0], beta)
    np.testing.assert_allclose(bd, 0.0, atol=1e-12)
    np.testing.assert_allclose(pd, v / np.array([p.wheel_radius_m for p in vehicle.pods]),
                               rtol=1e-12)


def test_spin_in_place_with_tangential_wheels(vehicle):
    # Heading tangential at the contact point: h perpendicular to p, p = s + d h.
    # With beta = pi/2 the heading is tangential to s, the contact is at s + d t, and the pod
    # still needs a steering rate; check against the direct formula omega z x p.
    beta = np.full(vehicle.n_pods, math.pi / 2)
    w = 0.3
    bd, pd = inverse_kinematics(vehicle, [0.0, 0.0, w], beta)
    fr = pod_frames(vehicle, beta)
    for i, p in enumerate(vehicle.pods):
        p_c = fr.contact_m[i]
        vel = w * np.array([-p_c[1], p_c[0]])  # omega z x p (body-fixed point)
        # lateral: the pod must swing so the contact point has no sideways motion
        np.testing.assert_allclose(vel @ fr.normal[i] + p.offset_m * bd[i], 0.0, atol=1e-12)
        np.testing.assert_allclose(vel @ fr.heading[i], p.wheel_radius_m * pd[i], atol=1e-12)
    # The heading tangential means s . h = 0: bd = -w (L cos(beta) + d) / d = -w exactly.
    np.testing.assert_allclose(bd, -w, atol=1e-12)


def test_fk_residual_measures_disagreement():
    from omni_vehicle.model import Vehicle

    v = Vehicle.default()
    beta = np.array([-p.angle_rad for p in v.pods])  # all wheels forward
    bd, pd = inverse_kinematics(v, [0.4, 0.0, 0.0], beta)
    pd = pd.copy()
    pd[0] += 0.1  # pod 1 wheel too fast by 0.1 rad/s = 2 cm/s at the tread
    tw, res = forward_kinematics(v, beta, bd, pd)
    assert 0.005 < res < 0.0204
    assert tw[0] == pytest.approx(0.4 + 0.1 * 0.2032 / 4, rel=1e-9)


@pytest.mark.parametrize(
    ("args", "name"),
    [
        (([0.0, 0.0], np.zeros(4)), "twist_body"),
        (([0.0, 0.0, np.nan], np.zeros(4)), "twist_body"),
        (([0.0, 0.0, 0.0], np.zeros(3)), "beta"),
        (([0.0, 0.0, 0.0], [0, 0, np.inf, 0]), "beta"),
    ],
)
def test_bad_input_names_the_argument(args, name):
    from omni_vehicle.model import Vehicle

    with pytest.raises(ValueError, match=name):
        inverse_kinematics(Vehicle.default(), *args)


@pytest.mark.parametrize("seed", range(5))
def test_bound_inverse_kinematics_gives_the_same_numbers(vehicle, seed):
    """InverseKinematics (the control-loop path) equals inverse_kinematics bit for bit."""
    from omni_vehicle.model import InverseKinematics

    rng = np.random.default_rng(300 + seed)
    ik = InverseKinematics(vehicle)
    for _ in range(20):
        beta = rng.uniform(-4.0, 4.0, vehicle.n_pods)
        twist = rng.normal(size=3) * np.array([0.5, 0.5, 0.4])
        bd, pd = ik(twist, beta)
        bd_ref, pd_ref = inverse_kinematics(vehicle, twist, beta)
        np.testing.assert_array_equal(bd, bd_ref)
        np.testing.assert_array_equal(pd, pd_ref)
    # fresh arrays every call: a caller may keep the previous result
    first = ik([0.1, 0.0, 0.0], np.zeros(vehicle.n_pods))
    ik([0.0, 0.3, 0.0], np.zeros(vehicle.n_pods))
    assert first[1][0] == pytest.approx(0.1 / vehicle.pods[0].wheel_radius_m * math.cos(
        math.atan2(vehicle.pods[0].position_m[1], vehicle.pods[0].position_m[0])))


def _bad_ik_inputs(n):
    beta_inf = np.zeros(n)
    beta_inf[-1] = math.inf
    return [
        ([0.1, 0.0], np.zeros(n), "shape"),
        ([0.1, 0.0, 0.0], np.zeros(n + 1), "shape"),
        ([math.nan, 0.0, 0.0], np.zeros(n), "finite"),
        ([0.0, 0.0, 0.0], beta_inf, "finite"),
    ]


def test_bound_inverse_kinematics_rejects_bad_input(vehicle):
    from omni_vehicle.model import InverseKinematics

    ik = InverseKinematics(vehicle)
    for twist, beta, what in _bad_ik_inputs(vehicle.n_pods):
        with pytest.raises(ValueError, match=what):
            ik(twist, beta)
