"""The one angle wrap of the model: (-pi, pi], open at -pi."""

from __future__ import annotations

import math

import numpy as np
import pytest

from omni_vehicle.model import Simulator, Vehicle, wrap_angle
from omni_vehicle.model.angles import wrap


@pytest.mark.parametrize("k", [-5, -3, -1, 1, 3, 5])
def test_odd_multiples_of_pi_wrap_to_pi(k):
    assert wrap(k * math.pi) == math.pi
    assert wrap_angle(np.array([k * math.pi]))[0] == math.pi


def test_minus_pi_and_pi_both_give_pi():
    assert wrap(-math.pi) == math.pi
    assert wrap(math.pi) == math.pi
    np.testing.assert_array_equal(wrap_angle([-math.pi, math.pi, 3 * math.pi]),
                                  [math.pi, math.pi, math.pi])


def test_angles_inside_are_returned_bit_for_bit():
    rng = np.random.default_rng(3)
    a = rng.uniform(-math.pi, math.pi, 1000)
    a[0] = np.nextafter(-math.pi, 0.0)
    np.testing.assert_array_equal(wrap_angle(a), a)
    assert all(wrap(float(x)) == x for x in a[:50])


def test_outside_angles_land_in_range_and_differ_by_whole_turns():
    rng = np.random.default_rng(4)
    a = rng.uniform(-50.0, 50.0, (20, 7))
    w = wrap_angle(a)
    assert w.shape == a.shape
    assert np.all(w > -math.pi) and np.all(w <= math.pi)
    turns = (a - w) / (2.0 * math.pi)
    np.testing.assert_allclose(turns, np.round(turns), atol=1e-12)


def test_simulator_keeps_minus_pi_steering_in_its_documented_range():
    n = Vehicle.default().n_pods
    sim = Simulator(Vehicle.default(), initial_beta=np.full(n, -math.pi))
    np.testing.assert_array_equal(sim.state.beta, np.full(n, math.pi))


def test_simulator_keeps_steering_in_range_while_it_turns_through_pi_again_and_again():
    # The plant's joint_states and the offline runner publish state.beta as it is: the model
    # must keep it in (-pi, pi] at every step, not only at the start.
    vehicle = Vehicle.default()
    sim = Simulator(vehicle, initial_beta=np.full(vehicle.n_pods, 3.0))
    sim.set_setpoints(np.full(vehicle.n_pods, 2.0), np.zeros(vehicle.n_pods))
    seen = []
    for _ in range(60):  # 3 s at 2 rad/s: about one turn, through +pi and out at -pi
        sim.step(50)
        beta = sim.state.beta
        assert np.all(beta > -math.pi) and np.all(beta <= math.pi)
        seen.append(beta.copy())
    seen = np.array(seen)
    assert np.any(np.diff(seen[:, 0]) < -math.pi)  # it did wrap
