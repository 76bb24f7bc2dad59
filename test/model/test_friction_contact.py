"""The friction contact model from first principles: stick equivalence, the Coulomb disc,
analytic slides, the energy balance, determinism.

Formulas are written here, from free bodies, not taken from the implementation.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from omni_vehicle.model import (
    BatchSimulator,
    ControllerConfig,
    MotorLimits,
    Simulator,
    TireMaterial,
    Vehicle,
    inverse_kinematics,
    kinetic_energy,
    wheel_loads,
)
from omni_vehicle.model.odometry import WheelOdometry
from omni_vehicle.scenario import Scenario

DT = 0.001


def _vehicle(mu: float, **changes) -> Vehicle:
    return Vehicle.default().replace(material=TireMaterial(friction_coefficient=mu), **changes)


def _drive_fig14(vehicle: Vehicle, contact_model: str, *, duration_s: float | None = None):
    """Fig. 14 through inverse kinematics each step (heading from the simulated yaw)."""
    sc = Scenario.default()
    sim = Simulator(vehicle, DT, contact_model=contact_model)
    n = int(round((duration_s or sc.duration_s) / DT))
    st = sim.state
    poses = np.empty((n, 3))
    util = 0.0
    slid = np.zeros(vehicle.n_pods, dtype=bool)
    odo = WheelOdometry(vehicle)
    odo.start(st.beta, st.beta_dot, st.phi_dot)
    for k in range(n):
        cmd = sc.twist_body(k * DT, float(st.pose_world[2]))
        bd, pd = inverse_kinematics(vehicle, cmd, st.beta)
        sim.set_setpoints(bd, pd)
        out = sim.step()
        assert np.all(np.isfinite(out.lambda_roll_N)) and np.all(np.isfinite(out.lambda_lat_N))
        util = max(util, float(np.max(out.traction_utilization)))
        slid |= out.sliding
        st = sim.state
        poses[k] = st.pose_world
        odo.update(st.beta, st.beta_dot, st.phi_dot, DT)
    sim.wheel_odometry = odo  # what a drive controller integrates from the joints
    return sim, poses, util, slid


def test_friction_equals_no_slip_where_nothing_slides_over_fig14():
    # mu = 0.57: the no-slip multipliers stay far inside the disc (utilisation ~0.4), so every
    # step is the no-slip step: the same trajectory, bit for bit (the issue asks 1e-9).
    veh = Vehicle.default()
    s_f, p_f, util, slid = _drive_fig14(veh, "friction")
    s_n, p_n, _, _ = _drive_fig14(veh, "no_slip")
    assert util < 1.0 and not slid.any()
    np.testing.assert_allclose(p_f[:, :2], p_n[:, :2], rtol=0, atol=1e-9)
    np.testing.assert_allclose(p_f[:, 2], p_n[:, 2], rtol=0, atol=1e-9)
    np.testing.assert_array_equal(s_f.state.u, s_n.state.u)


def test_fig14_on_ice_leaves_the_path_inside_the_disc():
    veh = _vehicle(0.05)
    s_f, p_f, util_f, slid = _drive_fig14(veh, "friction", duration_s=20.0)
    s_n, p_n, util_n, _ = _drive_fig14(veh, "no_slip", duration_s=20.0)
    off = float(np.max(np.hypot(*(p_f[:, :2] - p_n[:, :2]).T)))
    # Wheel odometry from the joints drifts from ground truth where the wheels slide, and not
    # where they cannot.
    drift_f = float(np.hypot(*(s_f.wheel_odometry.pose_world[:2] - p_f[-1, :2])))
    drift_n = float(np.hypot(*(s_n.wheel_odometry.pose_world[:2] - p_n[-1, :2])))
    print(f"wheel-odometry drift after 20 s: {drift_f * 1000:.1f} mm sliding, "
          f"{drift_n * 1000:.3f} mm without slip")
    assert drift_f > 10.0 * max(drift_n, 1e-4)
    print(f"mu 0.05: no-slip utilisation {util_n:.2f}; friction model leaves the no-slip path "
          f"by up to {off * 1000:.0f} mm; pods that slid {np.flatnonzero(slid).tolist()}")
    assert util_n > 1.0  # the paper's model asks for more than the floor gives ...
    assert util_f <= 1.0 + 1e-9  # ... the friction model never takes it
    assert slid.any()
    assert off > 0.01


def _run_checked(sim: Simulator, nsteps: int, vehicle: Vehicle):
    """Step and check the Coulomb disc at every step: |f_i| <= mu F_z,i (1 + 1e-9)."""
    mu = vehicle.material.friction_coefficient
    for _ in range(nsteps):
        out = sim.step()
        f = np.hypot(out.lambda_roll_N, out.lambda_lat_N)
        assert np.all(f <= mu * np.maximum(out.normal_load_N, 0.0) * (1 + 1e-9) + 1e-12)
    return out


def test_wheel_torque_above_the_traction_limit_spins_the_wheel_up_at_its_free_body_rate():
    mu = 0.1
    veh = _vehicle(mu)
    pod = veh.pods[0]
    fz = wheel_loads(veh, np.zeros(4))[0]
    tau = 2.0 * mu * fz * pod.wheel_radius_m  # twice what the contact can take
    # Motor limits off: the 4 rad/s speed limit would cut the torque after 7 ms.
    sim = Simulator(veh, DT, ControllerConfig(limit_torque_mode=False), tire_resistance=False)
    sim.set_torques(np.zeros(4), np.array([tau, 0.0, 0.0, 0.0]))
    _run_checked(sim, 20, veh)
    p0 = sim.state.phi_dot[0]
    out = _run_checked(sim, 30, veh)
    p1 = sim.state.phi_dot[0]
    assert out.sliding[0] and not out.sliding[1:].any()
    # Wheel free body: I_spin phi_ddot = tau - r mu_k F_z (the slip is along the rolling row).
    expected = (tau - pod.wheel_radius_m * mu * out.normal_load_N[0]) / pod.spin_inertia_kgm2
    np.testing.assert_allclose((p1 - p0) / (30 * DT), expected, rtol=2e-3)


def _aligned_beta(veh: Vehicle) -> np.ndarray:
    """Steering angles that point every heading h_i along +x."""
    return np.array([-p.angle_rad for p in veh.pods])


def test_lateral_push_above_mu_m_g_slides_at_the_free_body_rate_then_sticks():
    mu = 0.1
    veh = _vehicle(mu)
    m = veh.total_mass_kg
    g = veh.gravity_mps2
    push = 2.0 * mu * m * g
    ctrl = ControllerConfig(steer_kp_Nms_per_rad=1e4)
    sim = Simulator(veh, DT, ctrl, initial_beta=_aligned_beta(veh), tire_resistance=False)
    sim.set_setpoints(np.zeros(4), np.zeros(4))
    sim.set_wrench([0.0, push, 0.0])
    _run_checked(sim, 300, veh)
    v0 = sim.state.twist_body[1]
    out = _run_checked(sim, 500, veh)
    v1 = sim.state.twist_body[1]
    assert out.sliding.all()
    # Free body of the whole vehicle: m a = F - mu m g (all four contacts slide along -y).
    np.testing.assert_allclose((v1 - v0) / (500 * DT), (push - mu * m * g) / m, rtol=2e-3)
    sim.set_wrench([0.0, 0.0, 0.0])
    # Without the push friction decelerates it at mu g until it stops, then it sticks.
    t_stop = v1 / (mu * g)
    _run_checked(sim, int(t_stop / DT) + 200, veh)
    out = _run_checked(sim, 50, veh)
    assert not out.sliding.any()
    # Stuck again: what remains is the steering loops settling (casters let the body creep
    # sideways while they turn), far below the sliding speed.
    assert abs(sim.state.twist_body[1]) < 0.01 * v1


def test_locked_wheels_decelerate_a_rolling_vehicle_at_mu_g():
    mu = 0.1
    strong = MotorLimits(torque_Nm=1e4, speed_radps=4.0, power_W=1e6)
    veh = _vehicle(mu)
    veh = veh.replace(pods=tuple(dataclasses.replace(p, wheel_motor=strong) for p in veh.pods))
    ctrl = ControllerConfig(wheel_kp_Nms_per_rad=1e5, wheel_ki_Nm_per_rad=0.0)
    sim = Simulator(veh, DT, ctrl, initial_beta=_aligned_beta(veh),
                    initial_twist_body=(0.4, 0.0, 0.0), tire_resistance=False)
    sim.set_setpoints(np.zeros(4), np.zeros(4))  # brake every wheel to a standstill
    _run_checked(sim, 50, veh)
    v0 = sim.state.twist_body[0]
    out = _run_checked(sim, 200, veh)
    v1 = sim.state.twist_body[0]
    assert out.sliding.all()
    np.testing.assert_allclose((v1 - v0) / (200 * DT), -mu * veh.gravity_mps2, rtol=2e-3)


def test_kinetic_energy_never_rises_without_motor_torque_or_external_force():
    mu = 0.1
    veh = _vehicle(mu)
    sim = Simulator(veh, DT, initial_beta=_aligned_beta(veh))
    # Set the vehicle sliding sideways with a push, then take every torque and force away.
    sim.set_setpoints(np.zeros(4), np.zeros(4))
    sim.set_wrench([0.0, 2.0 * mu * veh.total_mass_kg * veh.gravity_mps2, 0.0])
    out = sim.step(400)
    assert out.sliding.all()
    sim.set_wrench([0.0, 0.0, 0.0])
    sim.set_torques(np.zeros(4), np.zeros(4))
    ke = [kinetic_energy(veh, sim.state.beta, sim.state.u)]
    sliding_steps = 0
    for _ in range(1500):
        out = sim.step()
        sliding_steps += int(out.sliding.any())
        st = sim.state
        ke.append(kinetic_energy(veh, st.beta, st.u))
    ke = np.array(ke)
    assert sliding_steps > 20
    assert np.all(np.diff(ke) <= 1e-9 * ke[0])
    assert ke[-1] < 0.5 * ke[0]


def test_energy_balance_closes_over_a_run_with_sliding():
    veh = _vehicle(0.05)
    sim, _, _, slid = _drive_fig14(veh, "friction", duration_s=12.0)
    assert slid.any()
    e = sim.energy
    assert e.friction_loss_J.sum() > 0.0 and e.tire_loss_J > 0.0
    supplied = e.motor_work_J + e.external_work_J
    balance = supplied - e.tire_loss_J - e.friction_loss_J.sum() - e.kinetic_J  # KE(0) = 0
    scale = abs(e.motor_work_J) + e.tire_loss_J + e.friction_loss_J.sum() + e.kinetic_J
    print(f"energy: motor {e.motor_work_J:.1f} J, tire {e.tire_loss_J:.1f} J, friction "
          f"{e.friction_loss_J.sum():.1f} J, kinetic {e.kinetic_J:.1f} J, "
          f"imbalance {balance:.3e} J")
    assert abs(balance) <= 1e-6 * scale


def test_friction_runs_are_deterministic_and_batch_equals_single():
    veh = _vehicle(0.05)
    twists = np.array([[0.4, 0.0, 0.0], [0.0, 0.4, 0.2], [0.3, -0.3, -0.3]])

    def single(tw):
        sim = Simulator(veh, DT)
        for _ in range(400):
            bd, pd = inverse_kinematics(veh, tw, sim.state.beta)
            sim.set_setpoints(bd, pd)
            sim.step()
        return sim.state

    batch = BatchSimulator(veh, len(twists), DT, threads=2)
    for _ in range(400):
        bd, pd = inverse_kinematics(veh, twists, batch.state.beta)
        batch.set_setpoints(bd, pd)
        batch.step()
    batch.close()
    b_state = batch.state
    for k, tw in enumerate(twists):
        a = single(tw)
        b = single(tw)
        np.testing.assert_array_equal(a.u, b.u)
        np.testing.assert_array_equal(a.pose_world, b.pose_world)
        np.testing.assert_array_equal(a.u, b_state.u[k])
        np.testing.assert_array_equal(a.pose_world, b_state.pose_world[k])


def test_braking_with_a_raised_centre_of_mass_loads_the_front_pods():
    h = 0.8
    veh = Vehicle.default().replace(chassis_com_height_m=h, payload_com_height_m=h)
    sim = Simulator(veh, DT, initial_twist_body=(0.4, 0.0, 0.0))
    # Hold the wheels at rest: the vehicle brakes.
    sim.set_setpoints(np.zeros(4), np.zeros(4))
    sim.step(20)
    v0 = sim.state.twist_body[0]
    out = sim.step()
    v1 = sim.state.twist_body[0]
    ax = (v1 - v0) / DT  # the lagged acceleration the loads use (one step)
    fz = out.normal_load_N
    assert ax < -0.1
    front = fz[[0, 3]].sum()
    rear = fz[[1, 2]].sum()
    assert front > rear
    # Pitch balance about the y axis: sum F_i x_i = -(m_ch h + m_pay h) a_x (CoMs at O).
    from omni_vehicle.model import pod_frames
    px = pod_frames(veh, sim.state.beta).contact_m[:, 0]
    lhs = float(fz @ px)
    pods_moment = veh.gravity_mps2 * sum(p.mass_kg * (p.position_m[0] + p.offset_m * math.cos(
        p.angle_rad + b)) for p, b in zip(veh.pods, sim.state.beta, strict=True))
    mh = (veh.chassis_mass_kg + veh.payload_mass_kg) * h
    np.testing.assert_allclose(lhs, pods_moment - mh * ax, rtol=0.05)


@pytest.mark.parametrize("model", ["sideways", "ice"])
def test_no_slip_model_ignores_the_floor(model):
    # The paper's idealisation: the constraints hold whatever mu; nothing slides.
    veh = _vehicle(0.05 if model == "ice" else 0.57)
    sim = Simulator(veh, DT, contact_model="no_slip")
    bd, pd = inverse_kinematics(veh, [0.0, 0.4, 0.0], np.zeros(4))
    sim.set_setpoints(bd, pd)
    out = sim.step(300)
    assert not out.sliding.any()
    assert out.constraint_residual_mps < 1e-12


def test_contact_model_is_validated():
    with pytest.raises(ValueError, match="contact_model must be one of"):
        Simulator(Vehicle.default(), DT, contact_model="ice")
    with pytest.raises(ValueError, match="kinetic_friction_coefficient"):
        TireMaterial(friction_coefficient=0.3, kinetic_friction_coefficient=0.4)
    with pytest.raises(ValueError, match="chassis_com_height_m must be >= 0"):
        Vehicle.default().replace(chassis_com_height_m=-1.0)
