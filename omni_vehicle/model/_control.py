"""The motor controllers of the compiled stepper: PI velocity loops with motor limits (or the
commanded torques), the steering-angle correction and the projection of the integrators
onto the motion subspace (rows of T, corrected Eq. 6).
"""

from __future__ import annotations

import math

from ._jit import ijit
from ._layout import (
    B_CMD_TS,
    B_CMD_TW,
    B_INT_S,
    B_INT_W,
    B_SP_B,
    B_SP_BD,
    B_SP_PD,
    C_HAS_BSP,
    C_HEAD,
    C_KAW,
    C_KI_S,
    C_KI_W,
    C_KP_S,
    C_KP_W,
    C_KPOS,
    C_LIMIT_TQ,
    C_MODE,
    C_PROJ,
)
from ._linalg import solve3
from ._pack import (
    P_ALPHA,
    P_D,
    P_INVD,
    P_INVR,
    P_STEER_PWR,
    P_STEER_SPD,
    P_STEER_TAU,
    P_SX,
    P_SY,
    P_WHEEL_PWR,
    P_WHEEL_SPD,
    P_WHEEL_TAU,
    W_BD,
    W_HX,
    W_HY,
    W_PD,
    W_TS,
    W_TUS,
    W_TUW,
    W_TW,
)
from .angles import wrap
from .geometry import joint_rate_rows
from .motors import limit_torque, pi_step


@ijit
def _t_rows(pp, pw, i):
    """Pod ``i``'s rows of T at the headings in ``pw`` (geometry.joint_rate_rows)."""
    return joint_rate_rows(pp[i, P_SX], pp[i, P_SY], pp[i, P_D], pp[i, P_INVD], pp[i, P_INVR],
                           pw[W_HX, i], pw[W_HY, i])


@ijit
def _project_integrators(pp, ctrl, pw):
    """Remove the internal (fighting) part of the PI integrators (compiled).

    Joint torques tau act on the body twist through T^T tau, T = d(joint rates)/d(twist)
    (corrected Eq. 6, the joint-rate rows of u = T zeta_dot). Torques in the null space of T^T
    move nothing and only load the multipliers: the pods push against each other. The integrator
    vector I (steer and wheel of every pod) is replaced by its orthogonal projection onto the
    range of T, I <- T (T^T T)^-1 T^T I, which keeps all the integral action that moves the
    vehicle and drops the part that only fights.
    """
    n = pp.shape[0]
    base = C_HEAD
    g00 = g01 = g02 = g11 = g12 = g22 = 0.0
    b0 = b1 = b2 = 0.0
    for i in range(n):
        s0, s1, s2, w0, w1, w2 = _t_rows(pp, pw, i)
        i_s = ctrl[base + B_INT_S * n + i]
        i_w = ctrl[base + B_INT_W * n + i]
        g00 += s0 * s0 + w0 * w0
        g01 += s0 * s1 + w0 * w1
        g02 += s0 * s2 + w0 * w2
        g11 += s1 * s1 + w1 * w1
        g12 += s1 * s2 + w1 * w2
        g22 += s2 * s2 + w2 * w2
        b0 += s0 * i_s + w0 * i_w
        b1 += s1 * i_s + w1 * i_w
        b2 += s2 * i_s + w2 * i_w
    y0, y1, y2, ok = solve3(g00, g01, g02, g01, g11, g12, g02, g12, g22, b0, b1, b2)
    if not ok:
        return
    for i in range(n):
        s0, s1, s2, w0, w1, w2 = _t_rows(pp, pw, i)
        ctrl[base + B_INT_S * n + i] = s0 * y0 + s1 * y1 + s2 * y2
        ctrl[base + B_INT_W * n + i] = w0 * y0 + w1 * y1 + w2 * y2


@ijit
def _clamp(sp, wmax):
    """The setpoint clamp of motors.pi_step."""
    if sp > wmax:
        return wmax
    if sp < -wmax:
        return -wmax
    return sp


@ijit
def _controller(pp, ctrl, pw, dt):
    """Torques held over the next step, into pw[W_TS], pw[W_TW] (joint rates in pw)."""
    n = pp.shape[0]
    torque_mode = ctrl[C_MODE] != 0.0
    limit_tq = ctrl[C_LIMIT_TQ] != 0.0
    has_bsp = ctrl[C_HAS_BSP] != 0.0
    base = C_HEAD
    if not torque_mode and ctrl[C_PROJ] != 0.0:
        _project_integrators(pp, ctrl, pw)
    for i in range(n):
        bd = pw[W_BD, i]
        pd = pw[W_PD, i]
        if torque_mode:
            ts = ctrl[base + B_CMD_TS * n + i]
            tw = ctrl[base + B_CMD_TW * n + i]
            pw[W_TUS, i] = ts
            pw[W_TUW, i] = tw
            if limit_tq:
                ts = limit_torque(ts, bd, pp[i, P_STEER_TAU], pp[i, P_STEER_SPD],
                                  pp[i, P_STEER_PWR])
                tw = limit_torque(tw, pd, pp[i, P_WHEEL_TAU], pp[i, P_WHEEL_SPD],
                                  pp[i, P_WHEEL_PWR])
        else:
            sp_b = ctrl[base + B_SP_BD * n + i]
            if has_bsp:
                beta = math.atan2(pw[W_HY, i], pw[W_HX, i]) - pp[i, P_ALPHA]
                sp_b += ctrl[C_KPOS] * wrap(ctrl[base + B_SP_B * n + i] - beta)
            # The unlimited outputs (kp e + integrator), for the implicit proportional terms
            # of a mixed step (contact.py); the same arithmetic as pi_step.
            pw[W_TUS, i] = ctrl[C_KP_S] * (_clamp(sp_b, pp[i, P_STEER_SPD]) - bd) \
                + ctrl[base + B_INT_S * n + i]
            pw[W_TUW, i] = ctrl[C_KP_W] * (_clamp(ctrl[base + B_SP_PD * n + i],
                                                  pp[i, P_WHEEL_SPD]) - pd) \
                + ctrl[base + B_INT_W * n + i]
            ts, ctrl[base + B_INT_S * n + i] = pi_step(
                sp_b, bd, ctrl[base + B_INT_S * n + i], ctrl[C_KP_S], ctrl[C_KI_S],
                ctrl[C_KAW], pp[i, P_STEER_TAU], pp[i, P_STEER_SPD], pp[i, P_STEER_PWR], dt)
            tw, ctrl[base + B_INT_W * n + i] = pi_step(
                ctrl[base + B_SP_PD * n + i], pd, ctrl[base + B_INT_W * n + i], ctrl[C_KP_W],
                ctrl[C_KI_W], ctrl[C_KAW], pp[i, P_WHEEL_TAU], pp[i, P_WHEEL_SPD],
                pp[i, P_WHEEL_PWR], dt)
        pw[W_TS, i] = ts
        pw[W_TW, i] = tw
