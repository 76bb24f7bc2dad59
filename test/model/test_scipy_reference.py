"""The simulator against an independent integrator: scipy's ``solve_ivp`` on the same dynamics.

The reference integrates the reduced state (pose, beta, phi, body twist) with an adaptive
Dormand-Prince 8(5,3) method at tight tolerances. Its right-hand side is assembled here from the
public model functions only (``inverse_kinematics`` for the joint rates u = T zeta_dot,
``wheel_loads``, ``tire_resistance``, ``reduced_dynamics`` for the twist acceleration), with
loads and tire terms evaluated continuously. The simulator runs its own compiled RK4 at a fixed
dt with the same constant torques and wrench (torque mode, motor limits off, so the torques are
exactly constant). A manoeuvre of 2 s: the vehicle translates and turns from a non-trivial
steering configuration (about 0.7 m and 17 degrees).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from omni_vehicle.model import (
    ControllerConfig,
    Simulator,
    Vehicle,
    inverse_kinematics,
    reduced_dynamics,
    tire_resistance,
    wheel_loads,
)

DURATION_S = 2.0
POSE0 = np.array([0.5, -0.2, 0.1])
BETA0 = np.array([0.3, -0.4, 1.1, -2.0])
TWIST0 = np.array([0.3, 0.1, 0.15])
TAU_STEER = np.array([15.0, -10.0, 5.0, 20.0])
TAU_WHEEL = np.array([60.0, 40.0, -30.0, 50.0])
WRENCH = np.array([300.0, -200.0, 150.0])


def reference_final_state(vehicle: Vehicle, tire: bool, rtol: float) -> np.ndarray:
    """[X, Y, theta, beta (N), phi (N), v_x, v_y, omega] after DURATION_S, by solve_ivp."""
    n = vehicle.n_pods

    def rhs(_t, y):
        theta, beta, twist = y[2], y[3:3 + n], y[3 + 2 * n:]
        beta_dot, phi_dot = inverse_kinematics(vehicle, twist, beta)
        resist = {}
        if tire:
            loads = wheel_loads(vehicle, beta)
            tau_roll, tau_turn = tire_resistance(vehicle, loads, phi_dot, twist[2] + beta_dot)
            resist = {"tau_roll": tau_roll, "tau_turn": tau_turn}
        twist_dot, _, _ = reduced_dynamics(vehicle, beta, twist, TAU_STEER, TAU_WHEEL, WRENCH,
                                           **resist)
        c, s = np.cos(theta), np.sin(theta)
        pose_dot = [c * twist[0] - s * twist[1], s * twist[0] + c * twist[1], twist[2]]
        return np.concatenate([pose_dot, beta_dot, phi_dot, twist_dot])

    y0 = np.concatenate([POSE0, BETA0, np.zeros(n), TWIST0])
    sol = solve_ivp(rhs, (0.0, DURATION_S), y0, method="DOP853", rtol=rtol, atol=rtol / 10)
    assert sol.success, sol.message
    return sol.y[:, -1]


def simulator_final_state(vehicle: Vehicle, tire: bool, dt_s: float) -> np.ndarray:
    sim = Simulator(vehicle, dt_s, ControllerConfig(limit_torque_mode=False), initial_pose=POSE0,
                    initial_beta=BETA0, initial_twist_body=TWIST0, tire_resistance=tire)
    sim.set_torques(TAU_STEER, TAU_WHEEL)
    sim.set_wrench(WRENCH)
    sim.step(int(round(DURATION_S / dt_s)))
    st = sim.state
    return np.concatenate([st.pose_world, st.beta, st.phi, st.twist_body])


def deviation(state: np.ndarray, ref: np.ndarray, n: int) -> np.ndarray:
    d = state - ref
    d[3:3 + n] = np.angle(np.exp(1j * d[3:3 + n]))  # beta is wrapped in the simulator
    return np.abs(d)


@pytest.fixture(scope="module")
def vehicle() -> Vehicle:
    return Vehicle.default()


def test_frictionless_manoeuvre_matches_scipy_to_the_reference_tolerance(vehicle):
    """Without tire resistance both integrate the same smooth ODE with constant inputs.

    RK4's global error scales with dt^4: 7e-11 (in phi) was measured at dt = 4 ms, so about
    3e-13 at 1 ms; the reference is good to about 1e-11 at rtol 1e-11. 1e-9 leaves a margin of
    100 over both. A wrong or missing term would be far outside it: the centripetal force alone
    is several hundred newtons here, which over 2 s moves the vehicle by centimetres.
    """
    ref = reference_final_state(vehicle, tire=False, rtol=1e-11)
    assert np.linalg.norm(ref[0:2] - POSE0[0:2]) > 0.5  # the vehicle did move
    got = simulator_final_state(vehicle, tire=False, dt_s=0.001)
    np.testing.assert_allclose(deviation(got, ref, vehicle.n_pods), 0.0, atol=1e-9)
    # The comparison can see the integrator's own error: at dt = 8 ms (8^4 = 4096 times the
    # dt^4 error of 1 ms) it stands well above the 1 ms deviation.
    coarse = simulator_final_state(vehicle, tire=False, dt_s=0.008)
    n = vehicle.n_pods
    assert deviation(coarse, ref, n).max() > 10 * deviation(got, ref, n).max()


def test_with_tire_resistance_the_only_difference_is_the_held_loads(vehicle):
    """With tire resistance the simulator holds the wheel loads and the load-dependent tire
    factors over each step (zero-order hold, documented); the reference evaluates them
    continuously. That is a first-order difference: it must be small at 1 ms and halve
    when dt halves (measured 2026-12-17: 5.2e-5 rad of wheel angle at 1 ms, 1.0e-4 at 2 ms).
    Any other disagreement (a sign, a missing term) would not shrink with dt.
    """
    n = vehicle.n_pods
    ref = reference_final_state(vehicle, tire=True, rtol=1e-10)
    fine = deviation(simulator_final_state(vehicle, tire=True, dt_s=0.001), ref, n)
    coarse = deviation(simulator_final_state(vehicle, tire=True, dt_s=0.002), ref, n)
    assert fine.max() < 2e-4
    np.testing.assert_allclose(fine[3 + 2 * n:], 0.0, atol=2e-5)  # twist, m/s and rad/s
    ratio = coarse.max() / fine.max()
    assert 1.8 < ratio < 2.2, ratio
