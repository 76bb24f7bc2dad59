"""Commanded trajectory and tracking error from recorded twists and odometry (numpy only).

The commanded (target) trajectory of Fig. 14, 17, 18 and 19 is the integral of the recorded
``cmd_vel`` body twists with the *commanded* heading (the integral of the commanded yaw rate),
started at the first measured pose (the origin without odometry). Each command is held until
the next one (zero-order hold, as the kinematics node applies it) and integrated exactly on
SE(2) (a straight line or a circular arc per hold); a command older than ``cmd_timeout_s`` counts
as zero, like a velocity controller's command timeout. For a scenario with world-frame segments
whose body twist was computed from the measured heading, the commanded heading differs from the
measured one by the heading error, so the target path is the path the commands describe, not the
scenario file's.
"""

from __future__ import annotations

import math

import numpy as np

from omni_vehicle.model.angles import wrap_angle  # the model's one wrap, (-pi, pi]


def _increment(twist_body: np.ndarray, dt: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """World pose increments of constant body twists held for ``dt`` from heading ``theta``.

    Parameters
    ----------
    twist_body : ndarray, shape (M, 3)
    dt : ndarray, shape (M,)
        Hold times, s (>= 0).
    theta : ndarray, shape (M,)
        Heading at the start of each hold, rad.

    Returns
    -------
    ndarray, shape (M, 3)
        (dX, dY, dtheta): the SE(2) exponential, exact for any yaw rate (no small-angle error).
    """
    vx, vy, w = twist_body[:, 0], twist_body[:, 1], twist_body[:, 2]
    phi = w * dt
    # sin(phi)/w and (1 - cos(phi))/w written with sinc so that w -> 0 is exact, not 0/0
    a = dt * np.sinc(phi / np.pi)
    b = dt * 0.5 * phi * np.sinc(phi / (2.0 * np.pi)) ** 2
    bx = a * vx - b * vy  # body-frame displacement
    by = b * vx + a * vy
    c, s = np.cos(theta), np.sin(theta)
    return np.column_stack((c * bx - s * by, s * bx + c * by, phi))


def advance_pose(pose0, twist_body, dt_s: float) -> tuple[float, float, float]:
    """The pose after holding one body twist for ``dt_s`` from ``pose0``: the SE(2) exponential
    of :func:`integrate_twist` for one command, on Python floats (a live view advances a path a
    few commands at a time, where numpy's per-call cost would be most of the work).

    ``(1 - cos(phi)) / omega`` is written as ``2 sin^2(phi / 2) / omega`` so that small yaw
    rates lose nothing to cancellation; omega = 0 is the straight line. A test holds it to
    :func:`integrate_twist`.

    Returns
    -------
    tuple of 3 float
        (X, Y, theta): m, m, rad.
    """
    x, y, theta = (float(v) for v in pose0)
    vx, vy, w = (float(v) for v in twist_body)
    dt = float(dt_s)
    phi = w * dt
    if phi == 0.0:
        a, b = dt, 0.0
    else:
        a = dt * math.sin(phi) / phi  # sin(phi) / omega
        sh = math.sin(0.5 * phi)
        b = dt * 2.0 * sh * sh / phi  # (1 - cos(phi)) / omega
    bx = a * vx - b * vy
    by = b * vx + a * vy
    c, s = math.cos(theta), math.sin(theta)
    return x + c * bx - s * by, y + s * bx + c * by, theta + phi


def integrate_twist(
    t_s: np.ndarray,
    twist_body: np.ndarray,
    pose0=(0.0, 0.0, 0.0),
    t_eval: np.ndarray | None = None,
    cmd_timeout_s: float = 0.5,
) -> np.ndarray:
    """Integrate zero-order-held body twists into world poses.

    Parameters
    ----------
    t_s : ndarray, shape (M,)
        Command times, s, non-decreasing.
    twist_body : ndarray, shape (M, 3)
        (v_x, v_y, omega) held from ``t_s[k]`` until ``t_s[k + 1]`` (at most ``cmd_timeout_s``).
    pose0 : array_like, shape (3,)
        (X, Y, theta) at ``t_s[0]`` (and before it: nothing moves before the first command).
    t_eval : ndarray, shape (K,), optional
        Times at which to return the pose; ``t_s`` when None.
    cmd_timeout_s : float
        Longest hold of one command, s; after it the vehicle is taken to stop.

    Returns
    -------
    ndarray, shape (K, 3)
        (X, Y, theta) at ``t_eval``: m, m, rad (theta continuous, not wrapped).
    """
    t = np.asarray(t_s, dtype=float)
    tw = np.asarray(twist_body, dtype=float).reshape(-1, 3)
    pose0 = np.asarray(pose0, dtype=float)
    t_eval = t if t_eval is None else np.asarray(t_eval, dtype=float)
    if t.size == 0:
        return np.tile(pose0, (t_eval.size, 1))
    hold = np.minimum(np.diff(t), cmd_timeout_s)
    # headings at the command times first (yaw increments are independent of position)
    theta = pose0[2] + np.concatenate(([0.0], np.cumsum(tw[:-1, 2] * hold)))
    inc = _increment(tw[:-1], hold, theta[:-1])
    poses = np.empty((t.size, 3))
    poses[0] = pose0
    poses[1:] = pose0 + np.cumsum(inc, axis=0)
    poses[:, 2] = theta
    if t_eval is t or np.array_equal(t_eval, t):
        return poses  # at the command times themselves (what the formula below gives there)
    j = np.searchsorted(t, t_eval, side="right") - 1
    before = j < 0
    j = np.clip(j, 0, t.size - 1)
    dt = np.clip(t_eval - t[j], 0.0, cmd_timeout_s)
    out = poses[j] + _increment(tw[j], dt, poses[j, 2])
    out[before] = pose0
    return out


def tracking_error(pose_world: np.ndarray, pose_cmd: np.ndarray) -> dict[str, np.ndarray]:
    """Tracking error of measured poses against commanded poses at the same times.

    Parameters
    ----------
    pose_world, pose_cmd : ndarray, shape (K, 3)
        Measured and commanded (X, Y, theta).

    Returns
    -------
    dict of str to ndarray, each shape (K,)
        ``x_m``, ``y_m``: world-frame position error (measured - commanded); ``along_m``,
        ``cross_m``: the same in the commanded body axes (x forward, y left); ``position_m``:
        its norm; ``heading_rad``: wrapped heading error in (-pi, pi].
    """
    e = np.asarray(pose_world, dtype=float) - np.asarray(pose_cmd, dtype=float)
    c, s = np.cos(pose_cmd[:, 2]), np.sin(pose_cmd[:, 2])
    return {
        "x_m": e[:, 0],
        "y_m": e[:, 1],
        "along_m": c * e[:, 0] + s * e[:, 1],
        "cross_m": -s * e[:, 0] + c * e[:, 1],
        "position_m": np.hypot(e[:, 0], e[:, 1]),
        "heading_rad": wrap_angle(e[:, 2]),
    }
