"""Wheel loads (Eq. 21) and tire resistance (Eq. 22-30), checked against their physics."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate, optimize

from omni_vehicle.model import (
    Vehicle,
    pod_frames,
    tire_resistance,
    turning_friction_limit,
    wheel_loads,
)


def total_com(vehicle: Vehicle, beta):
    """Combined CoM from the raw parts: chassis at O, payload at (x_c, y_c), pods at s + c h."""
    m = vehicle.chassis_mass_kg + vehicle.payload_mass_kg
    first = vehicle.payload_mass_kg * np.array(vehicle.payload_com_m)
    for p, b in zip(vehicle.pods, beta, strict=True):
        a = math.atan2(p.position_m[1], p.position_m[0])
        h = np.array([math.cos(a + b), math.sin(a + b)])
        first = first + p.mass_kg * (np.array(p.position_m) + p.com_offset_m * h)
        m += p.mass_kg
    return m, first / m


@pytest.mark.parametrize("seed", range(4))
def test_loads_balance_force_and_both_moments(vehicle, seed):
    rng = np.random.default_rng(seed)
    beta = rng.uniform(-math.pi, math.pi, vehicle.n_pods)
    fz = wheel_loads(vehicle, beta)
    m, com = total_com(vehicle, beta)
    g = vehicle.gravity_mps2
    contact = pod_frames(vehicle, beta).contact_m
    np.testing.assert_allclose(fz.sum(), m * g, rtol=1e-12)
    np.testing.assert_allclose(fz @ contact[:, 0], m * g * com[0], rtol=1e-10, atol=1e-8)
    np.testing.assert_allclose(fz @ contact[:, 1], m * g * com[1], rtol=1e-10, atol=1e-8)


def test_loads_are_minimum_norm(vehicle):
    # Any other load set with the same resultant differs by a null-space vector of B; the
    # minimum-norm one is orthogonal to that null space.
    rng = np.random.default_rng(5)
    beta = rng.uniform(-3, 3, vehicle.n_pods)
    fz = wheel_loads(vehicle, beta)
    contact = pod_frames(vehicle, beta).contact_m
    b = np.vstack([np.ones(vehicle.n_pods), contact[:, 0], contact[:, 1]])
    null = np.linalg.svd(b)[2][3:]
    np.testing.assert_allclose(null @ fz, 0.0, atol=1e-8 * fz.sum())


def test_symmetric_vehicle_has_equal_loads():
    v = Vehicle.default()
    beta = np.array([-p.angle_rad for p in v.pods])  # all headings forward: symmetric
    fz = wheel_loads(v, np.zeros(4))
    np.testing.assert_allclose(fz, v.total_mass_kg * v.gravity_mps2 / 4, rtol=1e-12)
    fz = wheel_loads(v, beta)
    np.testing.assert_allclose(fz[[0, 3]], fz[[0, 3]].mean(), rtol=1e-12)
    np.testing.assert_allclose(fz.sum(), v.total_mass_kg * v.gravity_mps2, rtol=1e-12)


def test_payload_far_off_centre_lifts_a_wheel():
    v = Vehicle.default().replace(payload_com_m=(2.5, 1.5))
    fz = wheel_loads(v, np.zeros(4))
    assert fz.min() < 0 < fz.max()  # lift-off is reported, not hidden


# -- tire ------------------------------------------------------------------------------------


def tire_physics(vehicle: Vehicle, i: int, load: float):
    """delta_max, x_0, rolling and friction torques from the paper's balances, numerically."""
    p = vehicle.pods[i]
    mat = vehicle.material
    ro, ri, w = p.tire.outer_radius_m, p.tire.inner_radius_m, p.tire.width_m
    k = mat.youngs_modulus_Pa * w / (ro - ri)

    def strain_energy_gap(delta):
        x0 = math.sqrt(2 * ro * delta)
        energy = integrate.quad(lambda x: k * (delta * math.cos(x / x0 * math.pi / 2)) ** 2,
                                -x0, x0)[0]
        return load * delta - energy  # Eq. 23: potential energy = strain energy

    delta = optimize.brentq(strain_energy_gap, 1e-9, 0.1, xtol=1e-16, rtol=1e-14)
    x0 = math.sqrt(2 * ro * delta)
    # Energy balance of Eq. 25: tau_r * (2 x_0 / R_o) = hysteresis * load * delta.
    tau_r = mat.hysteresis * load * delta / (2 * x0 / ro)
    # Eq. 29/30 with constant pressure across the width: 2 * int_0^x0 w mu p(x) x dx.
    pressure = lambda x: mat.youngs_modulus_Pa / (ro - ri) * delta * math.cos(x / x0 * math.pi / 2)  # noqa: E731
    tau_fric = 2 * integrate.quad(lambda x: w * mat.friction_coefficient * pressure(x) * x,
                                  0, x0)[0]
    g = mat.youngs_modulus_Pa / (2 * (1 + mat.poisson_ratio))
    return delta, x0, tau_r, tau_fric, w * g * x0**3 / ro  # last: shear per |yaw| / |spin|


@pytest.mark.parametrize("pod", [0, 3])
@pytest.mark.parametrize("load", [500.0, 16_680.0, 40_000.0])
def test_tire_matches_energy_balance_and_contact_integrals(load, pod):
    from model_cases import asymmetric_vehicle

    v = asymmetric_vehicle()
    n = v.n_pods
    _, _, tau_r, tau_fric, shear_k = tire_physics(v, pod, load)
    fz = np.full(n, load)
    spin = np.full(n, 2.0)
    # Slow yaw: shear regime (Eq. 26 + Eq. 28 with |x|).
    yaw = np.full(n, 1e-3)
    troll, tturn = tire_resistance(v, fz, spin, yaw)
    eps = v.resistance_smoothing_radps
    sgn = lambda x: x / math.sqrt(x * x + eps * eps)  # noqa: E731
    np.testing.assert_allclose(-troll[pod], tau_r * sgn(2.0), rtol=1e-9)
    expected_turn = min(shear_k * 1e-3 / 2.0, tau_fric)
    np.testing.assert_allclose(-tturn[pod], expected_turn * sgn(1e-3), rtol=1e-9)
    # Fast yaw: sliding friction (corrected Eq. 30).
    _, tturn = tire_resistance(v, fz, spin, np.full(n, 5.0))
    np.testing.assert_allclose(-tturn[pod], tau_fric * sgn(5.0), rtol=1e-9)
    np.testing.assert_allclose(turning_friction_limit(v, fz)[pod], tau_fric, rtol=1e-9)


def test_default_tire_numbers():
    v = Vehicle.default()
    fz = wheel_loads(v, np.zeros(4))
    limit = turning_friction_limit(v, fz)
    assert limit == pytest.approx(np.full(4, 139.75), abs=0.05)  # ~140 N m at static load
    troll, _ = tire_resistance(v, fz, np.full(4, 2.2), np.zeros(4))
    assert -troll == pytest.approx(np.full(4, 12.19), abs=0.01)
    printed = v.replace(rolling_coefficient="printed")
    troll_p, _ = tire_resistance(printed, fz, np.full(4, 2.2), np.zeros(4))
    np.testing.assert_allclose(troll_p, 2.0 * troll, rtol=1e-12)  # derived = printed / 2


def test_unloaded_wheel_has_no_resistance_and_no_nan(vehicle):
    n = vehicle.n_pods
    fz = np.linspace(-1000.0, 0.0, n)
    for spin in (0.0, 1e-300, 3.0):
        troll, tturn = tire_resistance(vehicle, fz, np.full(n, spin), np.full(n, 1.0))
        assert np.all(troll == 0.0) and np.all(tturn == 0.0)


def test_turning_resistance_tends_to_friction_limit_as_spin_vanishes(vehicle):
    n = vehicle.n_pods
    fz = np.full(n, 10_000.0)
    limit = turning_friction_limit(vehicle, fz)
    yaw = 0.5
    values = []
    for spin in (1.0, 1e-2, 1e-4, 1e-8, 1e-300, 0.0):
        _, tturn = tire_resistance(vehicle, fz, np.full(n, spin), np.full(n, yaw))
        assert np.all(np.isfinite(tturn))
        values.append(-tturn)
    eps = vehicle.resistance_smoothing_radps
    np.testing.assert_allclose(values[-1], limit * yaw / math.hypot(yaw, eps), rtol=1e-12)
    np.testing.assert_allclose(values[-2], values[-1], rtol=1e-12)
    assert np.all(np.diff(np.array(values), axis=0) >= -1e-9)  # grows as spin -> 0


def test_resistance_is_dissipative_and_continuous_at_rest(vehicle):
    rng = np.random.default_rng(11)
    n = vehicle.n_pods
    fz = rng.uniform(0, 20_000, (50, n))
    spin = rng.normal(size=(50, n)) * rng.choice([1e-4, 1e-2, 1.0], (50, n))
    yaw = rng.normal(size=(50, n)) * rng.choice([1e-4, 1e-2, 1.0], (50, n))
    troll, tturn = tire_resistance(vehicle, fz, spin, yaw)
    assert np.all(troll * spin <= 0.0) and np.all(tturn * yaw <= 0.0)
    # No jump through zero speed (no chattering): tiny rates give tiny torques.
    troll0, tturn0 = tire_resistance(vehicle, fz[0], np.full(n, 1e-9), np.full(n, 1e-9))
    assert np.all(np.abs(troll0) < 1e-4) and np.all(np.abs(tturn0) < 1e-4)


def test_tire_bad_input_names_argument():
    v = Vehicle.default()
    with pytest.raises(ValueError, match="phi_dot"):
        tire_resistance(v, np.ones(4), np.array([0, 0, np.nan, 0]), np.zeros(4))
    with pytest.raises(ValueError, match="F_z"):
        tire_resistance(v, np.ones(3), np.zeros(4), np.zeros(4))
