"""Friction-limited contact: the compiled pieces of the ``friction`` contact model.

The formulation (docs/model.md, "Friction-limited contact", has the derivation):

* Each pod is in one of two modes. **Stick**: both no-slip rows of the corrected Eq. 4 hold and
  the ground force is the pair of multipliers of Eq. 20. **Slide**: the two rows are dropped,
  the pod's steering rate and wheel rate become free coordinates, and the ground force is
  Coulomb's, of magnitude mu_k F_z against the contact point's slip velocity.
* A step in which every pod sticks and every multiplier lies inside its disc
  |lambda| <= mu F_z is the no-slip RK4 step itself (bit for bit: stick equivalence).
* Otherwise the step's modes and forces come from a velocity-level solve (Stewart-Trinkle /
  Anitescu-Potra time stepping, the maximal-dissipation principle): with H = M + dt D (D the
  motors' proportional gains, implicit as MuJoCo treats actuator damping) and the explicit
  predictor u* = u + dt H^-1 (Q - h), find the impulses Lambda_i in the discs
  |Lambda_i| <= c_i = dt mu F_z,i that minimise 1/2 Lambda^T W Lambda + Lambda^T A u*,
  W = A H^-1 A^T. W is symmetric positive definite (H is, A has full row rank because d_i,
  r_i > 0), the discs are convex, so the solution is unique: a pod whose impulse lies inside
  its disc ends the step with zero slip (sticks), one on the boundary slides with
  Lambda_i = -c_i s_i^+ / |s_i^+| against its end-of-step slip s_i^+ = (A u^+)_i. This is
  :func:`disc_solve`: block Gauss-Seidel over the pods (2 x 2 blocks solved exactly on their
  disc), O(N) per sweep through the arrowhead structure of H.
* The RK4 step then integrates the sliding pods with their friction force Lambda_i / dt held
  over the step (like the motor torques) and the sticking pods through their constraints
  (:func:`mixed_core`); a pod that was sliding and sticks gets the impulse that zeroes its slip
  at the step's start (an M-orthogonal projection, whose kinetic-energy loss is booked as
  friction dissipation: exactly -1/2 s . P per pod).

Row names of the (NPW, N) work array are in ``_pack``.
"""

from __future__ import annotations

import math

from ._jit import ijit, jit
from ._linalg import solve3
from ._pack import (
    P_C,
    P_D,
    P_INVD,
    P_INVR,
    P_ISPIN,
    P_IYAW,
    P_M,
    P_R,
    P_SX,
    P_SY,
    V_ICH,
    V_IPAY,
    V_MCH,
    V_MPAY,
    V_XC,
    V_YC,
    W_BD,
    W_BDD,
    W_CAP,
    W_DS,
    W_DW,
    W_FL,
    W_FR,
    W_HX,
    W_HY,
    W_LAML,
    W_LAMR,
    W_LL,
    W_LR,
    W_M0,
    W_PD,
    W_PDD,
    W_RB,
    W_RP,
    W_SLIDE,
    W_SPL,
    W_SPR,
    W_TROLL,
    W_TS,
    W_TTURN,
    W_TW,
)
from .geometry import joint_rate_rows, omega_coefficients, row_rates, row_residuals

#: Slip speed below which a contact counts as sticking, m/s.
SLIP_TINY_MPS = 1e-9
#: Block Gauss-Seidel: relative change of the impulses that ends the sweeps, and the cap.
GS_TOL = 1e-13
GS_MAX_SWEEPS = 200
#: Rows of the scratch array of :func:`disc_solve`.
NGS = 10


@ijit
def _body_terms(vp, vx, vy, w):
    """Chassis + payload: mass-matrix entries and velocity terms in zeta (compiled)."""
    mch = vp[V_MCH]
    mpay = vp[V_MPAY]
    xc = vp[V_XC]
    yc = vp[V_YC]
    w2 = w * w
    bcx = -w * vy
    bcy = w * vx
    bpx = bcx - w2 * xc
    bpy = bcy - w2 * yc
    a00 = mch + mpay
    a02 = -mpay * yc
    a12 = mpay * xc
    a22 = vp[V_ICH] + vp[V_IPAY] + mpay * (xc * xc + yc * yc)
    h0 = mch * bcx + mpay * bpx
    h1 = mch * bcy + mpay * bpy
    h2 = mpay * (-yc * bpx + xc * bpy)
    return a00, a02, a12, a22, h0, h1, h2


@ijit
def _pod_terms(pp, i, hx, hy, vx, vy, w, bd):
    """Pod i's mass-matrix entries and velocity terms for a general u (compiled).

    Returns ``(mzz02, mzz12, mzz22, mzb0, mzb1, mzb2, mbb, h0, h1, h2, hb)``: the pod's block
    in zeta (mzz00 = mzz11 = m, mzz01 = 0), its coupling with beta_dot_i, its own beta entry,
    and its velocity terms (Kane, as ``dynamics.dynamics_core``).
    """
    nx = -hy
    ny = hx
    c = pp[i, P_C]
    m = pp[i, P_M]
    iy = pp[i, P_IYAW]
    qx = pp[i, P_SX] + c * hx
    qy = pp[i, P_SY] + c * hy
    w2 = w * w
    k = c * bd * (2.0 * w + bd)
    bx = -w * vy - w2 * qx - k * hx
    by = w * vx - w2 * qy - k * hy
    return (-m * qy, m * qx, m * (qx * qx + qy * qy) + iy,
            m * c * nx, m * c * ny, m * c * (qx * ny - qy * nx) + iy, m * c * c + iy,
            m * bx, m * by, m * (-qy * bx + qx * by), m * c * (nx * bx + ny * by))


@ijit
def slip_rows(pp, i, hx, hy, vx, vy, w, bd, pd):
    """Contact-point slip velocity of pod i along +h and +n, m/s (the rows of A u, compiled)."""
    return row_residuals(pp[i, P_SX], pp[i, P_SY], pp[i, P_D], pp[i, P_R], hx, hy, vx, vy, w,
                         bd, pd)


@jit
def mixed_core(pp, vp, pw, vx, vy, w, fx, fy, mz, want_lambda, zdd):
    """Dynamics with some pods sticking and some sliding (compiled, O(N)).

    Sticking pods (pw[W_SLIDE] = 0) keep both constraint rows, their joint rates in pw[W_BD],
    pw[W_PD] being u = T zeta_dot; they are eliminated through T as in
    ``dynamics.dynamics_core``. Sliding pods have free joint rates (pw[W_BD], pw[W_PD] from the
    state) and carry the held friction force (pw[W_FR], pw[W_FL]) as the generalised force
    A_i^T f_i; their steering coordinate is eliminated through its own inertia (a Schur
    complement on the body block), their wheel is a decoupled spin. Forces in pw as for
    ``dynamics.reduced_core``; the wrench (fx, fy, mz) in body axes.

    Outputs zdd (3); for sliding pods pw[W_BDD], pw[W_PDD]; for sticking pods, if
    ``want_lambda``, the multipliers in pw[W_LR], pw[W_LL]. Returns ok.
    """
    n = pp.shape[0]
    a00, a02, a12, a22, h0, h1, h2 = _body_terms(vp, vx, vy, w)
    a11 = a00
    a01 = 0.0
    r0 = fx
    r1 = fy
    r2 = mz
    for i in range(n):
        hx = pw[W_HX, i]
        hy = pw[W_HY, i]
        nx = -hy
        ny = hx
        bdi = pw[W_BD, i]
        (mzz02, mzz12, mzz22, mzb0, mzb1, mzb2, mbb, ph0, ph1, ph2, hb) = _pod_terms(
            pp, i, hx, hy, vx, vy, w, bdi)
        m = pp[i, P_M]
        h0 += ph0
        h1 += ph1
        h2 += ph2
        tturn = pw[W_TTURN, i]
        r2 += tturn  # the turning moment acts on the absolute yaw rate omega + beta_dot_i
        qb = pw[W_TS, i] + tturn
        qf = pw[W_TW, i] + pw[W_TROLL, i]
        rw, lw = omega_coefficients(pp[i, P_SX], pp[i, P_SY], pp[i, P_D], hx, hy)
        a00 += m
        a11 += m
        a02 += mzz02
        a12 += mzz12
        a22 += mzz22
        if pw[W_SLIDE, i] != 0.0:
            fr = pw[W_FR, i]
            fl = pw[W_FL, i]
            r0 += fr * hx + fl * nx
            r1 += fr * hy + fl * ny
            r2 += fr * rw + fl * lw
            qbe = qb + pp[i, P_D] * fl
            ib = 1.0 / mbb
            a00 -= mzb0 * mzb0 * ib
            a11 -= mzb1 * mzb1 * ib
            a01 -= mzb0 * mzb1 * ib
            a02 -= mzb0 * mzb2 * ib
            a12 -= mzb1 * mzb2 * ib
            a22 -= mzb2 * mzb2 * ib
            t = (qbe - hb) * ib
            r0 -= mzb0 * t
            r1 -= mzb1 * t
            r2 -= mzb2 * t
            pw[W_M0, i] = mzb0
            pw[W_M0 + 1, i] = mzb1
            pw[W_M0 + 2, i] = mzb2
            pw[W_M0 + 3, i] = ib
            pw[W_M0 + 4, i] = qbe - hb
            pw[W_PDD, i] = (qf - pp[i, P_R] * fr) / pp[i, P_ISPIN]
        else:
            invd = pp[i, P_INVD]
            invr = pp[i, P_INVR]
            droll, dlat = row_rates(pp[i, P_SX], pp[i, P_SY], hx, hy, vx, vy, w, bdi)
            bddp = -dlat * invd
            fddp = droll * invr
            gb0, gb1, gb2, gf0, gf1, gf2 = joint_rate_rows(pp[i, P_SX], pp[i, P_SY], pp[i, P_D],
                                                           invd, invr, hx, hy)
            isp = pp[i, P_ISPIN]
            fb = qb - hb - mbb * bddp
            ff = qf - isp * fddp
            a00 += 2.0 * mzb0 * gb0 + mbb * gb0 * gb0 + isp * gf0 * gf0
            a11 += 2.0 * mzb1 * gb1 + mbb * gb1 * gb1 + isp * gf1 * gf1
            a01 += mzb0 * gb1 + gb0 * mzb1 + mbb * gb0 * gb1 + isp * gf0 * gf1
            a02 += mzb0 * gb2 + gb0 * mzb2 + mbb * gb0 * gb2 + isp * gf0 * gf2
            a12 += mzb1 * gb2 + gb1 * mzb2 + mbb * gb1 * gb2 + isp * gf1 * gf2
            a22 += 2.0 * mzb2 * gb2 + mbb * gb2 * gb2 + isp * gf2 * gf2
            r0 += -mzb0 * bddp + gb0 * fb + gf0 * ff
            r1 += -mzb1 * bddp + gb1 * fb + gf1 * ff
            r2 += -mzb2 * bddp + gb2 * fb + gf2 * ff
            pw[W_M0, i] = mzb0
            pw[W_M0 + 1, i] = mzb1
            pw[W_M0 + 2, i] = mzb2
            pw[W_M0 + 3, i] = mbb
            pw[W_M0 + 4, i] = hb
            pw[W_M0 + 5, i] = bddp
            pw[W_M0 + 6, i] = fddp
            pw[W_M0 + 7, i] = qb
            pw[W_M0 + 8, i] = qf
    r0 -= h0
    r1 -= h1
    r2 -= h2
    z0, z1, z2, ok = solve3(a00, a01, a02, a01, a11, a12, a02, a12, a22, r0, r1, r2)
    zdd[0] = z0
    zdd[1] = z1
    zdd[2] = z2
    for i in range(n):
        mzb0 = pw[W_M0, i]
        mzb1 = pw[W_M0 + 1, i]
        mzb2 = pw[W_M0 + 2, i]
        if pw[W_SLIDE, i] != 0.0:
            pw[W_BDD, i] = (pw[W_M0 + 4, i] - mzb0 * z0 - mzb1 * z1 - mzb2 * z2) * pw[W_M0 + 3, i]
        elif want_lambda:
            hx = pw[W_HX, i]
            hy = pw[W_HY, i]
            rw, lw = omega_coefficients(pp[i, P_SX], pp[i, P_SY], pp[i, P_D], hx, hy)
            invd = pp[i, P_INVD]
            invr = pp[i, P_INVR]
            bdd = (hy * z0 - hx * z1 - lw * z2) * invd + pw[W_M0 + 5, i]
            fdd = (hx * z0 + hy * z1 + rw * z2) * invr + pw[W_M0 + 6, i]
            rb = mzb0 * z0 + mzb1 * z1 + mzb2 * z2 + pw[W_M0 + 3, i] * bdd
            pw[W_LL, i] = (rb + pw[W_M0 + 4, i] - pw[W_M0 + 7, i]) * invd
            pw[W_LR, i] = (pw[W_M0 + 8, i] - pp[i, P_ISPIN] * fdd) * invr
    return ok


@ijit
def _inv3(a00, a01, a02, a11, a12, a22):
    """Inverse of a symmetric positive definite 3 x 3 matrix (upper triangle in, out)."""
    c00 = a11 * a22 - a12 * a12
    c01 = a02 * a12 - a01 * a22
    c02 = a01 * a12 - a02 * a11
    det = a00 * c00 + a01 * c01 + a02 * c02
    inv = 1.0 / det
    return (c00 * inv, c01 * inv, c02 * inv, (a00 * a22 - a02 * a02) * inv,
            (a01 * a02 - a00 * a12) * inv, (a00 * a11 - a01 * a01) * inv)


@jit
def _disc_block(w00, w01, w11, b0, b1, cap):
    """argmin 1/2 L^T W L + L^T b over |L| <= cap for a 2 x 2 SPD W (compiled).

    Inside: L = -W^-1 b. On the boundary: L = -(W + nu I)^-1 b with |L| = cap, nu > 0 the root
    of the secular equation, found by Newton on 1/|L(nu)| - 1/cap (monotone, converges from
    nu = 0 in a few iterations).
    """
    if cap <= 0.0:
        return 0.0, 0.0
    det = w00 * w11 - w01 * w01
    l0 = -(w11 * b0 - w01 * b1) / det
    l1 = -(w00 * b1 - w01 * b0) / det
    norm = math.sqrt(l0 * l0 + l1 * l1)
    if norm <= cap or not math.isfinite(cap):
        return l0, l1
    # Eigen-decomposition of W: W = sum lam_k q_k q_k^T.
    tr = 0.5 * (w00 + w11)
    df = 0.5 * (w00 - w11)
    rad = math.sqrt(df * df + w01 * w01)
    lam1 = tr + rad
    lam2 = tr - rad
    if rad > 0.0:
        if df >= 0.0:
            q0 = df + rad
            q1 = w01
        else:
            q0 = w01
            q1 = rad - df
        qn = math.sqrt(q0 * q0 + q1 * q1)
        q0 /= qn
        q1 /= qn
    else:
        q0 = 1.0
        q1 = 0.0
    be1 = q0 * b0 + q1 * b1  # along q
    be2 = -q1 * b0 + q0 * b1  # along the orthogonal eigenvector (eigenvalue lam2)
    nu = 0.0
    for _ in range(60):
        d1 = lam1 + nu
        d2 = lam2 + nu
        s = be1 * be1 / (d1 * d1) + be2 * be2 / (d2 * d2)
        ln = math.sqrt(s)
        ds = -2.0 * (be1 * be1 / (d1 * d1 * d1) + be2 * be2 / (d2 * d2 * d2))
        # g(nu) = 1/ln - 1/cap, g' = -ds / (2 ln^3)
        g = 1.0 / ln - 1.0 / cap
        gp = -0.5 * ds / (ln * s)
        step = g / gp
        nu -= step
        if nu < 0.0:
            nu = 0.0
        if abs(step) <= 1e-15 * (nu + lam1):
            break
    d1 = lam1 + nu
    d2 = lam2 + nu
    c1 = -be1 / d1
    c2 = -be2 / d2
    l0 = q0 * c1 - q1 * c2
    l1 = q1 * c1 + q0 * c2
    norm = math.sqrt(l0 * l0 + l1 * l1)
    if norm > 0.0:
        scale = cap / norm  # exactly on the disc (the Newton tolerance is far below 1e-9)
        l0 *= scale
        l1 *= scale
    return l0, l1


@jit
def disc_solve(pp, vp, pw, vx, vy, w, fx, fy, mz, dt, with_forces, gsw):
    """Velocity-level impulses in the friction discs (compiled); see the module docstring.

    Inputs in pw: headings, joint rates W_BD/W_PD (the current u), torques and tire terms (if
    ``with_forces``), damping rows W_DS/W_DW (N m s), disc radii W_CAP (N s; 0 excludes a pod:
    no impulse, free; inf: an equality constraint). With ``with_forces`` the right side is
    dt (Q - h) (the step's predictor); without it the solve is a pure impulse projection of u
    onto the constraints of the pods with a non-zero cap.

    Outputs: impulses W_LAMR/W_LAML (N s, warm-started from their values on entry), the
    end-of-step slip W_SPR/W_SPL (m/s), the end-of-step joint rates W_RB/W_RP, and returns the
    end-of-step twist (v_x, v_y, omega) and the number of sweeps. ``gsw`` is (NGS, N) float
    scratch.
    """
    n = pp.shape[0]
    a00, a02, a12, a22, h0, h1, h2 = _body_terms(vp, vx, vy, w)
    a11 = a00
    a01 = 0.0
    # Right side r = dt (Q - h), accumulated with the Schur complement on zeta.
    r0 = 0.0
    r1 = 0.0
    r2 = 0.0
    if with_forces:
        r0 = fx - h0
        r1 = fy - h1
        r2 = mz - h2
    for i in range(n):
        hx = pw[W_HX, i]
        hy = pw[W_HY, i]
        (mzz02, mzz12, mzz22, mzb0, mzb1, mzb2, mbb, ph0, ph1, ph2, hb) = _pod_terms(
            pp, i, hx, hy, vx, vy, w, pw[W_BD, i])
        m = pp[i, P_M]
        hbb = mbb + dt * pw[W_DS, i]
        hff = pp[i, P_ISPIN] + dt * pw[W_DW, i]
        ib = 1.0 / hbb
        a00 += m - mzb0 * mzb0 * ib
        a11 += m - mzb1 * mzb1 * ib
        a01 += -mzb0 * mzb1 * ib
        a02 += mzz02 - mzb0 * mzb2 * ib
        a12 += mzz12 - mzb1 * mzb2 * ib
        a22 += mzz22 - mzb2 * mzb2 * ib
        rb = 0.0
        rf = 0.0
        if with_forces:
            tturn = pw[W_TTURN, i]
            r0 -= ph0
            r1 -= ph1
            r2 += tturn - ph2
            rb = pw[W_TS, i] + tturn - hb
            rf = pw[W_TW, i] + pw[W_TROLL, i]
            r0 -= mzb0 * rb * ib
            r1 -= mzb1 * rb * ib
            r2 -= mzb2 * rb * ib
        gsw[0, i] = mzb0
        gsw[1, i] = mzb1
        gsw[2, i] = mzb2
        gsw[3, i] = ib
        gsw[4, i] = rb
        gsw[5, i] = rf / hff
        gsw[6, i] = 1.0 / hff
    s00, s01, s02, s11, s12, s22 = _inv3(a00, a01, a02, a11, a12, a22)
    # Explicit predictor u* = u + dt H^-1 (Q - h).
    x0 = dt * (s00 * r0 + s01 * r1 + s02 * r2)
    x1 = dt * (s01 * r0 + s11 * r1 + s12 * r2)
    x2 = dt * (s02 * r0 + s12 * r1 + s22 * r2)
    vsx = vx + x0
    vsy = vy + x1
    wsz = w + x2
    # Per pod: G rows (g_r = (h, s x h); g_l = (n, s . h + d) - d mzb / H_bb), D, v*.
    y0 = 0.0
    y1 = 0.0
    y2 = 0.0
    for i in range(n):
        hx = pw[W_HX, i]
        hy = pw[W_HY, i]
        d = pp[i, P_D]
        r = pp[i, P_R]
        rw, lw = omega_coefficients(pp[i, P_SX], pp[i, P_SY], d, hx, hy)
        mzb0 = gsw[0, i]
        mzb1 = gsw[1, i]
        mzb2 = gsw[2, i]
        ib = gsw[3, i]
        bds = pw[W_BD, i] + (dt * gsw[4, i] - mzb0 * x0 - mzb1 * x1 - mzb2 * x2) * ib
        pds = pw[W_PD, i] + dt * gsw[5, i]
        pw[W_RB, i] = bds
        pw[W_RP, i] = pds
        # v* rows, stored in the end-slip rows until the solve overwrites them.
        pw[W_SPR, i] = hx * vsx + hy * vsy + rw * wsz - r * pds
        pw[W_SPL, i] = -hy * vsx + hx * vsy + lw * wsz + d * bds
        gl0 = -hy - d * mzb0 * ib
        gl1 = hx - d * mzb1 * ib
        gl2 = lw - d * mzb2 * ib
        gsw[7, i] = gl0
        gsw[8, i] = gl1
        gsw[9, i] = gl2
        gsw[4, i] = r * r * gsw[6, i]  # D_roll = r^2 / H_ff
        gsw[5, i] = d * d * ib  # D_lat = d^2 / H_bb
        # Start the running sum Y = sum G_i^T Lambda_i from the warm start.
        if pw[W_CAP, i] == 0.0:
            pw[W_LAMR, i] = 0.0
            pw[W_LAML, i] = 0.0
        lr = pw[W_LAMR, i]
        ll = pw[W_LAML, i]
        y0 += lr * hx + ll * gl0
        y1 += lr * hy + ll * gl1
        y2 += lr * rw + ll * gl2
    sweeps = 0
    for sweep in range(GS_MAX_SWEEPS):
        sweeps = sweep + 1
        change = 0.0
        scale = 1e-300
        for i in range(n):
            cap = pw[W_CAP, i]
            if cap == 0.0:
                continue
            hx = pw[W_HX, i]
            hy = pw[W_HY, i]
            rw, lw = omega_coefficients(pp[i, P_SX], pp[i, P_SY], pp[i, P_D], hx, hy)
            gl0 = gsw[7, i]
            gl1 = gsw[8, i]
            gl2 = gsw[9, i]
            lr = pw[W_LAMR, i]
            ll = pw[W_LAML, i]
            # Y without this pod, mapped through S^-1.
            e0 = y0 - (lr * hx + ll * gl0)
            e1 = y1 - (lr * hy + ll * gl1)
            e2 = y2 - (lr * rw + ll * gl2)
            t0 = s00 * e0 + s01 * e1 + s02 * e2
            t1 = s01 * e0 + s11 * e1 + s12 * e2
            t2 = s02 * e0 + s12 * e1 + s22 * e2
            b0 = pw[W_SPR, i] + hx * t0 + hy * t1 + rw * t2
            b1 = pw[W_SPL, i] + gl0 * t0 + gl1 * t1 + gl2 * t2
            # W_ii = D_i + G_i S^-1 G_i^T
            u0 = s00 * hx + s01 * hy + s02 * rw
            u1 = s01 * hx + s11 * hy + s12 * rw
            u2 = s02 * hx + s12 * hy + s22 * rw
            w00 = gsw[4, i] + hx * u0 + hy * u1 + rw * u2
            w01 = gl0 * u0 + gl1 * u1 + gl2 * u2
            v0 = s00 * gl0 + s01 * gl1 + s02 * gl2
            v1 = s01 * gl0 + s11 * gl1 + s12 * gl2
            v2 = s02 * gl0 + s12 * gl1 + s22 * gl2
            w11 = gsw[5, i] + gl0 * v0 + gl1 * v1 + gl2 * v2
            nr, nl = _disc_block(w00, w01, w11, b0, b1, cap)
            change = max(change, abs(nr - lr), abs(nl - ll))
            scale = max(scale, abs(nr), abs(nl))
            y0 = e0 + nr * hx + nl * gl0
            y1 = e1 + nr * hy + nl * gl1
            y2 = e2 + nr * rw + nl * gl2
            pw[W_LAMR, i] = nr
            pw[W_LAML, i] = nl
        if change <= GS_TOL * scale:
            break
    # End-of-step twist, joint rates and slip: u+ = u* + H^-1 A^T Lambda.
    t0 = s00 * y0 + s01 * y1 + s02 * y2
    t1 = s01 * y0 + s11 * y1 + s12 * y2
    t2 = s02 * y0 + s12 * y1 + s22 * y2
    for i in range(n):
        hx = pw[W_HX, i]
        hy = pw[W_HY, i]
        rw, lw = omega_coefficients(pp[i, P_SX], pp[i, P_SY], pp[i, P_D], hx, hy)
        lr = pw[W_LAMR, i]
        ll = pw[W_LAML, i]
        gl0 = gsw[7, i]
        gl1 = gsw[8, i]
        gl2 = gsw[9, i]
        pw[W_SPR, i] += hx * t0 + hy * t1 + rw * t2 + gsw[4, i] * lr
        pw[W_SPL, i] += gl0 * t0 + gl1 * t1 + gl2 * t2 + gsw[5, i] * ll
        d = pp[i, P_D]
        # Delta beta_dot = (d Lambda_lat - mzb . Delta zeta) / H_bb
        pw[W_RB, i] += (d * ll - gsw[0, i] * t0 - gsw[1, i] * t1 - gsw[2, i] * t2) * gsw[3, i]
        pw[W_RP, i] += -pp[i, P_R] * lr * gsw[6, i]
    return vsx + t0, vsy + t1, wsz + t2, sweeps
