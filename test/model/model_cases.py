"""Vehicles and states the model tests run on: N = 3, 4 (the default), 6, an asymmetric 5-pod one.

Plain helpers (importable by test modules); the ``vehicle`` fixture is in conftest.py.
"""

from __future__ import annotations

import math

import numpy as np

from omni_vehicle.model import MotorLimits, Pod, Tire, Vehicle


def ring_vehicle(n: int, radius: float = 1.2) -> Vehicle:
    pods = tuple(
        Pod(position_m=(radius * math.cos(2 * math.pi * k / n + 0.3),
                        radius * math.sin(2 * math.pi * k / n + 0.3)))
        for k in range(n)
    )
    return Vehicle(pods=pods)


def asymmetric_vehicle() -> Vehicle:
    """Every pod different, pod CoM not at the wheel centre, payload off-centre."""
    rng = np.random.default_rng(7)
    pods = []
    for k, (x, y) in enumerate([(1.3, 0.5), (-0.4, 0.9), (-1.1, 0.2), (-0.7, -0.8),
                                (0.9, -0.6)]):
        pods.append(Pod(
            position_m=(x, y),
            offset_m=0.1 + 0.05 * k,
            wheel_radius_m=0.15 + 0.02 * k,
            tire=Tire(outer_radius_m=0.15 + 0.02 * k, inner_radius_m=0.12 + 0.02 * k,
                      width_m=0.1 + 0.01 * k),
            mass_kg=80.0 + 20.0 * k,
            com_offset_m=float(rng.uniform(0.0, 0.2)),
            yaw_inertia_kgm2=2.0 + k,
            spin_inertia_kgm2=0.3 + 0.1 * k,
            steer_motor=MotorLimits(400.0 + 10 * k, 6.0, 1500.0),
            wheel_motor=MotorLimits(900.0 + 10 * k, 5.0, 2500.0),
        ))
    return Vehicle(pods=tuple(pods), chassis_mass_kg=1500.0, chassis_yaw_inertia_kgm2=900.0,
                   payload_mass_kg=3000.0, payload_yaw_inertia_kgm2=1500.0,
                   payload_com_m=(0.25, -0.15))


VEHICLES = {
    "n3": lambda: ring_vehicle(3),
    "n4": Vehicle.default,
    "n6": lambda: ring_vehicle(6),
    "asym5": asymmetric_vehicle,
}


def random_state(vehicle: Vehicle, rng: np.random.Generator, *, consistent: bool = True):
    """Random (beta, u); u satisfies the constraints if ``consistent``."""
    from omni_vehicle.model import joint_rate_matrix

    n = vehicle.n_pods
    beta = rng.uniform(-math.pi, math.pi, n)
    twist = rng.normal(size=3) * np.array([0.4, 0.4, 0.3])
    if consistent:
        u = joint_rate_matrix(vehicle, beta) @ twist
    else:
        u = np.concatenate([twist, rng.normal(size=2 * n)])
    return beta, u
