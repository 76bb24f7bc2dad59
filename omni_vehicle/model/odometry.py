"""Wheel odometry: the pose a drive controller integrates from its own joint measurements.

A real vehicle's controller does not know where it is; it knows its steering angles beta, its
steering rates beta_dot and its wheel rates phi_dot. :class:`WheelOdometry` turns each such
sample into the least-squares body twist of
:func:`~omni_vehicle.model.kinematics.forward_kinematics` (the 2N no-slip rows of corrected
Eq. 4-6, 3 unknowns; its compiled kernel, on the vehicle packed once) and integrates it over the
time since the previous sample, with an explicit dt in seconds as ros2_controllers' odometry
classes take it (``update_from_vel(wheels_vel, dt)``). Over each interval the mean of the twists
at its two ends is held (the newest alone for the first interval of a stream). ros2_controllers
holds the newest sample, which is right for encoder position differences (an interval's mean
rate) but lags sampled rates by half an interval: on a 20 s no-slip manoeuvre sampled at 100 Hz
that lag cost 1.5 mm and 0.5 mrad, the mean of the ends 0.025 mm and 0.0003 mrad.

Integration is exact for a twist held constant over the interval (an arc, as ros2_controllers'
``integrateExact``): with delta = omega dt,

    pose_xy += R(theta + delta / 2) v dt sin(delta / 2) / (delta / 2),    theta += delta,

which is the closed form of int_0^dt R(theta + omega t) v dt (no branch at omega = 0, where it is
the straight line). A constant twist therefore gives the exact circle, whatever dt.

Under wheel slip the rows disagree, the least-squares residual grows, and so does the reported
covariance (see :class:`WheelOdometry`); the pose drifts from the ground truth, which is what a
user of the simulator wants to see. numpy and the model's own functions only (no rclpy).
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import ijit, jit
from ._linalg import solve3
from ._pack import P_ALPHA, P_D, P_R, P_SX, P_SY, pack_vehicle
from .geometry import check_array, heading, omega_coefficients
from .kinematics import _fk_kernel
from .vehicle import Vehicle

#: Default standard deviation of one no-slip row of consistent measurements, m/s: the floor of
#: the twist covariance when the wheels agree exactly (encoder quantisation, timing jitter).
DEFAULT_ROW_NOISE_MPS = 1e-3


@ijit
def _arc(x, y, th, vx, vy, w, dt):
    """The exact arc step (module docstring); returns (X, Y, theta, dX, dY, theta_mid)."""
    half = 0.5 * w * dt
    mid = th + half
    if abs(half) < 1e-4:  # sin(h) / h by its series: no 0 / 0, error below 1e-27
        k = dt * (1.0 - half * half / 6.0 + half**4 / 120.0)
    else:
        k = dt * math.sin(half) / half
    c, s = math.cos(mid), math.sin(mid)
    dx = k * (c * vx - s * vy)
    dy = k * (s * vx + c * vy)
    return x + dx, y + dy, th + 2.0 * half, dx, dy, mid


@jit
def _sample_kernel(pp, beta, beta_dot, phi_dot, noise2, twist, residual, cov):
    """Least-squares twist (forward kinematics' own kernel), its residual and covariance.

    ``twist`` (1, 3) and ``residual`` (1,) as :func:`forward_kinematics` fills them; ``cov``
    (3, 3) = sigma^2 (G^T G)^-1 with sigma^2 = noise2 + |e|^2 / max(2N - 3, 1) (class notes).
    """
    n = beta.shape[0]
    _fk_kernel(pp, beta.reshape((1, n)), beta_dot.reshape((1, n)), phi_dot.reshape((1, n)),
               twist, residual)
    z0, z1, z2 = twist[0, 0], twist[0, 1], twist[0, 2]
    g00 = g01 = g02 = g11 = g12 = g22 = 0.0
    ee = 0.0
    for i in range(n):
        # the two rows of pod i from the geometry's coefficients (rolling: [h, s x h] z =
        # r phi_dot; lateral: [n, s . h + d] z = -d beta_dot), as in constraint_matrix
        hx, hy = heading(pp[i, P_ALPHA], beta[i])
        rw, lw = omega_coefficients(pp[i, P_SX], pp[i, P_SY], pp[i, P_D], hx, hy)
        nx, ny = -hy, hx
        er = hx * z0 + hy * z1 + rw * z2 - pp[i, P_R] * phi_dot[i]
        el = nx * z0 + ny * z1 + lw * z2 + pp[i, P_D] * beta_dot[i]
        ee += er * er + el * el
        g00 += hx * hx + nx * nx
        g01 += hx * hy + nx * ny
        g02 += hx * rw + nx * lw
        g11 += hy * hy + ny * ny
        g12 += hy * rw + ny * lw
        g22 += rw * rw + lw * lw
    sigma2 = noise2 + ee / max(2 * n - 3, 1)
    for j in range(3):
        c0, c1, c2, _ = solve3(g00, g01, g02, g01, g11, g12, g02, g12, g22,
                               1.0 if j == 0 else 0.0, 1.0 if j == 1 else 0.0,
                               1.0 if j == 2 else 0.0)
        cov[0, j], cov[1, j], cov[2, j] = sigma2 * c0, sigma2 * c1, sigma2 * c2
    for a in range(3):  # exactly symmetric
        for b in range(a + 1, 3):
            m = 0.5 * (cov[a, b] + cov[b, a])
            cov[a, b] = m
            cov[b, a] = m


@jit
def _propagate_kernel(pose, pcov, twist, tcov, dt):
    """Advance ``pose`` (3,) and its covariance ``pcov`` (3, 3) in place (class notes)."""
    x, y, th, dx, dy, mid = _arc(pose[0], pose[1], pose[2], twist[0], twist[1], twist[2], dt)
    f = np.eye(3)
    f[0, 2] = -dy  # the displacement turns with the heading: d(X, Y)/d theta = (-dY, dX)
    f[1, 2] = dx
    c, s = math.cos(mid), math.sin(mid)
    b = np.zeros((3, 3))
    b[0, 0], b[0, 1], b[1, 0], b[1, 1], b[2, 2] = c * dt, -s * dt, s * dt, c * dt, dt
    p = f @ pcov @ f.T + b @ tcov @ b.T
    for i in range(3):
        for j in range(3):
            pcov[i, j] = 0.5 * (p[i, j] + p[j, i])
    pose[0], pose[1], pose[2] = x, y, th


def arc_displacement(pose_world, twist_body, dt_s: float) -> np.ndarray:
    """Pose after holding a body twist for ``dt_s`` seconds (exact arc).

    Parameters
    ----------
    pose_world : array_like, shape (3,)
        (X, Y, theta) at the start, m and rad.
    twist_body : array_like, shape (3,)
        (v_x, v_y, omega) in body axes, m/s and rad/s, held over the interval.
    dt_s : float
        Interval, s.

    Returns
    -------
    ndarray, shape (3,)
        (X, Y, theta) at the end; theta is not wrapped (continuous).
    """
    x, y, th = (float(v) for v in pose_world)
    vx, vy, w = (float(v) for v in twist_body)
    return np.array(_arc(x, y, th, vx, vy, w, float(dt_s))[:3])


class WheelOdometry:
    """Dead reckoning from joint measurements, with a covariance from the least-squares residual.

    Parameters
    ----------
    vehicle : Vehicle
    pose_world : array_like, shape (3,)
        Initial (X, Y, theta), m and rad.
    row_noise_mps : float
        Standard deviation sigma_0 of one no-slip row when the wheels agree, m/s (> 0).

    Notes
    -----
    Covariance. The 2N rows G z = y of forward kinematics (rolling: h_i . v + (s_i x h_i) omega =
    r_i phi_dot_i; lateral: n_i . v + (s_i . h_i + d_i) omega = -d_i beta_dot_i; G is the twist
    part of the constraint matrix A(beta), every row in m/s) are treated as a linear regression
    with independent row errors of variance

        sigma^2 = sigma_0^2 + ||e||^2 / max(2N - 3, 1),

    where e = G z_hat - y is the residual vector of the least-squares twist z_hat (its largest
    entry is the ``residual_mps`` of :func:`forward_kinematics`) and 2N - 3 the redundancy.
    The twist covariance is then sigma^2 (G^T G)^-1 (m^2/s^2, rad^2/s^2). The pose covariance
    P (X, Y, theta) is propagated at each update as P <- F P F^T + B Sigma_z B^T with F the
    Jacobian of the arc step with respect to the pose (the heading error rotates the
    displacement) and B = R(theta_mid) dt on (v_x, v_y), dt on omega: the twist errors of
    successive intervals are taken as independent. Consistent wheels (no slip) give the floor
    sigma_0; wheels that disagree (slip, a wrong radius) grow both covariances.

    Attributes
    ----------
    pose_world : ndarray (3,)
        (X, Y, theta) in the odom frame; theta continuous (not wrapped).
    twist_body : ndarray (3,)
        The last least-squares body twist (v_x, v_y, omega).
    residual_mps : float
        Largest no-slip row residual of the last sample, m/s.
    twist_covariance, pose_covariance : ndarray (3, 3)
    updates : int
        Number of :meth:`update` calls since construction or :meth:`reset`.
    """

    def __init__(self, vehicle: Vehicle, pose_world=(0.0, 0.0, 0.0), *,
                 row_noise_mps: float = DEFAULT_ROW_NOISE_MPS):
        if not (math.isfinite(row_noise_mps) and row_noise_mps > 0.0):
            raise ValueError(f"row_noise_mps must be finite and > 0, got {row_noise_mps!r}")
        self.vehicle = vehicle
        self.n_pods = vehicle.n_pods
        self.row_noise_mps = float(row_noise_mps)
        self._pp, _ = pack_vehicle(vehicle)
        self._twist = np.empty((1, 3))
        self._res = np.empty(1)
        # compile (or load from the cache) now, not at the first sample
        zeros = np.zeros(self.n_pods)
        _propagate_kernel(np.zeros(3), np.zeros((3, 3)), np.zeros(3),
                          self.twist(zeros, zeros, zeros)[2], 0.01)
        self.reset(pose_world)

    def reset(self, pose_world=(0.0, 0.0, 0.0)) -> None:
        """Back to ``pose_world`` at rest, with zero covariance."""
        self.pose_world = check_array("pose_world", pose_world, (3,), batch=False).copy()
        self.twist_body = np.zeros(3)
        self.residual_mps = 0.0
        self.twist_covariance = np.zeros((3, 3))
        self.pose_covariance = np.zeros((3, 3))
        self.updates = 0
        self._started = False

    def start(self, beta, beta_dot, phi_dot) -> None:
        """Take the first sample of a stream: its twist and covariance, the pose unchanged.

        There is no interval before the first sample, so nothing is integrated.
        """
        self.twist_body, self.residual_mps, self.twist_covariance = self.twist(
            beta, beta_dot, phi_dot)
        self._started = True

    def twist(self, beta, beta_dot, phi_dot) -> tuple[np.ndarray, float, np.ndarray]:
        """Least-squares twist, its largest residual and its covariance for one sample.

        Parameters
        ----------
        beta, beta_dot, phi_dot : array_like, shape (N,)
            Steering angles (rad), steering rates (rad/s), wheel rates (rad/s).

        Returns
        -------
        twist_body : ndarray (3,)
        residual_mps : float
        covariance : ndarray (3, 3)
            sigma^2 (G^T G)^-1 (class notes).

        Raises
        ------
        ValueError
            Wrong length or non-finite values, naming the argument.
        """
        n = self.n_pods
        beta, beta_dot, phi_dot = (
            np.ascontiguousarray(check_array(name, v, (n,), batch=False))
            for name, v in (("beta", beta), ("beta_dot", beta_dot), ("phi_dot", phi_dot)))
        cov = np.empty((3, 3))
        _sample_kernel(self._pp, beta, beta_dot, phi_dot, self.row_noise_mps**2, self._twist,
                       self._res, cov)
        return self._twist[0].copy(), float(self._res[0]), cov

    def update(self, beta, beta_dot, phi_dot, dt_s: float) -> np.ndarray:
        """Integrate the ``dt_s`` seconds that end at one joint sample.

        The twist held over the interval is the mean of this sample's and the previous one's
        (this sample's alone when it is the first, without :meth:`start`), and so is its
        covariance; ``twist_body`` and ``twist_covariance`` become this sample's.

        Parameters
        ----------
        beta, beta_dot, phi_dot : array_like, shape (N,)
            The sample: steering angles (rad), steering rates (rad/s), wheel rates (rad/s).
        dt_s : float
            Time since the previous sample, s (finite, > 0).

        Returns
        -------
        ndarray (3,)
            The new pose (X, Y, theta) (a copy).

        Raises
        ------
        ValueError
            A non-finite or non-positive ``dt_s``, or a wrong-length / non-finite sample; the
            state is then unchanged.
        """
        try:
            dt = float(dt_s)
        except (TypeError, ValueError):
            raise ValueError(f"dt_s must be a number of seconds, got {dt_s!r}") from None
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt_s must be finite and > 0, got {dt_s!r}")
        twist, residual, cov_z = self.twist(beta, beta_dot, phi_dot)
        held, held_cov = twist, cov_z
        if self._started:  # the interval's mean twist: the mean of the samples at its ends
            held = 0.5 * (self.twist_body + twist)
            held_cov = 0.5 * (self.twist_covariance + cov_z)
        pose, pcov = self.pose_world.copy(), self.pose_covariance.copy()
        _propagate_kernel(pose, pcov, held, held_cov, dt)
        self.pose_covariance = pcov
        self.pose_world = pose
        self.twist_body = twist
        self.residual_mps = residual
        self.twist_covariance = cov_z
        self.updates += 1
        self._started = True
        return pose.copy()
