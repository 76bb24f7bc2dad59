"""The control loop's per-tick logic, compiled: one implementation for the nodes and the runner.

The ``maneuver`` node's command (scenario segments, blends, world-frame rotation, the heading
logic) and the ``kinematics`` node's twist limiter with its inverse kinematics (corrected
Eq. 4-6) are written once, here, as numba kernels on packed arrays. The Python API
(:class:`omni_vehicle.scenario.Scenario`, :mod:`omni_vehicle.control.heading`,
:func:`omni_vehicle.control.limiter.limit_command`) calls them once per tick, as the nodes do;
the offline closed loop (:mod:`omni_vehicle.study._loop`) calls them from compiled code for a
whole run, so a design study does not pay Python's per-period cost and still runs the very
code the nodes run. The semantics are documented where the Python API is: the scenario module
(segments, blends, headings), ``control.heading`` and ``control.limiter``.

Packed forms:

- a scenario is ``tab`` (K, 7) float64 with the columns ``SEG_*`` (start time, duration, the
  twist, 1.0 for a world-frame segment, blend time), ``shape`` (``SHAPE_COSINE`` or
  ``SHAPE_LINEAR``) and its total ``duration`` (:attr:`Scenario.packed`);
- the heading state is ``hs`` (4,) float64 (``H_*``: initial heading, last odometry yaw, 1.0
  when one has arrived, 1.0 while odometry is in use) and ``hstamp`` (1,) int64 (the node-clock
  time of that yaw, ns).

ROS-free (numpy, numba and the model's kinematics only).
"""

from __future__ import annotations

import math

import numpy as np

from omni_vehicle.model._jit import ijit, jit
from omni_vehicle.model.kinematics import _ik_pods

# ---- packed scenario ----------------------------------------------------------------------
SEG_START, SEG_DURATION, SEG_VX, SEG_VY, SEG_OMEGA, SEG_WORLD, SEG_BLEND = range(7)
SEG_COLUMNS = 7
SHAPE_COSINE, SHAPE_LINEAR = 0, 1

# ---- heading state ------------------------------------------------------------------------
H_THETA0, H_YAW, H_HAS_ODOM, H_USING_ODOM = range(4)
H_SIZE = 4
#: Heading events (``control.heading.EVENT_*`` by index).
EV_NONE, EV_ODOM, EV_STALE = 0, 1, 2

# ---- limiter ------------------------------------------------------------------------------
#: What limited a twist (``control.limiter.LimitedCommand.limiting`` by index).
LIMIT_NONE, LIMIT_ACCEL, LIMIT_WHEEL, LIMIT_STEER = 0, 1, 2, 3
LIMITING_NAMES = ("none", "acceleration", "wheel_speed", "steer_rate")


# ---- scenario -----------------------------------------------------------------------------
@ijit
def _blend(shape, s):
    """Blend weight w(s) for s clamped to [0, 1]."""
    s = min(max(s, 0.0), 1.0)
    if shape == SHAPE_LINEAR:
        return s
    return 0.5 * (1.0 - math.cos(math.pi * s))


@ijit
def _blend_integral(shape, s):
    """Integral of w over [0, s] in units of the blend time (s clamped to [0, 1])."""
    s = min(max(s, 0.0), 1.0)
    if shape == SHAPE_LINEAR:
        return 0.5 * s * s
    return 0.5 * s - math.sin(math.pi * s) / (2.0 * math.pi)


@ijit
def _segment_body(tab, k, theta):
    """Segment ``k``'s twist in body axes at heading ``theta``."""
    vx = tab[k, SEG_VX]
    vy = tab[k, SEG_VY]
    if tab[k, SEG_WORLD] != 0.0:
        c = math.cos(-theta)
        s = math.sin(-theta)
        vx, vy = c * vx - s * vy, s * vx + c * vy
    return vx, vy, tab[k, SEG_OMEGA]


@jit
def segment_index(tab, duration, t):
    """Index of the segment active at ``t``; -1 before 0 and from ``duration`` on."""
    if not (0.0 <= t < duration):
        return -1
    k = -1
    for j in range(tab.shape[0]):  # starts increase strictly: the last start <= t
        if tab[j, SEG_START] <= t:
            k = j
        else:
            break
    return min(max(k, 0), tab.shape[0] - 1)


@ijit
def _twist_in_segment(tab, shape, k, local, theta):
    cx, cy, cw = _segment_body(tab, k, theta)
    blend = tab[k, SEG_BLEND]
    if blend <= 0.0 or local >= blend:
        return cx, cy, cw
    px, py, pw = 0.0, 0.0, 0.0
    if k > 0:
        px, py, pw = _segment_body(tab, k - 1, theta)
    w = _blend(shape, local / blend)
    return (1.0 - w) * px + w * cx, (1.0 - w) * py + w * cy, (1.0 - w) * pw + w * cw


@jit
def scenario_twist(tab, shape, duration, t, theta):
    """Commanded body twist (v_x, v_y, omega) at scenario time ``t`` and heading ``theta``."""
    k = segment_index(tab, duration, t)
    if k < 0:
        return 0.0, 0.0, 0.0
    return _twist_in_segment(tab, shape, k, t - tab[k, SEG_START], theta)


@jit
def scenario_command(tab, shape, duration, t, theta):
    """:func:`scenario_twist`, and zero where any component is not finite."""
    if 0.0 <= t < duration:
        vx, vy, w = scenario_twist(tab, shape, duration, t, theta)
        if math.isfinite(vx) and math.isfinite(vy) and math.isfinite(w):
            return vx, vy, w
    return 0.0, 0.0, 0.0


@ijit
def _segment_yaw(tab, shape, k, local):
    """Heading change over the first ``local`` seconds of segment ``k``, rad."""
    omega = tab[k, SEG_OMEGA]
    blend = tab[k, SEG_BLEND]
    if blend <= 0.0:
        return omega * local
    prev = tab[k - 1, SEG_OMEGA] if k > 0 else 0.0
    in_blend = min(local, blend)
    wint = _blend_integral(shape, in_blend / blend) * blend
    return prev * (in_blend - wint) + omega * wint + omega * max(local - blend, 0.0)


@jit
def segment_yaw(tab, shape, k, local):
    """Heading change over the first ``local`` seconds of segment ``k``, rad (closed form)."""
    return _segment_yaw(tab, shape, k, local)


@jit
def scenario_heading(tab, shape, duration, t, theta0):
    """Heading reached at ``t`` from ``theta0`` by the commanded yaw rate, rad (closed form)."""
    t = min(max(t, 0.0), duration)
    theta = theta0
    for k in range(tab.shape[0]):
        start = tab[k, SEG_START]
        if t <= start:
            break
        theta += _segment_yaw(tab, shape, k, min(t - start, tab[k, SEG_DURATION]))
    return theta


# ---- heading logic of the maneuver node -----------------------------------------------------
@jit
def heading_on_odom(hs, hstamp, yaw, now_ns):
    """Take an odometry yaw received at ``now_ns``; False (ignored) if it is not finite."""
    if not math.isfinite(yaw):
        return False
    hs[H_YAW] = yaw
    hs[H_HAS_ODOM] = 1.0
    hstamp[0] = now_ns
    return True


@jit
def heading_start(hs):
    """The scenario starts: the open-loop heading begins at the latest odometry yaw, if any."""
    if hs[H_HAS_ODOM] != 0.0:
        hs[H_THETA0] = hs[H_YAW]


@jit
def heading_at(hs, hstamp, uses_odom, source_is_odom, timeout_ns, tab, shape, duration, t,
               now_ns):
    """Heading at scenario time ``t`` and node time ``now_ns``, and the event (``EV_*``)."""
    if not uses_odom:
        return scenario_heading(tab, shape, duration, t, hs[H_THETA0]), EV_NONE
    if hs[H_HAS_ODOM] != 0.0 and now_ns - hstamp[0] <= timeout_ns:
        event = EV_NONE if hs[H_USING_ODOM] != 0.0 else EV_ODOM
        hs[H_USING_ODOM] = 1.0
        return hs[H_YAW], event
    event = EV_STALE if (hs[H_USING_ODOM] != 0.0 or source_is_odom) else EV_NONE
    hs[H_USING_ODOM] = 0.0
    return scenario_heading(tab, shape, duration, t, hs[H_THETA0]), event


# ---- twist limiter of the kinematics node ---------------------------------------------------
@ijit
def _ramp(prev, target, dt, max_lin, max_ang, out):
    """Move ``prev`` towards ``target`` within the acceleration limits into ``out``; True if
    the target was not reached."""
    px, py, pz = prev[0], prev[1], prev[2]
    dx, dy, dz = target[0] - px, target[1] - py, target[2] - pz
    dv = math.hypot(dx, dy)
    dw = abs(dz)
    factor = 1.0
    if dv > max_lin * dt:
        factor = min(factor, max_lin * dt / dv)
    if dw > max_ang * dt:
        factor = min(factor, max_ang * dt / dw)
    out[0] = px + factor * dx
    out[1] = py + factor * dy
    out[2] = pz + factor * dz
    return factor < 1.0


@jit
def ramp_twist(prev, target, dt, max_lin, max_ang, out):
    """:func:`_ramp` for Python callers."""
    return _ramp(prev, target, dt, max_lin, max_ang, out)


@jit
def limit_twist(pp, prev, target, beta, dt, max_lin, max_ang, max_wheel, max_steer, twist,
                beta_dot, phi_dot):
    """One control period: ramp, inverse kinematics at ``beta``, joint-limit scaling.

    Writes the executed twist and the joint-rate setpoints into ``twist`` (3,), ``beta_dot``
    and ``phi_dot`` (N,). Returns ``(scale, limiting, ok)``: the joint-limit factor, what
    limited (``LIMIT_*``) and False when the twist or ``beta`` is not finite (outputs then
    undefined).
    """
    ramped = _ramp(prev, target, dt, max_lin, max_ang, twist)
    ok = math.isfinite(twist[0]) and math.isfinite(twist[1]) and math.isfinite(twist[2])
    for i in range(beta.shape[0]):
        ok = ok and math.isfinite(beta[i])
    _ik_pods(pp, twist[0], twist[1], twist[2], beta, beta_dot, phi_dot)
    peak_wheel = 0.0
    peak_steer = 0.0
    for i in range(beta.shape[0]):
        peak_wheel = max(peak_wheel, abs(phi_dot[i]))
        peak_steer = max(peak_steer, abs(beta_dot[i]))
    scale = 1.0
    limiting = LIMIT_ACCEL if ramped else LIMIT_NONE
    if peak_wheel > max_wheel:
        scale = max_wheel / peak_wheel
        limiting = LIMIT_WHEEL
    if peak_steer * scale > max_steer:
        scale = max_steer / peak_steer
        limiting = LIMIT_STEER
    if scale < 1.0:
        for j in range(3):
            twist[j] = twist[j] * scale
        for i in range(beta.shape[0]):
            beta_dot[i] = beta_dot[i] * scale
            phi_dot[i] = phi_dot[i] * scale
    return scale, limiting, ok


# ---- odometry yaw -----------------------------------------------------------------------------
@jit
def odom_yaw(theta):
    """The yaw a reader gets back from the plant's odometry quaternion for heading ``theta``.

    The plant writes (0, 0, sin(theta / 2), cos(theta / 2))
    (:func:`omni_vehicle.ros.conversions.odometry_blocks`) and readers take the yaw of that
    quaternion (``conversions._yaw``); the same two formulas here, so the offline loop sees the
    same rounding as the nodes.
    """
    half = 0.5 * theta
    qz, qw = math.sin(half), math.cos(half)
    return math.atan2(2.0 * (qw * qz), 1.0 - 2.0 * (qz * qz))


def new_heading_state() -> tuple[np.ndarray, np.ndarray]:
    """A fresh ``(hs, hstamp)`` heading state: heading 0, no odometry yet."""
    return np.zeros(H_SIZE), np.zeros(1, dtype=np.int64)


@jit
def twist_in_segment(tab, shape, k, local, theta):
    """Body twist ``local`` seconds into segment ``k`` (its blend from segment ``k - 1``)."""
    return _twist_in_segment(tab, shape, k, local, theta)
