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
    NVP,
    P_ALPHA,
    P_D,
    P_INVD,
    P_INVR,
    P_KFRIC,
    P_KROLL,
    P_KSHEAR,
    P_KX0,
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
    V_MUK,
    W_B0,
    W_BD,
    W_BDD,
    W_C0,
    W_CAP,
    W_DS,
    W_DW,
    W_FL,
    W_FR,
    W_FZ,
    W_HX,
    W_HY,
    W_KFRIC,
    W_KROLL,
    W_KSHEAR,
    W_LAML,
    W_LAMR,
    W_LL,
    W_LR,
    W_MU,
    W_MUK,
    W_PD,
    W_PDD,
    W_RB,
    W_RP,
    W_S0,
    W_SL,
    W_SLIDE,
    W_SPL,
    W_SPR,
    W_SR,
    W_TH,
    W_THC,
    W_TROLL,
    W_TS,
    W_TTURN,
    W_TUS,
    W_TUW,
    W_TW,
)
from .contact import NGS, SLIP_TINY_MPS, disc_solve, mixed_core, slip_rows
from .dynamics import reduced_core
from .geometry import contact_point, heading, joint_rate_rows, joint_rates
from .loads import loads_from_headings, transfer_moments
from .motors import limit_torque, pi_step
from .surface import friction_lookup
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
C_CONTACT = 15  # contact model: 0 no_slip (the paper's constraints), 1 friction (contact.py)
C_HEAD = 16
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
    "sliding",
    "slip_velocity_x_mps",
    "slip_velocity_y_mps",
    "friction_power_W",
    "slip_speed_mps",
)
O_RESID = len(OUT_FIELDS)  # constraint residual in column 0
NOUT = O_RESID + 1

# -- friction-state block (persistent, after the outputs) -------------------------------------
# offsets relative to its start, for N pods (functions: numba folds them)


@ijit
def fs_layout(n):
    """Offsets in the friction-state block: ``(jr, energy, mode, lam, acc, size)``.

    jr: joint rates beta_dot (N) then phi_dot (N), the free coordinates of sliding pods (the
    whole u is state; sticking pods' entries equal T zeta_dot). energy (NE = 3 + 2N): motor
    work, external work, tire loss, friction loss per pod, slip distance per pod (J, J, J, J,
    m), integrated with the state. mode (N): 1 sliding. lam (2N): last step's impulses (warm
    start). acc (3): last step's body acceleration (a_x, a_y of O in body axes, yaw
    acceleration) for the lagged load transfer.
    """
    o_jr = 0
    o_e = o_jr + 2 * n
    o_mode = o_e + 3 + 2 * n
    o_lam = o_mode + n
    o_acc = o_lam + 2 * n
    return o_jr, o_e, o_mode, o_lam, o_acc, o_acc + 3


E_MOTOR = 0
E_EXT = 1
E_TIRE = 2
E_FRIC = 3  # + i: friction loss of pod i; E_FRIC + N + i: slip distance of pod i

STATUS_OK = 0
STATUS_SINGULAR = 1
STATUS_NONFINITE = 2


@ijit
def buffer_layout(n):
    """Offsets of one vehicle's persistent buffer and of the scratch a step needs.

    Persistent: ``x | ctrl | u | out | fs`` (fs: :func:`fs_layout`); scratch: ``pw (NPW x N) |
    acc (3 + 2N) | 4 x S (RK4 stages) | 4 x SE (RK4 stages of the extended state of a mixed
    step, SE = S + 2N + NE) | gs (NGS x N)``. The scratch carries nothing from one call to the
    next, so a batch shares one per thread. Returns ``(o_x, o_ctrl, o_u, o_out, persistent_size,
    o_pw, o_acc, o_rk, o_fs, o_xe, o_gs, scratch_size)``, scratch offsets relative to its start
    (also used from Python: one definition of the layout).
    """
    s = 6 + 2 * n
    se = s + 2 * n + 3 + 2 * n
    o_x = 0
    o_ctrl = o_x + s
    o_u = o_ctrl + C_HEAD + N_BLOCKS * n
    o_out = o_u + 3 + 2 * n
    o_fs = o_out + NOUT * n
    persistent = o_fs + fs_layout(n)[5]
    o_pw = 0
    o_acc = o_pw + NPW * n
    o_rk = o_acc + 3 + 2 * n
    o_xe = o_rk + 4 * s
    o_gs = o_xe + 4 * se
    scratch = o_gs + NGS * n
    return o_x, o_ctrl, o_u, o_out, persistent, o_pw, o_acc, o_rk, o_fs, o_xe, o_gs, scratch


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
def _hold_loads(pp, vp, pw, fs, w):
    """Wheel loads (Eq. 21, with the load transfer of the last step's acceleration) and the
    load-dependent tire terms at the step's start (held)."""
    o_acc = fs_layout(pp.shape[0])[4]
    tx, ty = transfer_moments(vp, fs[o_acc], fs[o_acc + 1], fs[o_acc + 2], w)
    loads_from_headings(pp, vp, pw, tx, ty)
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


@jit
def _write_outputs(pp, vp, x, pw, out):
    """Fill the output rows from pw (kinematics, loads, tire, multipliers of state x)."""
    n = pp.shape[0]
    vx = x[3 + 2 * n]
    vy = x[4 + 2 * n]
    w = x[5 + 2 * n]
    resid = 0.0
    for i in range(n):
        lr = pw[W_LR, i]
        ll = pw[W_LL, i]
        fz = pw[W_FZ, i]
        g = math.sqrt(lr * lr + ll * ll)
        lim = pw[W_MU, i] * fz if fz > 0.0 else 0.0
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
        er, el = slip_rows(pp, i, hx, hy, vx, vy, w, bd, pd)
        if pw[W_SLIDE, i] != 0.0:
            # A sliding pod: its rows are its slip velocity, not a residual.
            out[12, i] = 1.0
            out[13, i] = er * hx - el * hy
            out[14, i] = er * hy + el * hx
            out[15, i] = -(pw[W_FR, i] * er + pw[W_FL, i] * el)
            out[16, i] = math.sqrt(er * er + el * el)
        else:
            out[12, i] = 0.0
            out[13, i] = 0.0
            out[14, i] = 0.0
            out[15, i] = 0.0
            out[16, i] = 0.0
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
                sp_b += ctrl[C_KPOS] * _wrap(ctrl[base + B_SP_B * n + i] - beta)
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


@jit
def _friction_at(pp, vp, x, pw):
    """Static / kinetic friction coefficient under each wheel (floor regions), into pw.

    The floor travels at the end of ``vp`` (:func:`with_surface`): R, the (R, 4) region table,
    the (V, 2) vertices; one array argument fewer per call than separate arrays.
    """
    n = pp.shape[0]
    nr = int(vp[NVP]) if vp.shape[0] > NVP else 0
    if nr == 0:
        for i in range(n):
            pw[W_MU, i] = vp[V_MU]
            pw[W_MUK, i] = vp[V_MUK]
        return
    sr = vp[NVP + 1:NVP + 1 + 4 * nr].reshape((nr, 4))
    sv = vp[NVP + 1 + 4 * nr:].reshape((-1, 2))
    c = math.cos(x[2])
    sn = math.sin(x[2])
    for i in range(n):
        px, py = contact_point(pp[i, P_SX], pp[i, P_SY], pp[i, P_D], pw[W_HX, i], pw[W_HY, i])
        pw[W_MU, i], pw[W_MUK, i] = friction_lookup(
            sv, sr, x[0] + c * px - sn * py, x[1] + sn * px + c * py, vp[V_MU], vp[V_MUK])


@ijit
def _wrench_body(ctrl, pw):
    """External wrench in body axes at the state whose cos/sin theta is in pw[W_THC]."""
    fx = ctrl[C_FX]
    fy = ctrl[C_FY]
    if ctrl[C_WFRAME] != 0.0:
        cth = pw[W_THC, 0]
        sth = pw[W_THC, 1]
        fx, fy = cth * fx + sth * fy, -sth * fx + cth * fy
    return fx, fy, ctrl[C_MZ]


@ijit
def _powers(pp, ctrl, pw, vx, vy, w, de):
    """Time derivatives of the energy integrals (fs_layout) at the evaluated state, into de."""
    n = pp.shape[0]
    fx, fy, mz = _wrench_body(ctrl, pw)
    pm = 0.0
    pt = 0.0
    for i in range(n):
        bd = pw[W_BD, i]
        pd = pw[W_PD, i]
        pm += pw[W_TS, i] * bd + pw[W_TW, i] * pd
        pt += pw[W_TROLL, i] * pd + pw[W_TTURN, i] * (w + bd)
        if pw[W_SLIDE, i] != 0.0:
            er, el = slip_rows(pp, i, pw[W_HX, i], pw[W_HY, i], vx, vy, w, bd, pd)
            de[E_FRIC + i] = -(pw[W_FR, i] * er + pw[W_FL, i] * el)
            de[E_FRIC + n + i] = math.sqrt(er * er + el * el)
        else:
            de[E_FRIC + i] = 0.0
            de[E_FRIC + n + i] = 0.0
    de[E_MOTOR] = pm
    de[E_EXT] = fx * vx + fy * vy + mz * w
    de[E_TIRE] = -pt


@jit
def _rhs_mixed(pp, vp, xe, ctrl, dxe, acc, pw):
    """d(xe)/dt of a mixed step, xe = [x | joint rates (2N) | energy (NE)]; returns ok.

    Sticking pods' joint rates follow the twist (u = T zeta_dot); sliding pods' are state.
    Modes (pw[W_SLIDE]), held torques and held friction forces are fixed over the step.
    """
    n = pp.shape[0]
    s = 6 + 2 * n
    th = xe[2]
    pw[W_THC, 0] = math.cos(th)
    pw[W_THC, 1] = math.sin(th)
    vx = xe[3 + 2 * n]
    vy = xe[4 + 2 * n]
    w = xe[5 + 2 * n]
    for i in range(n):
        hx, hy = heading(pp[i, P_ALPHA], xe[3 + i])
        pw[W_HX, i] = hx
        pw[W_HY, i] = hy
        if pw[W_SLIDE, i] != 0.0:
            pw[W_BD, i] = xe[s + i]
            pw[W_PD, i] = xe[s + n + i]
        else:
            pw[W_BD, i], pw[W_PD, i] = joint_rates(pp[i, P_SX], pp[i, P_SY], pp[i, P_D],
                                                   pp[i, P_INVD], pp[i, P_INVR], hx, hy, vx,
                                                   vy, w)
    _resistances(pp, vp, ctrl, pw, w)
    fx, fy, mz = _wrench_body(ctrl, pw)
    ok = mixed_core(pp, vp, pw, vx, vy, w, fx, fy, mz, False, acc)
    cth = pw[W_THC, 0]
    sth = pw[W_THC, 1]
    dxe[0] = cth * vx - sth * vy
    dxe[1] = sth * vx + cth * vy
    dxe[2] = w
    for i in range(n):
        dxe[3 + i] = pw[W_BD, i]
        dxe[3 + n + i] = pw[W_PD, i]
        if pw[W_SLIDE, i] != 0.0:
            dxe[s + i] = pw[W_BDD, i]
            dxe[s + n + i] = pw[W_PDD, i]
        else:
            dxe[s + i] = 0.0
            dxe[s + n + i] = 0.0
    dxe[3 + 2 * n] = acc[0]
    dxe[4 + 2 * n] = acc[1]
    dxe[5 + 2 * n] = acc[2]
    _powers(pp, ctrl, pw, vx, vy, w, dxe[s + 2 * n:])
    return ok


@ijit
def _resistances(pp, vp, ctrl, pw, w):
    """Signed tire resistances at the rates in pw (the turning moment opposes omega + beta_dot)."""
    n = pp.shape[0]
    if ctrl[C_RESIST] != 0.0:
        for i in range(n):
            pw[W_TROLL, i], pw[W_TTURN, i] = resistance_from_constants(
                pw[W_KROLL, i], pw[W_KFRIC, i], pw[W_KSHEAR, i], pw[W_PD, i], w + pw[W_BD, i],
                vp[V_EPS])
    else:
        for i in range(n):
            pw[W_TROLL, i] = 0.0
            pw[W_TTURN, i] = 0.0


@ijit
def _disc_ok(pp, pw):
    """True if every pod's multipliers lie in its static friction disc |lambda| <= mu F_z."""
    for i in range(pp.shape[0]):
        fz = pw[W_FZ, i]
        lim = pw[W_MU, i] * fz if fz > 0.0 else 0.0
        lr = pw[W_LR, i]
        ll = pw[W_LL, i]
        if lr * lr + ll * ll > lim * lim:
            return False
    return True


@jit
def _mixed_step(pp, vp, x, ctrl, fs, pw, acc, xe, gs, dt, want_out, out):
    """One step with at least one pod sliding or about to (contact.py); returns ok.

    1. velocity-level solve of the step's impulses in the friction discs (static mu for pods
       that stick now, kinetic for sliding ones), the motors' proportional terms implicit;
    2. new modes: a pod whose impulse is on its disc with a non-zero end slip slides;
    3. a pod that was sliding and sticks gets the impulse that zeroes its slip now
       (M-orthogonal projection; its energy loss is booked as friction loss);
    4. RK4 of the extended state with the modes, the held torques and the held friction
       forces Lambda / dt of the sliding pods.
    """
    n = pp.shape[0]
    s = 6 + 2 * n
    se = s + 2 * n + 3 + 2 * n
    o_jr, o_e, o_mode, o_lam, _, _ = fs_layout(n)
    vx = x[3 + 2 * n]
    vy = x[4 + 2 * n]
    w = x[5 + 2 * n]
    velocity_mode = ctrl[C_MODE] == 0.0
    _resistances(pp, vp, ctrl, pw, w)
    fx, fy, mz = _wrench_body(ctrl, pw)
    for i in range(n):
        fz = pw[W_FZ, i]
        mu = pw[W_MUK, i] if fs[o_mode + i] != 0.0 else pw[W_MU, i]
        pw[W_CAP, i] = dt * mu * fz if fz > 0.0 else 0.0
        ds = 0.0
        dw = 0.0
        if velocity_mode:
            # Implicit proportional terms: the unlimited PI output at the start, corrected by
            # kp times the rate change over the step (limits applied to that torque below).
            ds = ctrl[C_KP_S]
            dw = ctrl[C_KP_W]
            pw[W_TS, i] = pw[W_TUS, i]
            pw[W_TW, i] = pw[W_TUW, i]
        pw[W_DS, i] = ds
        pw[W_DW, i] = dw
        pw[W_LAMR, i] = fs[o_lam + i]
        pw[W_LAML, i] = fs[o_lam + n + i]
        pw[W_SR, i], pw[W_SL, i] = slip_rows(pp, i, pw[W_HX, i], pw[W_HY, i], vx, vy, w,
                                             pw[W_BD, i], pw[W_PD, i])
    # The predictor must see the torques the step will hold: a joint whose implicit torque
    # would pass a motor limit is held at that limit instead (no damping), and solved again.
    for _ in range(2 * n + 1):
        disc_solve(pp, vp, pw, vx, vy, w, fx, fy, mz, dt, True, gs)
        clipped = False
        for i in range(n):
            if pw[W_DS, i] != 0.0:
                t = pw[W_TUS, i] - pw[W_DS, i] * (pw[W_RB, i] - pw[W_BD, i])
                tl = limit_torque(t, pw[W_BD, i], pp[i, P_STEER_TAU], pp[i, P_STEER_SPD],
                                  pp[i, P_STEER_PWR])
                if tl != t:
                    pw[W_DS, i] = 0.0
                    pw[W_TS, i] = tl
                    clipped = True
            if pw[W_DW, i] != 0.0:
                t = pw[W_TUW, i] - pw[W_DW, i] * (pw[W_RP, i] - pw[W_PD, i])
                tl = limit_torque(t, pw[W_PD, i], pp[i, P_WHEEL_TAU], pp[i, P_WHEEL_SPD],
                                  pp[i, P_WHEEL_PWR])
                if tl != t:
                    pw[W_DW, i] = 0.0
                    pw[W_TW, i] = tl
                    clipped = True
        if not clipped:
            break
    need_projection = False
    for i in range(n):
        lr = pw[W_LAMR, i]
        ll = pw[W_LAML, i]
        fs[o_lam + i] = lr
        fs[o_lam + n + i] = ll
        cap = pw[W_CAP, i]
        spr = pw[W_SPR, i]
        spl = pw[W_SPL, i]
        slides = (cap > 0.0 and lr * lr + ll * ll >= (cap * (1.0 - 1e-9)) ** 2
                  and spr * spr + spl * spl > SLIP_TINY_MPS * SLIP_TINY_MPS) or (
                      cap == 0.0 and spr * spr + spl * spl > SLIP_TINY_MPS * SLIP_TINY_MPS)
        if slides:
            pw[W_SLIDE, i] = 1.0
            pw[W_FR, i] = lr / dt
            pw[W_FL, i] = ll / dt
        else:
            pw[W_SLIDE, i] = 0.0
            pw[W_FR, i] = 0.0
            pw[W_FL, i] = 0.0
            if pw[W_SR, i] * pw[W_SR, i] + pw[W_SL, i] * pw[W_SL, i] > 0.0:
                need_projection = True
        fs[o_mode + i] = pw[W_SLIDE, i]
        # Held torques: the implicit proportional term at the predicted end-of-step rate
        # (within the limits: the loop above made sure).
        if pw[W_DS, i] != 0.0:
            pw[W_TS, i] = pw[W_TUS, i] - pw[W_DS, i] * (pw[W_RB, i] - pw[W_BD, i])
        if pw[W_DW, i] != 0.0:
            pw[W_TW, i] = pw[W_TUW, i] - pw[W_DW, i] * (pw[W_RP, i] - pw[W_PD, i])
    if need_projection:
        for i in range(n):
            pw[W_CAP, i] = 0.0 if pw[W_SLIDE, i] != 0.0 else np.inf
            pw[W_DS, i] = 0.0
            pw[W_DW, i] = 0.0
            pw[W_LAMR, i] = 0.0
            pw[W_LAML, i] = 0.0
        vx, vy, w, _ = disc_solve(pp, vp, pw, vx, vy, w, 0.0, 0.0, 0.0, dt, False, gs)
        x[3 + 2 * n] = vx
        x[4 + 2 * n] = vy
        x[5 + 2 * n] = w
        for i in range(n):
            if pw[W_SLIDE, i] != 0.0:
                pw[W_BD, i] = pw[W_RB, i]
                pw[W_PD, i] = pw[W_RP, i]
                pw[W_SR, i], pw[W_SL, i] = slip_rows(pp, i, pw[W_HX, i], pw[W_HY, i], vx, vy,
                                                     w, pw[W_BD, i], pw[W_PD, i])
            else:
                # Kinetic energy lost in the impulse: -1/2 s . P, exactly (M-orthogonal).
                fs[o_e + E_FRIC + i] += -0.5 * (pw[W_SR, i] * pw[W_LAMR, i]
                                                + pw[W_SL, i] * pw[W_LAML, i])
                pw[W_SR, i] = 0.0
                pw[W_SL, i] = 0.0
                pw[W_BD, i], pw[W_PD, i] = joint_rates(
                    pp[i, P_SX], pp[i, P_SY], pp[i, P_D], pp[i, P_INVD], pp[i, P_INVR],
                    pw[W_HX, i], pw[W_HY, i], vx, vy, w)
    # RK4 on xe = [x | joint rates | energy].
    x0 = xe[0:se]
    xt = xe[se:2 * se]
    ksum = xe[2 * se:3 * se]
    dx = xe[3 * se:4 * se]
    for j in range(s):
        x0[j] = x[j]
    for i in range(n):
        x0[s + i] = pw[W_BD, i]
        x0[s + n + i] = pw[W_PD, i]
    for j in range(3 + 2 * n):
        x0[s + 2 * n + j] = fs[o_e + j]
    for j in range(se):
        xt[j] = x0[j]
        ksum[j] = 0.0
    ok = True
    for stage in range(4):
        ok &= _rhs_mixed(pp, vp, xt, ctrl, dx, acc, pw)
        if stage == 0 and want_out:
            for i in range(n):
                # Reported ground forces: the step's impulses / dt (inside the discs).
                pw[W_LR, i] = fs[o_lam + i] / dt
                pw[W_LL, i] = fs[o_lam + n + i] / dt
            _write_outputs(pp, vp, x0, pw, out)
        weight = 1.0 if stage == 0 or stage == 3 else 2.0
        frac = 0.5 * dt if stage < 2 else dt
        for j in range(se):
            ksum[j] += weight * dx[j]
            xt[j] = x0[j] + frac * dx[j]
    fin = 0.0
    for j in range(se):
        xt[j] = x0[j] + (dt / 6.0) * ksum[j]
        fin += xt[j]
    if not ok or not math.isfinite(fin):
        return ok, False
    for j in range(s):
        x[j] = xt[j]
    for j in range(2 * n):
        fs[o_jr + j] = xt[s + j]
    for j in range(3 + 2 * n):
        fs[o_e + j] = xt[s + 2 * n + j]
    return ok, True


@jit
def _evaluate_now(pp, vp, x, ctrl, fs, pw, acc, out, friction):
    """Outputs at the current state with zero torque (``advance_core`` with nsteps = 0)."""
    n = pp.shape[0]
    status = STATUS_OK
    for i in range(n):
        pw[W_TS, i] = 0.0
        pw[W_TW, i] = 0.0
    _prepare(pp, vp, x, fs, pw, friction)
    # The general mixed solve (one compiled copy; equal to the twist-space solve for
    # sticking pods to round-off): sliding pods report the Coulomb force against their slip.
    _sliding_forces(pp, x, pw)
    _resistances(pp, vp, ctrl, pw, x[5 + 2 * n])
    fx, fy, mz = _wrench_body(ctrl, pw)
    if not mixed_core(pp, vp, pw, x[3 + 2 * n], x[4 + 2 * n], x[5 + 2 * n], fx, fy, mz, True,
                      acc):
        status = STATUS_SINGULAR
    for i in range(n):
        if pw[W_SLIDE, i] != 0.0:
            pw[W_LR, i] = pw[W_FR, i]
            pw[W_LL, i] = pw[W_FL, i]
    _write_outputs(pp, vp, x, pw, out)
    return status


def with_surface(vp, surface):
    """``vp`` with the packed floor appended: [vp | R | regions (R x 4) | vertices (V x 2)].

    An empty floor appends only R = 0; the kernels read the floor from there.
    """
    verts, regions = surface.pack()
    return np.concatenate([vp, [float(regions.shape[0])], regions.ravel(), verts.ravel()])


@jit
def advance(pp, vp, buf, dt, nsteps):
    """Advance one vehicle whose buffer is ``persistent | scratch`` (:func:`buffer_layout`).

    ``vp`` may carry a packed floor at its end (:func:`with_surface`).
    """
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

    With the friction contact model (ctrl[C_CONTACT] = 1) a step in which every pod sticks and
    every multiplier lies inside its static friction disc is exactly the no-slip step below;
    any other step is :func:`_mixed_step`.
    """
    n = pp.shape[0]
    s = 6 + 2 * n
    o_x, o_ctrl, o_u, o_out, _, o_pw, o_acc, o_rk, o_fs, o_xe, o_gs, _ = buffer_layout(n)
    o_jr, o_e, o_mode, _, o_bacc, _ = fs_layout(n)
    ne = 3 + 2 * n
    x = state[o_x:o_x + s]
    ctrl = state[o_ctrl:o_u]
    u = state[o_u:o_out]
    out = state[o_out:o_fs].reshape((NOUT, n))
    fs = state[o_fs:o_end_fs(o_fs, n)]
    pw = scratch[o_pw:o_acc].reshape((NPW, n))
    acc = scratch[o_acc:o_rk]
    x0 = scratch[o_rk:o_rk + s]
    xt = scratch[o_rk + s:o_rk + 2 * s]
    ksum = scratch[o_rk + 2 * s:o_rk + 3 * s]
    dx = scratch[o_rk + 3 * s:o_rk + 4 * s]
    # energy integrals of a no-slip step: RK4 sums in the (unused) extended-state scratch
    e0 = scratch[o_xe:o_xe + ne]
    esum = scratch[o_xe + ne:o_xe + 2 * ne]
    de = scratch[o_xe + 2 * ne:o_xe + 3 * ne]
    xe = scratch[o_xe:o_gs]
    gs = scratch[o_gs:o_gs + NGS * n].reshape((NGS, n))
    friction = ctrl[C_CONTACT] != 0.0
    status = STATUS_OK
    if nsteps == 0:
        status = _evaluate_now(pp, vp, x, ctrl, fs, pw, acc, out, friction)
    for k in range(nsteps):
        last = k == nsteps - 1
        vx0 = x[3 + 2 * n]
        vy0 = x[4 + 2 * n]
        w0 = x[5 + 2 * n]
        _prepare(pp, vp, x, fs, pw, friction)
        _controller(pp, ctrl, pw, dt)
        mixed = friction and _any_sliding(fs, n)
        ok = True
        good = True
        if not mixed:
            for j in range(s):
                x0[j] = x[j]
                xt[j] = x[j]
                ksum[j] = 0.0
            for j in range(ne):
                e0[j] = fs[o_e + j]
                esum[j] = 0.0
            # Classical RK4; one call site of _rhs keeps the inlined code small.
            for stage in range(4):
                first = stage == 0
                ok &= _rhs(pp, vp, xt, ctrl, dx, acc, pw, 2 if first else 1,
                           first and (last or friction))
                if first and friction and not _disc_ok(pp, pw):
                    mixed = True  # a multiplier left its disc: this step slides
                    break
                if first and last:
                    _write_outputs(pp, vp, x0, pw, out)
                _powers(pp, ctrl, pw, xt[3 + 2 * n], xt[4 + 2 * n], xt[5 + 2 * n], de)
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
                for j in range(ne):
                    esum[j] += weight * de[j]
            if not mixed:
                fin = 0.0
                for j in range(s):
                    x[j] = x0[j] + (dt / 6.0) * ksum[j]
                    fin += x[j]
                good = math.isfinite(fin)
                if ok and good:
                    for j in range(ne):
                        fs[o_e + j] = e0[j] + (dt / 6.0) * esum[j]
        if mixed:
            # Restore the step's start (the first stage moved the headings in pw).
            _kinematics_at(pp, x, pw, 0)
            _slide_rates(fs, pw, n)
            ok, good = _mixed_step(pp, vp, x, ctrl, fs, pw, acc, xe, gs, dt, last, out)
        if not ok or not good:
            status = STATUS_SINGULAR if not ok else STATUS_NONFINITE
            if not mixed:
                for j in range(s):
                    x[j] = x0[j]
            _kinematics_at(pp, x, pw, 0)
            break
        # The body's acceleration over the step, for the next step's load transfer.
        fs[o_bacc] = (x[3 + 2 * n] - vx0) / dt - w0 * vy0
        fs[o_bacc + 1] = (x[4 + 2 * n] - vy0) / dt + w0 * vx0
        fs[o_bacc + 2] = (x[5 + 2 * n] - w0) / dt
        if last:
            # Joint rates of the final state (u = T zeta_dot), before wrapping beta so the
            # step's sin/cos reference applies.
            _kinematics_at(pp, x, pw, 0 if mixed else 1)
        for i in range(n):
            x[3 + i] = _wrap(x[3 + i])
    u[0] = x[3 + 2 * n]
    u[1] = x[4 + 2 * n]
    u[2] = x[5 + 2 * n]
    for i in range(n):
        if friction and fs[o_mode + i] != 0.0:
            u[3 + i] = fs[o_jr + i]
            u[3 + n + i] = fs[o_jr + n + i]
        else:
            u[3 + i] = pw[W_BD, i]
            u[3 + n + i] = pw[W_PD, i]
            fs[o_jr + i] = pw[W_BD, i]
            fs[o_jr + n + i] = pw[W_PD, i]
    return status


@ijit
def o_end_fs(o_fs, n):
    """End of the friction-state block."""
    return o_fs + fs_layout(n)[5]


@ijit
def _any_sliding(fs, n):
    o_mode = fs_layout(n)[2]
    for i in range(n):
        if fs[o_mode + i] != 0.0:
            return True
    return False


@ijit
def _slide_rates(fs, pw, n):
    """Modes into pw[W_SLIDE]; sliding pods' joint rates from the state into pw."""
    o_jr, _, o_mode, _, _, _ = fs_layout(n)
    for i in range(n):
        sl = fs[o_mode + i]
        pw[W_SLIDE, i] = sl
        if sl != 0.0:
            pw[W_BD, i] = fs[o_jr + i]
            pw[W_PD, i] = fs[o_jr + n + i]


@jit
def _prepare(pp, vp, x, fs, pw, friction):
    """Start of a step: kinematics, modes and free rates, held loads and floor friction."""
    n = pp.shape[0]
    _kinematics_at(pp, x, pw, 0)
    if friction:
        _slide_rates(fs, pw, n)
    else:
        for i in range(n):
            pw[W_SLIDE, i] = 0.0
    _hold_loads(pp, vp, pw, fs, x[5 + 2 * n])
    _friction_at(pp, vp, x, pw)


@jit
def _sliding_forces(pp, x, pw):
    """Coulomb force mu_k F_z against the current slip of each sliding pod, into pw."""
    n = pp.shape[0]
    vx = x[3 + 2 * n]
    vy = x[4 + 2 * n]
    w = x[5 + 2 * n]
    for i in range(n):
        pw[W_FR, i] = 0.0
        pw[W_FL, i] = 0.0
        if pw[W_SLIDE, i] != 0.0:
            er, el = slip_rows(pp, i, pw[W_HX, i], pw[W_HY, i], vx, vy, w, pw[W_BD, i],
                               pw[W_PD, i])
            sp = math.sqrt(er * er + el * el)
            fz = pw[W_FZ, i]
            if sp > 0.0 and fz > 0.0:
                f = pw[W_MUK, i] * fz / sp
                pw[W_FR, i] = -f * er
                pw[W_FL, i] = -f * el


@jit
def advance_many(pp, vp, bufs, scratch, dt, nsteps, status, start, stop):
    """:func:`advance_core` for members ``start..stop-1`` of a batch (B, persistent size).

    ``scratch`` is this caller's own scratch buffer. Compiled with ``nogil``: the batch
    simulator runs one call per worker thread on disjoint member ranges, in parallel.
    """
    for b in range(start, stop):
        status[b] = advance_core(pp, vp, bufs[b], scratch, dt, nsteps)
