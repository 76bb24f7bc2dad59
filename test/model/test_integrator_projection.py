"""The coordinated control law: PI integrators projected onto the motion subspace.

Independent joint PI loops on an over-actuated vehicle (8 motors, 3 DOF) keep internal torques in
their integrators after a manoeuvre, and the pods push against each other even at rest. With
``ControllerConfig(project_integrators=True)`` the vehicle makes the same motion, and at rest the
ground forces (the Lagrange multipliers) vanish.
"""

import numpy as np
import pytest

from omni_vehicle.model import ControllerConfig, Simulator, Vehicle, inverse_kinematics


def _strafe_then_stop(controller: ControllerConfig):
    """+y at 0.4 m/s from radial pods, an immediate switch to +x, then stop and settle."""
    vehicle = Vehicle.default()
    sim = Simulator(vehicle, dt_s=0.001, controller=controller)
    plan = [((0.0, 0.4, 0.0), 2.0), ((0.4, 0.0, 0.0), 2.0), ((0.0, 0.0, 0.0), 3.0)]
    out = None
    for twist, duration in plan:
        for _ in range(int(round(duration / 0.01))):
            beta_dot, phi_dot = inverse_kinematics(vehicle, twist, sim.state.beta)
            sim.set_setpoints(beta_dot, phi_dot)
            out = sim.step(10)
    return sim.state, out


def test_config_rejects_a_non_bool_projection_flag():
    with pytest.raises(ValueError, match="project_integrators must be a bool"):
        ControllerConfig(project_integrators=1)


def test_projected_integrators_leave_no_fighting_at_rest_and_move_the_same():
    state_a, out_a = _strafe_then_stop(ControllerConfig())
    state_b, out_b = _strafe_then_stop(ControllerConfig(project_integrators=True))
    ground_a = np.hypot(out_a.lambda_roll_N, out_a.lambda_lat_N)
    ground_b = np.hypot(out_b.lambda_roll_N, out_b.lambda_lat_N)
    # Both vehicles are at rest at the end.
    assert np.abs(state_a.u[:3]).max() < 1e-3 and np.abs(state_b.u[:3]).max() < 1e-3
    # Independent loops: the pods still push against each other (hundreds of newtons).
    assert ground_a.max() > 300.0
    # Coordinated: nothing left but what the turning resistance and the settling need.
    assert ground_b.max() < 0.05 * ground_a.max()
    # The motion is the same to within the tracking error of the loops (centimetres).
    np.testing.assert_allclose(state_b.pose_world[:2], state_a.pose_world[:2], atol=0.03)
    assert state_b.pose_world[0] > 0.6 and state_b.pose_world[1] > 0.6


def test_joint_rate_rows_are_the_coefficients_of_joint_rates():
    from omni_vehicle.model.geometry import joint_rate_rows, joint_rates

    rng = np.random.default_rng(7)
    for _ in range(20):
        sx, sy, hx_angle = rng.normal(), rng.normal(), rng.uniform(-np.pi, np.pi)
        d, r = rng.uniform(0.05, 0.3), rng.uniform(0.1, 0.4)
        hx, hy = np.cos(hx_angle), np.sin(hx_angle)
        twist = rng.normal(size=3)
        rows = np.array(joint_rate_rows(sx, sy, d, 1 / d, 1 / r, hx, hy)).reshape(2, 3)
        rates = joint_rates(sx, sy, d, 1 / d, 1 / r, hx, hy, *twist)
        np.testing.assert_allclose(rows @ twist, rates, rtol=1e-12, atol=1e-12)
