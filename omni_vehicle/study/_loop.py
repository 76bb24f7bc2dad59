"""The offline closed loop's period sequence, compiled (private to :mod:`.runner`).

One call runs a whole scenario: per control period the plant's ``steps`` model steps
(:func:`omni_vehicle.model._stepper.advance`, what :meth:`Simulator.step` calls), the record of
the plant's outputs, the maneuver tick (:func:`~omni_vehicle.control.kernels.heading_at`,
:func:`~omni_vehicle.control.kernels.scenario_command`) and the kinematics tick
(:func:`~omni_vehicle.control.kernels.limit_twist`), then the setpoints for the next period,
in the order :func:`omni_vehicle.study.runner.run_closed_loop` documents. The per-tick kernels
are the ones the nodes call, so this is the nodes' logic without Python between the ticks.
"""

from __future__ import annotations

import numpy as np

from omni_vehicle.control.kernels import (
    heading_at,
    heading_on_odom,
    heading_start,
    limit_twist,
    odom_yaw,
    scenario_command,
)
from omni_vehicle.model._jit import jit
from omni_vehicle.model._layout import B_SP_BD, B_SP_PD, C_HEAD, STATUS_NONFINITE, buffer_layout
from omni_vehicle.model._stepper import advance

#: Status when the preallocated record was too short (a bug, never a user error).
STATUS_RECORD_FULL = 100


@jit
def closed_loop(pp, vp, buf, dt, steps, period_ns, t0_ns, end_s, period_s,
                tab, shape, duration, hs, hstamp, uses_odom, source_is_odom, timeout_ns,
                limits, rows, beta_r, phi_r, u_r, pose_r, table_r, cmd_r, lim_r):
    """Run periods until the maneuver tick's scenario time reaches ``end_s``.

    ``limits`` is (max linear accel, max angular accel, max wheel speed, max steer rate);
    ``rows`` the output rows recorded into ``table_r`` (K, N, F). Records per period k: beta,
    phi, u, pose (yaw through the odometry quaternion), the output rows, the command and the
    executed twist. Returns ``(status, periods)``: the model's status (0 ok) or
    :data:`STATUS_RECORD_FULL`, and the number of periods recorded.
    """
    n = pp.shape[0]
    o_x, o_ctrl, o_u, o_out = buffer_layout(n)[:4]
    o_bd = o_ctrl + C_HEAD + B_SP_BD * n
    o_pd = o_ctrl + C_HEAD + B_SP_PD * n
    nu = 3 + 2 * n
    previous = np.zeros(3)
    target = np.zeros(3)
    twist = np.empty(3)
    beta_dot = np.empty(n)
    phi_dot = np.empty(n)
    max_lin, max_ang, max_wheel, max_steer = limits[0], limits[1], limits[2], limits[3]
    kmax = beta_r.shape[0]
    t_ns = 0
    k = 0
    while True:
        if k >= kmax:
            return STATUS_RECORD_FULL, k
        status = advance(pp, vp, buf, dt, steps)
        if status != 0:
            return status, k
        t_ns += period_ns
        # the plant's outputs for t
        for i in range(n):
            beta_r[k, i] = buf[o_x + 3 + i]
            phi_r[k, i] = buf[o_x + 3 + n + i]
        for j in range(nu):
            u_r[k, j] = buf[o_u + j]
        yaw = odom_yaw(buf[o_x + 2])
        pose_r[k, 0] = buf[o_x]
        pose_r[k, 1] = buf[o_x + 1]
        pose_r[k, 2] = yaw
        for f in range(rows.shape[0]):
            for i in range(n):
                table_r[k, i, f] = buf[o_out + rows[f] * n + i]
        # the maneuver's tick at t
        heading_on_odom(hs, hstamp, yaw, t_ns)
        if t_ns == t0_ns:
            heading_start(hs)
        t_s = (t_ns - t0_ns) * 1e-9
        cx, cy, cw = 0.0, 0.0, 0.0
        if 0.0 <= t_s < duration:
            theta, _ = heading_at(hs, hstamp, uses_odom, source_is_odom, timeout_ns, tab, shape,
                                  duration, t_s, t_ns)
            cx, cy, cw = scenario_command(tab, shape, duration, t_s, theta)
        cmd_r[k, 0] = cx
        cmd_r[k, 1] = cy
        cmd_r[k, 2] = cw
        # the kinematics tick at t: last tick's command, limited at beta(t)
        _, _, ok = limit_twist(pp, previous, target, beta_r[k], period_s, max_lin, max_ang,
                               max_wheel, max_steer, twist, beta_dot, phi_dot)
        if not ok:
            return STATUS_NONFINITE, k
        target[0], target[1], target[2] = cx, cy, cw
        for j in range(3):
            previous[j] = twist[j]
            lim_r[k, j] = twist[j]
        k += 1
        if t_s >= end_s:
            return 0, k
        for i in range(n):
            buf[o_bd + i] = beta_dot[i]
            buf[o_pd + i] = phi_dot[i]


def record_rows(fields: tuple[str, ...]) -> np.ndarray:
    """Output rows of ``fields`` in the stepper's output block (int64 array)."""
    from omni_vehicle.model._layout import OUT_FIELDS

    return np.array([OUT_FIELDS.index(f) for f in fields], dtype=np.int64)
