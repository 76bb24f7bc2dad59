"""Named indices of the model's arrays, and the :class:`SimState` snapshot.

Generalised velocities (DESIGN.md): ``u = [v_x, v_y, omega, beta_dot_1..N, phi_dot_1..N]``
(length 3 + 2N), v the velocity of the body origin O in body axes, omega the body yaw rate.

The simulator integrates the reduced state ``x = [X, Y, theta, beta_1..N, phi_1..N, v_x, v_y,
omega]`` (length 6 + 2N): the joint rates are not integrated but recomputed from the body twist
through the constraints, u = T(beta) zeta_dot, so the constraint residual stays at round-off.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

# -- generalised velocities u ----------------------------------------------------------------
U_VX = 0
U_VY = 1
U_OMEGA = 2
U_TWIST = slice(0, 3)


def u_beta_dot(n: int) -> slice:
    """Slice of the steering rates beta_dot_1..N in ``u``."""
    return slice(3, 3 + n)


def u_phi_dot(n: int) -> slice:
    """Slice of the wheel rates phi_dot_1..N in ``u``."""
    return slice(3 + n, 3 + 2 * n)


def u_size(n: int) -> int:
    """Length of ``u``: 3 + 2N."""
    return 3 + 2 * n


# -- integrated state x --------------------------------------------------------------------
X_X = 0
X_Y = 1
X_THETA = 2
X_POSE = slice(0, 3)


def x_beta(n: int) -> slice:
    """Slice of beta_1..N in the integrated state."""
    return slice(3, 3 + n)


def x_phi(n: int) -> slice:
    """Slice of phi_1..N in the integrated state."""
    return slice(3 + n, 3 + 2 * n)


def x_twist(n: int) -> slice:
    """Slice of the body twist (v_x, v_y, omega) in the integrated state."""
    return slice(3 + 2 * n, 6 + 2 * n)


def x_size(n: int) -> int:
    """Length of the integrated state: 6 + 2N."""
    return 6 + 2 * n


class SimState(NamedTuple):
    """A copy of the simulator state at time ``t_s`` (immutable tuple of private arrays).

    Attributes
    ----------
    t_s : float
        Simulation time, s.
    pose_world : numpy.ndarray, shape (3,)
        (X, Y, theta) of the body frame in the world, m, m, rad.
    beta : numpy.ndarray, shape (N,)
        Steering angles, rad, wrapped to (-pi, pi].
    phi : numpy.ndarray, shape (N,)
        Wheel angles, rad, unwrapped.
    u : numpy.ndarray, shape (3 + 2N,)
        Generalised velocities [v_x, v_y, omega, beta_dot, phi_dot] (m/s, rad/s).
    """

    t_s: float
    pose_world: np.ndarray
    beta: np.ndarray
    phi: np.ndarray
    u: np.ndarray

    @property
    def twist_body(self) -> np.ndarray:
        """(v_x, v_y, omega), shape (3,)."""
        return self.u[U_TWIST].copy()

    @property
    def beta_dot(self) -> np.ndarray:
        """Steering rates, rad/s, shape (N,)."""
        return self.u[u_beta_dot(self.beta.shape[-1])].copy()

    @property
    def phi_dot(self) -> np.ndarray:
        """Wheel rates, rad/s, shape (N,)."""
        return self.u[u_phi_dot(self.beta.shape[-1])].copy()
