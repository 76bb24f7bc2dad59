"""Compiled fixed-step integrator of the whole vehicle (controllers, loads, tire, dynamics).

One call advances ``nsteps`` steps of RK4 on the reduced state
``x = [X, Y, theta, beta (N), phi (N), v_x, v_y, omega]``; joint rates are recomputed from the
twist through the constraints (u = T zeta_dot), so the constraint residual stays at round-off
and no Baumgarte term is needed. Motor torques come from the PI loops (or the torque commands)
at the start of each step and are held over it (zero-order hold), and so are the wheel loads
and the load-dependent tire terms (one cube root per wheel per step); the rate-dependent tire
terms, the external wrench and the twist-space dynamics (``dynamics.reduced_core``) are
evaluated at every RK4 stage. sin/cos are called once per step: the stages rotate the step's
reference headings by the small angle increment (``_rotate``).

Costs are O(N) per step with no allocation; a single vehicle keeps its scratch in its own
buffer, a batch shares one scratch buffer per worker thread.
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import ijit, jit
from ._linalg import solve3
from ._pack import (
    NPW,
    P_ALPHA,
    P_D,
    P_INVD,
    P_INVR,
    P_KFRIC,
    P_KROLL,
    P_KSHEAR,
    P_KX0,
    P_R,
    P_STEER_PWR,
    P_STEER_SPD,
    P_STEER_TAU,
    P_SX,
    P_SY,
    P_WHEEL_PWR,
    P_WHEEL_SPD,
    P_WHEEL_TAU,
    V_EPS,
    V_MU,
    W_B0,
    W_BD,
    W_C0,
    W_FZ,
    W_HX,
    W_HY,
    W_KFRIC,
    W_KROLL,
    W_KSHEAR,
    W_LL,
    W_LR,
    W_PD,
    W_S0,
    W_TH,
    W_THC,
    W_TROLL,
    W_TS,
    W_TTURN,
    W_TW,
)
from .dynamics import reduced_core
from .geometry import heading, joint_rate_rows, joint_rates, omega_coefficients
from .loads import loads_from_headings
from .motors import limit_torque, pi_step
from .tire import load_constants, resistance_from_constants

# -- controller / command array (1D) ---------------------------------------------------------
C_MODE = 0  # 0 velocity (PI loops), 1 torque
C_WFRAME = 1  # wrench frame: 0 body, 1 world
C_HAS_BSP = 2  # 1 if steering-angle setpoints are active
C_RESIST = 3  # 1: tire resistance on
C_FX = 4
C_FY = 5
C_MZ = 6
C_KP_S = 7
C_KI_S = 8
C_KP_W = 9
C_KI_W = 10
C_KAW = 11
C_KPOS = 12
C_LIMIT_TQ = 13
C_PROJ = 14  # 1: project the integrators onto the motion subspace (no internal torque)
C_HEAD = 15
# per-pod blocks after the head: block k occupies [C_HEAD + k N, C_HEAD + (k + 1) N)
B_INT_S = 0  # steering integrator, N m
B_INT_W = 1  # wheel integrator, N m
B_SP_BD = 2  # steering-rate setpoint, rad/s
B_SP_PD = 3  # wheel-rate setpoint, rad/s
B_SP_B = 4  # steering-angle setpoint, rad
B_CMD_TS = 5  # commanded steering torque (torque mode), N m
B_CMD_TW = 6  # commanded wheel torque (torque mode), N m
N_BLOCKS = 7


def ctrl_size(n: int) -> int:
    """Length of the controller/command array for N pods."""
    return C_HEAD + N_BLOCKS * n


# -- output rows (NOUT, N) -------------------------------------------------------------------
OUT_FIELDS = (
    "lambda_roll_N",
    "lambda_lat_N",
    "normal_load_N",
    "ground_force_N",
    "friction_limit_N",
    "traction_utilization",
    "rolling_resistance_Nm",
    "turning_resistance_Nm",
    "tau_steer_Nm",
    "tau_wheel_Nm",
    "power_steer_W",
    "power_wheel_W",
)
O_RESID = len(OUT_FIELDS)  # constraint residual in column 0
NOUT = O_RESID + 1

STATUS_OK = 0
STATUS_SINGULAR = 1
STATUS_NONFINITE = 2


@ijit
def buffer_layout(n):
    """Offsets of one vehicle's persistent buffer and of the scratch a step needs.

    Persistent: ``x | ctrl | u | out``; scratch: ``pw (NPW x N) | acc (3 + 2N) | 4 x S`` (RK4
    stages). The scratch carries nothing from one call to the next, so a batch shares one per
    thread. Returns ``(o_x, o_ctrl, o_u, o_out, persistent_size, o_pw, o_acc, o_rk,
    scratch_size)``, scratch offsets relative to its start (also used from Python: one
    definition of the layout).
    """
    s = 6 + 2 * n
    o_x = 0
    o_ctrl = o_x + s
    o_u = o_ctrl + C_HEAD + N_BLOCKS * n
    o_out = o_u + 3 + 2 * n
    persistent = o_out + NOUT * n
    o_pw = 0
    o_acc = o_pw + NPW * n
    o_rk = o_acc + 3 + 2 * n
    scratch = o_rk + 4 * s
    return o_x, o_ctrl, o_u, o_out, persistent, o_pw, o_acc, o_rk, scratch


@ijit
def _rotate(c0, s0, dl):
    """(cos, sin) of (a + dl) from (cos a, sin a) = (c0, s0), Taylor in dl (|dl| < 0.05).

    The truncation error is below dl^9 / 9! < 1e-17: exact to double precision, without
    calling sin/cos at every RK4 stage.
    """
    d2 = dl * dl
    # Horner form with constant reciprocals (folded at compile time: no divisions at run time).
    cd = 1.0 - d2 * (0.5 - d2 * ((1.0 / 24.0) - d2 * ((1.0 / 720.0) - d2 * (1.0 / 40320.0))))
    sd = dl * (1.0 - d2 * ((1.0 / 6.0) - d2 * ((1.0 / 120.0) - d2 * ((1.0 / 5040.0)
                                                                      - d2 * (1.0 / 362880.0)))))
    return c0 * cd - s0 * sd, s0 * cd + c0 * sd


@ijit
def _kinematics_at(pp, x, pw, mode):
    """Headings and joint rates (u = T zeta_dot) at state x, into pw.

    mode 0: exact sin/cos, stored as the step's reference; mode 1: rotate the reference by
    delta = beta - beta_ref (:func:`_rotate`; RK4 stages move beta by at most dt |beta_dot|),
    exact if |delta| >= 0.05 rad. The same for the body heading theta (row W_TH).
    """
    n = pp.shape[0]
    th = x[2]
    if mode == 1 and abs(th - pw[W_TH, 2]) < 0.05:
        pw[W_THC, 0], pw[W_THC, 1] = _rotate(pw[W_TH, 0], pw[W_TH, 1], th - pw[W_TH, 2])
    else:
        pw[W_THC, 0] = math.cos(th)
        pw[W_THC, 1] = math.sin(th)
        if mode == 0:
            pw[W_TH, 0] = pw[W_THC, 0]
            pw[W_TH, 1] = pw[W_THC, 1]
            pw[W_TH, 2] = th
    vx = x[3 + 2 * n]
    vy = x[4 + 2 * n]
    w = x[5 + 2 * n]
    for i in range(n):
        b = x[3 + i]
        if mode == 1 and abs(b - pw[W_B0, i]) < 0.05:
            hx, hy = _rotate(pw[W_C0, i], pw[W_S0, i], b - pw[W_B0, i])
        else:
            hx, hy = heading(pp[i, P_ALPHA], b)
            if mode == 0:
                pw[W_C0, i] = hx
                pw[W_S0, i] = hy
                pw[W_B0, i] = b
        pw[W_HX, i] = hx
        pw[W_HY, i] = hy
        pw[W_BD, i], pw[W_PD, i] = joint_rates(pp[i, P_SX], pp[i, P_SY], pp[i, P_D],
                                               pp[i, P_INVD], pp[i, P_INVR], hx, hy, vx, vy, w)


@ijit
def _hold_loads(pp, vp, pw):
    """Wheel loads (Eq. 21) and the load-dependent tire terms at the step's start (held)."""
    loads_from_headings(pp, vp, pw)
    for i in range(pp.shape[0]):
        pw[W_KROLL, i], pw[W_KFRIC, i], pw[W_KSHEAR, i] = load_constants(
            pp[i, P_KX0], pp[i, P_KROLL], pp[i, P_KFRIC], pp[i, P_KSHEAR], pw[W_FZ, i])


@ijit
def _rhs(pp, vp, x, ctrl, dx, acc, pw, kin_mode, want_lambda):
    """dx/dt at state x with the torques held in pw[W_TS], pw[W_TW]; returns ok.

    kin_mode: 0/1 as in :func:`_kinematics_at`; 2: pw already holds the kinematics of x.
    The tire resistances use the rates of x and the load terms held for the step.
    """
    n = pp.shape[0]
    if kin_mode != 2:
        _kinematics_at(pp, x, pw, kin_mode)
    vx = x[3 + 2 * n]
    vy = x[4 + 2 * n]
    w = x[5 + 2 * n]
    eps = vp[V_EPS]
    if ctrl[C_RESIST] != 0.0:
        for i in range(n):
            # The turning moment opposes the pod's absolute yaw rate omega + beta_dot_i.
            pw[W_TROLL, i], pw[W_TTURN, i] = resistance_from_constants(
                pw[W_KROLL, i], pw[W_KFRIC, i], pw[W_KSHEAR, i], pw[W_PD, i], w + pw[W_BD, i],
                eps)
    else:
        for i in range(n):
            pw[W_TROLL, i] = 0.0
            pw[W_TTURN, i] = 0.0
    cth = pw[W_THC, 0]  # cos / sin of x's theta (set by _kinematics_at)
    sth = pw[W_THC, 1]
    fx = ctrl[C_FX]
    fy = ctrl[C_FY]
    if ctrl[C_WFRAME] != 0.0:
        fx, fy = cth * fx + sth * fy, -sth * fx + cth * fy
    ok = reduced_core(pp, vp, pw, vx, vy, w, fx, fy, ctrl[C_MZ], want_lambda, acc)
    dx[0] = cth * vx - sth * vy
    dx[1] = sth * vx + cth * vy
    dx[2] = w
    for i in range(n):
        dx[3 + i] = pw[W_BD, i]
        dx[3 + n + i] = pw[W_PD, i]
    dx[3 + 2 * n] = acc[0]
    dx[4 + 2 * n] = acc[1]
    dx[5 + 2 * n] = acc[2]
    return ok


@ijit
def _write_outputs(pp, vp, x, pw, out):
    """Fill the output rows from pw (kinematics, loads, tire, multipliers of state x)."""
    n = pp.shape[0]
    mu = vp[V_MU]
    vx = x[3 + 2 * n]
    vy = x[4 + 2 * n]
    w = x[5 + 2 * n]
    resid = 0.0
    for i in range(n):
        lr = pw[W_LR, i]
        ll = pw[W_LL, i]
        fz = pw[W_FZ, i]
        g = math.sqrt(lr * lr + ll * ll)
        lim = mu * fz if fz > 0.0 else 0.0
        if lim > 0.0:
            util = g / lim
        elif g > 0.0:
            util = np.inf  # a lifted wheel that still carries ground force
        else:
            util = 0.0
        bd = pw[W_BD, i]
        pd = pw[W_PD, i]
        out[0, i] = lr
        out[1, i] = ll
        out[2, i] = fz
        out[3, i] = g
        out[4, i] = lim
        out[5, i] = util
        out[6, i] = pw[W_TROLL, i]
        out[7, i] = pw[W_TTURN, i]
        out[8, i] = pw[W_TS, i]
        out[9, i] = pw[W_TW, i]
        out[10, i] = pw[W_TS, i] * bd
        out[11, i] = pw[W_TW, i] * pd
        hx = pw[W_HX, i]
        hy = pw[W_HY, i]
        rw, lw = omega_coefficients(pp[i, P_SX], pp[i, P_SY], pp[i, P_D], hx, hy)
        er = hx * vx + hy * vy + w * rw - pp[i, P_R] * pd
        el = -hy * vx + hx * vy + w * lw + pp[i, P_D] * bd
        resid = max(resid, abs(er), abs(el))
    out[O_RESID, 0] = resid
    for i in range(1, n):
        out[O_RESID, i] = 0.0


@ijit
def _wrap(a):
    """Wrap an angle to (-pi, pi]."""
    if -math.pi < a <= math.pi:
        return a
    a -= 2.0 * math.pi * math.floor((a + math.pi) / (2.0 * math.pi))  # now in [-pi, pi)
    if a <= -math.pi:
        a += 2.0 * math.pi
    return a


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
            if limit_tq:
                ts = limit_torque(ts, bd, pp[i, P_STEER_TAU], pp[i, P_STEER_SPD],
                                  pp[i, P_STEER_PWR])
                tw = limit_torque(tw, pd, pp[i, P_WHEEL_TAU], pp[i, P_WHEEL_SPD],
                                  pp[i, P_WHEEL_PWR])
        else:
            sp_b = ctrl[base + B_SP_BD * n + i]
            if has_bsp:
                beta = math.atan2(pw[W_HY, i], pw[W_HX, i]) - pp[i, P_ALPHA]
                sp_b += ctrl[C_KPOS] * _wrap(ctrl[base + B_SP_B * n + i] - beta)
            ts, ctrl[base + B_INT_S * n + i] = pi_step(
                sp_b, bd, ctrl[base + B_INT_S * n + i], ctrl[C_KP_S], ctrl[C_KI_S],
                ctrl[C_KAW], pp[i, P_STEER_TAU], pp[i, P_STEER_SPD], pp[i, P_STEER_PWR], dt)
            tw, ctrl[base + B_INT_W * n + i] = pi_step(
                ctrl[base + B_SP_PD * n + i], pd, ctrl[base + B_INT_W * n + i], ctrl[C_KP_W],
                ctrl[C_KI_W], ctrl[C_KAW], pp[i, P_WHEEL_TAU], pp[i, P_WHEEL_SPD],
                pp[i, P_WHEEL_PWR], dt)
        pw[W_TS, i] = ts
        pw[W_TW, i] = tw


@jit
def advance(pp, vp, buf, dt, nsteps):
    """Advance one vehicle whose buffer is ``persistent | scratch`` (:func:`buffer_layout`)."""
    n = pp.shape[0]
    p = buffer_layout(n)[4]
    return advance_core(pp, vp, buf[:p], buf[p:], dt, nsteps)


@jit
def advance_core(pp, vp, state, scratch, dt, nsteps):
    """Advance one vehicle ``nsteps`` steps of ``dt``.

    ``state`` is its persistent buffer, ``scratch`` any free buffer of the scratch size
    (:func:`buffer_layout`). The outputs describe the start of the last step (state, held
    torques, loads, tire, multipliers there: one consistent sample); with ``nsteps = 0`` they
    describe the current state with zero torque. ``u`` is written for the final state. Returns
    a status: 0 ok, 1 singular mass matrix, 2 non-finite state (the state is then left at the
    start of the failing step).
    """
    n = pp.shape[0]
    s = 6 + 2 * n
    o_x, o_ctrl, o_u, o_out, o_end, o_pw, o_acc, o_rk, _ = buffer_layout(n)
    x = state[o_x:o_x + s]
    ctrl = state[o_ctrl:o_u]
    u = state[o_u:o_out]
    out = state[o_out:o_end].reshape((NOUT, n))
    pw = scratch[o_pw:o_acc].reshape((NPW, n))
    acc = scratch[o_acc:o_rk]
    x0 = scratch[o_rk:o_rk + s]
    xt = scratch[o_rk + s:o_rk + 2 * s]
    ksum = scratch[o_rk + 2 * s:o_rk + 3 * s]
    dx = scratch[o_rk + 3 * s:o_rk + 4 * s]
    status = STATUS_OK
    if nsteps == 0:
        for i in range(n):
            pw[W_TS, i] = 0.0
            pw[W_TW, i] = 0.0
        _kinematics_at(pp, x, pw, 0)
        _hold_loads(pp, vp, pw)
        if not _rhs(pp, vp, x, ctrl, dx, acc, pw, 2, True):
            status = STATUS_SINGULAR
        _write_outputs(pp, vp, x, pw, out)
    for k in range(nsteps):
        last = k == nsteps - 1
        _kinematics_at(pp, x, pw, 0)
        _hold_loads(pp, vp, pw)
        _controller(pp, ctrl, pw, dt)
        for j in range(s):
            x0[j] = x[j]
            xt[j] = x[j]
            ksum[j] = 0.0
        # Classical RK4; one call site of _rhs keeps the inlined code small.
        ok = True
        for stage in range(4):
            first = stage == 0
            ok &= _rhs(pp, vp, xt, ctrl, dx, acc, pw, 2 if first else 1, first and last)
            if first and last:
                _write_outputs(pp, vp, x0, pw, out)
            if stage == 0 or stage == 3:
                weight = 1.0
            else:
                weight = 2.0
            if stage < 2:
                frac = 0.5 * dt
            else:
                frac = dt
            for j in range(s):
                ksum[j] += weight * dx[j]
                xt[j] = x0[j] + frac * dx[j]
        fin = 0.0
        for j in range(s):
            x[j] = x0[j] + (dt / 6.0) * ksum[j]
            fin += x[j]
        if not ok or not math.isfinite(fin):
            status = STATUS_SINGULAR if not ok else STATUS_NONFINITE
            for j in range(s):
                x[j] = x0[j]
            _kinematics_at(pp, x, pw, 0)
            break
        if last:
            # Joint rates of the final state (u = T zeta_dot), before wrapping beta so the
            # step's sin/cos reference applies.
            _kinematics_at(pp, x, pw, 1)
        for i in range(n):
            x[3 + i] = _wrap(x[3 + i])
    u[0] = x[3 + 2 * n]
    u[1] = x[4 + 2 * n]
    u[2] = x[5 + 2 * n]
    for i in range(n):
        u[3 + i] = pw[W_BD, i]
        u[3 + n + i] = pw[W_PD, i]
    return status


@jit
def advance_many(pp, vp, bufs, scratch, dt, nsteps, status, start, stop):
    """:func:`advance_core` for members ``start..stop-1`` of a batch (B, persistent size).

    ``scratch`` is this caller's own scratch buffer. Compiled with ``nogil``: the batch
    simulator runs one call per worker thread on disjoint member ranges, in parallel.
    """
    for b in range(start, stop):
        status[b] = advance_core(pp, vp, bufs[b], scratch, dt, nsteps)
