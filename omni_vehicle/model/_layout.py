"""Layouts of the compiled stepper's arrays: the controller/command array, the output rows,
the friction-state block, one vehicle's buffer and its scratch, the packed floor.

One definition each, used by the kernels (:mod:`._stepper`, :mod:`._stage`, :mod:`._control`,
:mod:`._mixed`) and from Python (:mod:`.simulator`, :mod:`.outputs`).
"""

from __future__ import annotations

import numpy as np

from ._jit import ijit
from ._pack import NPW
from .disc import NGS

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


def with_surface(vp, surface):
    """``vp`` with the packed floor appended: [vp | R | regions (R x 4) | vertices (V x 2)].

    An empty floor appends only R = 0; the kernels read the floor from there.
    """
    verts, regions = surface.pack()
    return np.concatenate([vp, [float(regions.shape[0])], regions.ravel(), verts.ravel()])


@ijit
def o_end_fs(o_fs, n):
    """End of the friction-state block."""
    return o_fs + fs_layout(n)[5]
