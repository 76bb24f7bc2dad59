"""Actuator-sizing numbers from a recorded run: pure functions on arrays, plus summary.md.

Definitions (docs/report.md and ``summary.md`` repeat them):

* Per motor (each ``pod<i>_steer`` and ``pod<i>_wheel`` joint of ``joint_states``: effort =
  motor torque tau in N m, velocity = joint rate omega in rad/s), over the finite samples, with
  time integrals by the trapezoidal rule on the sample times and T the sampled span:

  - ``peak_torque_Nm`` = max |tau|;  ``rms_torque_Nm`` = sqrt(int tau^2 dt / T)
  - ``peak_speed_radps`` = max |omega|
  - mechanical power p = tau * omega (W; > 0 when the motor drives, < 0 when it brakes)
  - ``peak_power_W`` = max(p, 0) (motoring); ``peak_regen_power_W`` = max(-p, 0) (braking)
  - ``mean_power_W`` = int max(p, 0) dt / T (the average a supply must deliver, no regeneration
    credit); ``mean_abs_power_W`` = int |p| dt / T (average throughput, for motor heating)
  - ``energy_J`` = int max(p, 0) dt; ``regen_energy_J`` = int max(-p, 0) dt

* Traction (``traction`` topic): utilisation u = |ground force| / (mu F_z) per pod.
  ``min_traction_margin`` = 1 - max u over all samples and pods. A slip interval is a maximal run
  of consecutive samples of one pod with u >= 1; ``start_s`` and ``end_s`` are the times of its
  first and last sample (no interpolation; a one-sample interval has start == end).

* Internal (fighting) force between pods: the ground forces f_i = lambda_roll h_i + lambda_lat n_i
  (the Lagrange multipliers, body axes, at the contact points p_i) stacked into F (2N,) split
  into F = G^+ G F + F_int, where G (3 x 2N) maps them to the net planar wrench (F_x, F_y, M_z at
  O). G^+ G F is the smallest set of contact forces producing the same net wrench (what moving
  the vehicle needs); F_int lies in the null space of G: self-equilibrated forces with zero net
  force and moment, which only squeeze or shear the chassis (the pods fighting each other).
  ``peak_N`` = max over time and pods of |F_int,i|; ``peak_norm_N`` = max over time of ||F_int||.
  The steering angles beta come from ``joint_states`` (linearly interpolated to the traction
  times), the geometry from the vehicle description.

* Tracking (needs ``cmd_vel`` and ``odom``): measured pose against the commanded trajectory
  (:mod:`omni_vehicle.report.trajectory`) at the odom times; maximum position error (m) and
  maximum |heading error| (rad), with their times.
"""

from __future__ import annotations

import math
import re
from typing import Any

import numpy as np

from omni_vehicle.interfaces import TRACTION_ERROR
from omni_vehicle.report.series import JointSeries, RunData, TractionSeries

#: Schema id of summary.json (bump when a key changes meaning).
SCHEMA = "omni_vehicle.report.summary/2"  # 2: rad/s keys end in _radps, as everywhere else


def finite_or_none(value) -> float | None:
    """``float(value)`` if finite, else None (JSON has no NaN)."""
    value = float(value)
    return value if math.isfinite(value) else None


def _trapz(y: np.ndarray, t: np.ndarray) -> float:
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t))) if t.size > 1 else 0.0


_MOTOR_KEYS = (
    "peak_torque_Nm",
    "rms_torque_Nm",
    "peak_speed_radps",
    "peak_power_W",
    "peak_regen_power_W",
    "mean_power_W",
    "mean_abs_power_W",
    "energy_J",
    "regen_energy_J",
)


def motor_stats(t_s: np.ndarray, velocity: np.ndarray, effort: np.ndarray) -> dict[str, Any]:
    """Sizing numbers of one motor (definitions in the module docstring).

    Parameters
    ----------
    t_s : ndarray, shape (K,)
        Sample times, s.
    velocity : ndarray, shape (K,)
        Joint rate, rad/s.
    effort : ndarray, shape (K,)
        Motor torque, N m.

    Returns
    -------
    dict
        Keys ``peak_torque_Nm``, ``rms_torque_Nm``, ``peak_speed_radps``, ``peak_power_W``,
        ``peak_regen_power_W``, ``mean_power_W``, ``mean_abs_power_W``, ``energy_J``,
        ``regen_energy_J``, ``samples``; values None when there are no finite samples.
    """
    w = np.asarray(velocity, dtype=float)
    tau = np.asarray(effort, dtype=float)
    return motors_stats(t_s, w.reshape(-1, 1), tau.reshape(-1, 1))[0]


def motors_stats(t_s: np.ndarray, velocity: np.ndarray, effort: np.ndarray) -> list[dict]:
    """:func:`motor_stats` of each column of ``velocity`` and ``effort`` (K, J).

    The columns are computed together, as rows of (J, K) arrays so that every sum runs over
    contiguous memory as in the one-motor case (the same numbers to the bit); a column with a
    non-finite sample drops that sample, on its own.
    """
    t = np.asarray(t_s, dtype=float)
    w = np.ascontiguousarray(np.asarray(velocity, dtype=float).T)
    tau = np.ascontiguousarray(np.asarray(effort, dtype=float).T)
    ok = np.isfinite(t) & np.isfinite(w) & np.isfinite(tau)
    if not ok.all():
        return [motors_stats(t[ok[j]], w[j, ok[j], None], tau[j, ok[j], None])[0]
                for j in range(w.shape[0])]
    n = w.shape[0]
    if t.size == 0:
        return [{**dict.fromkeys(_MOTOR_KEYS), "samples": 0} for _ in range(n)]
    p = tau * w
    span = float(t[-1] - t[0])
    if t.size > 1:
        dt = np.diff(t)

        def trapz(y):
            return np.sum(0.5 * (y[:, 1:] + y[:, :-1]) * dt, axis=1)
    else:
        def trapz(y):
            return np.zeros(n)
    energy = trapz(np.maximum(p, 0.0))
    regen = trapz(np.maximum(-p, 0.0))
    throughput = trapz(np.abs(p))
    if span > 0.0:
        rms = np.sqrt(trapz(tau * tau) / span)
        mean_p, mean_abs = energy / span, throughput / span
    else:
        rms, mean_p, mean_abs = np.abs(tau[:, 0]), np.full(n, math.nan), np.full(n, math.nan)
    columns = (
        np.max(np.abs(tau), axis=1),
        rms,
        np.max(np.abs(w), axis=1),
        np.maximum(np.max(p, axis=1), 0.0),
        np.maximum(np.max(-p, axis=1), 0.0),
        mean_p,
        mean_abs,
        energy,
        regen,
    )
    return [
        {**{k: finite_or_none(c[j]) for k, c in zip(_MOTOR_KEYS, columns, strict=True)},
         "samples": int(t.size)}
        for j in range(n)
    ]


def motor_limits(vehicle, name: str):
    """The vehicle's MotorLimits of joint ``pod<i>_steer|wheel`` (None if unknown)."""
    m = re.fullmatch(r"pod(\d+)_(steer|wheel)", name)
    if vehicle is None or m is None or not 1 <= int(m.group(1)) <= vehicle.n_pods:
        return None
    pod = vehicle.pods[int(m.group(1)) - 1]
    return pod.steer_motor if m.group(2) == "steer" else pod.wheel_motor


def time_at_limit(t_s: np.ndarray, values: np.ndarray, limit: float, rel: float = 0.995) -> float:
    """Time spent with |values| >= rel * limit, s (each sample held until the next one)."""
    return _times_at_limit(t_s, np.asarray(values, dtype=float).reshape(1, -1), rel)(0, limit)


def _times_at_limit(t_s: np.ndarray, rows: np.ndarray, rel: float = 0.995):
    """``f(j, limit)``: :func:`time_at_limit` of row j of ``rows`` (J, K), from one pass of
    nan_to_num and abs over all rows."""
    t = np.asarray(t_s, dtype=float)
    if t.size < 2:
        return lambda j, limit: 0.0
    dt = np.diff(t)
    mag = np.abs(np.nan_to_num(rows[:, :-1]))
    return lambda j, limit: float(np.sum(dt[mag[j] >= rel * limit]))


def motors_summary(js: JointSeries, vehicle=None) -> dict[str, dict[str, Any]]:
    """:func:`motor_stats` of every joint of ``joint_states``, keyed by joint name.

    With ``vehicle``, each joint also gets its motor's limits and how close the run came:
    ``torque_limit_Nm``, ``speed_limit_radps``, ``power_limit_W``, ``peak_torque_fraction``
    (peak / limit) and ``time_at_torque_limit_s`` (|tau| >= 99.5 % of the limit: the motor
    saturated, so the run was shaped by the motor rather than by the command).
    """
    out = {}
    all_stats = motors_stats(js.t_s, js.velocity, js.effort)
    at_limit = _times_at_limit(js.t_s, np.asarray(js.effort, dtype=float).T)
    for j, name in enumerate(js.names):
        stats = all_stats[j]
        kind = "steer" if name.endswith("_steer") else "wheel" if name.endswith("_wheel") else ""
        entry = {"kind": kind, **stats}
        limits = motor_limits(vehicle, name)
        if limits is not None:
            peak = stats["peak_torque_Nm"]
            entry.update(
                torque_limit_Nm=limits.torque_Nm,
                speed_limit_radps=limits.speed_radps,
                power_limit_W=limits.power_W,
                peak_torque_fraction=None if peak is None else peak / limits.torque_Nm,
                time_at_torque_limit_s=at_limit(j, limits.torque_Nm),
            )
        out[name] = entry
    return out


def slip_intervals(t_s: np.ndarray, utilization: np.ndarray) -> list[dict[str, Any]]:
    """Maximal runs of samples with utilisation >= 1, per pod.

    Parameters
    ----------
    t_s : ndarray, shape (K,)
    utilization : ndarray, shape (K, N)

    Returns
    -------
    list of dict
        ``{"pod": i (1-based), "start_s", "end_s", "duration_s", "peak_utilization"}``, sorted
        by start time then pod.
    """
    u = np.asarray(utilization, dtype=float)
    out = []
    for i in range(u.shape[1]):
        slip = np.nan_to_num(u[:, i], nan=0.0) >= TRACTION_ERROR
        if not slip.any():
            continue
        edges = np.diff(np.concatenate(([0], slip.astype(np.int8), [0])))
        starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
        for a, b in zip(starts, ends, strict=True):
            out.append(
                {
                    "pod": i + 1,
                    "start_s": float(t_s[a]),
                    "end_s": float(t_s[b]),
                    "duration_s": float(t_s[b] - t_s[a]),
                    "peak_utilization": float(np.max(u[a : b + 1, i])),
                }
            )
    return sorted(out, key=lambda d: (d["start_s"], d["pod"]))


def traction_summary(tr: TractionSeries) -> dict[str, Any]:
    """Traction margin, slip intervals and load extremes (module docstring)."""
    u = tr.field("traction_utilization")
    fz = tr.field("normal_load_N")
    force = tr.field("ground_force_N")
    if not np.isfinite(u).any():
        return {"max_utilization": None, "min_traction_margin": None, "slip_intervals": []}
    k, i = np.unravel_index(np.nanargmax(u), u.shape)
    return {
        "max_utilization": float(u[k, i]),
        "min_traction_margin": float(1.0 - u[k, i]),
        "at_time_s": float(tr.t_s[k]),
        "at_pod": int(i + 1),
        "slip_intervals": slip_intervals(tr.t_s, u),
        "peak_ground_force_N": [finite_or_none(v) for v in np.nanmax(force, axis=0)],
        "peak_normal_load_N": [finite_or_none(v) for v in np.nanmax(fz, axis=0)],
        "min_normal_load_N": [finite_or_none(v) for v in np.nanmin(fz, axis=0)],
    }


def ground_force_matrix(contact_m: np.ndarray) -> np.ndarray:
    """G mapping stacked contact forces [f_1x, f_1y, f_2x, ...] to (F_x, F_y, M_z) at O.

    Parameters
    ----------
    contact_m : ndarray, shape (K, N, 2)
        Contact points p_i in body axes, m.

    Returns
    -------
    ndarray, shape (K, 3, 2N)
    """
    k, n, _ = contact_m.shape
    g = np.zeros((k, 3, 2 * n))
    g[:, 0, 0::2] = 1.0
    g[:, 1, 1::2] = 1.0
    g[:, 2, 0::2] = -contact_m[:, :, 1]  # M_z = p_x f_y - p_y f_x
    g[:, 2, 1::2] = contact_m[:, :, 0]
    return g


def internal_forces(
    heading: np.ndarray,
    normal: np.ndarray,
    contact_m: np.ndarray,
    lambda_roll: np.ndarray,
    lambda_lat: np.ndarray,
) -> np.ndarray:
    """Self-equilibrated part of the per-pod ground forces (module docstring).

    Parameters
    ----------
    heading, normal : ndarray, shape (K, N, 2)
        h_i and n_i in body axes.
    contact_m : ndarray, shape (K, N, 2)
        Contact points, m.
    lambda_roll, lambda_lat : ndarray, shape (K, N)
        Ground forces on the wheels along h_i and n_i, N.

    Returns
    -------
    ndarray, shape (K, N, 2)
        F_int per pod in body axes, N: zero net force and zero net moment about O.
    """
    f = lambda_roll[..., None] * heading + lambda_lat[..., None] * normal  # (K, N, 2)
    n = f.shape[1]
    px, py = contact_m[..., 0], contact_m[..., 1]
    fx, fy = f[..., 0], f[..., 1]
    # G F (net force and moment at O), then G^+ G F = G^T y with (G G^T) y = G F. G G^T is
    # [[N, 0, a], [0, N, b], [a, b, c]] with a = -sum p_y, b = sum p_x, c = sum |p|^2; its
    # Schur complement c - (a^2 + b^2) / N = sum |p_i - mean p|^2 is > 0 unless all contact
    # points coincide, so the 3 x 3 solve is closed form (G has full row rank).
    r0, r1 = fx.sum(axis=1), fy.sum(axis=1)
    r2 = (px * fy - py * fx).sum(axis=1)
    a, b = -py.sum(axis=1), px.sum(axis=1)
    c = (px * px + py * py).sum(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        y2 = (r2 - (a * r0 + b * r1) / n) / (c - (a * a + b * b) / n)
    y2 = np.where(np.isfinite(y2), y2, 0.0)  # coincident contacts: no moment can be taken
    y0, y1 = (r0 - a * y2) / n, (r1 - b * y2) / n
    moving_x = y0[:, None] - py * y2[:, None]
    moving_y = y1[:, None] + px * y2[:, None]
    return np.stack([fx - moving_x, fy - moving_y], axis=-1)


def beta_at(js: JointSeries, t_s: np.ndarray, n_pods: int) -> np.ndarray | None:
    """Steering angles of ``pod<i>_steer`` linearly interpolated to ``t_s``, shape (K, N)."""
    from omni_vehicle.interfaces import steer_joint

    out = np.empty((np.asarray(t_s).size, n_pods))
    for i in range(n_pods):
        try:
            col = js.column(steer_joint(i))
        except KeyError:
            return None
        pos = js.position[:, col]
        ok = np.isfinite(pos)
        if not ok.any():
            return None
        # unwrap before interpolating so a wrap at +-pi does not sweep through zero
        out[:, i] = np.interp(t_s, js.t_s[ok], np.unwrap(pos[ok]))
    return out


def internal_force_summary(run: RunData, vehicle) -> tuple[dict[str, Any], np.ndarray | None]:
    """Peak internal force; also returns the per-pod magnitudes (K, N) for the figure."""
    from omni_vehicle.model.geometry import pod_frames

    tr = run.traction
    if tr is None or run.joint_states is None or vehicle is None:
        return {"peak_N": None, "note": "needs traction, joint_states and the vehicle"}, None
    if vehicle.n_pods != tr.n_pods:
        note = f"vehicle has {vehicle.n_pods} pods, bag {tr.n_pods}"
        return {"peak_N": None, "note": note}, None
    beta = beta_at(run.joint_states, tr.t_s, tr.n_pods)
    lam_r, lam_l = tr.field("lambda_roll_N"), tr.field("lambda_lat_N")
    ok = np.all(np.isfinite(lam_r) & np.isfinite(lam_l), axis=1)
    if beta is None or not ok.any():
        return {"peak_N": None, "note": "no steering angles or multipliers recorded"}, None
    frames = pod_frames(vehicle, beta[ok])
    f_int = internal_forces(frames.heading, frames.normal, frames.contact_m, lam_r[ok], lam_l[ok])
    mag = np.full(lam_r.shape, np.nan)
    mag[ok] = np.linalg.norm(f_int, axis=2)
    norm = np.sqrt(np.nansum(mag**2, axis=1))
    norm[~ok] = np.nan
    k, i = np.unravel_index(np.nanargmax(mag), mag.shape)
    kn = int(np.nanargmax(norm))
    return {
        "peak_N": float(mag[k, i]),
        "at_time_s": float(tr.t_s[k]),
        "at_pod": int(i + 1),
        "peak_norm_N": float(norm[kn]),
        "peak_norm_time_s": float(tr.t_s[kn]),
    }, mag


def tracking_summary(t_s: np.ndarray, error: dict[str, np.ndarray]) -> dict[str, Any]:
    """Maximum and RMS tracking errors with their times."""
    pos, head = error["position_m"], np.abs(error["heading_rad"])
    kp, kh = int(np.argmax(pos)), int(np.argmax(head))
    return {
        "max_position_error_m": float(pos[kp]),
        "max_position_error_time_s": float(t_s[kp]),
        "rms_position_error_m": float(np.sqrt(np.mean(pos**2))),
        "max_heading_error_rad": float(head[kh]),
        "max_heading_error_time_s": float(t_s[kh]),
        "final_position_error_m": float(pos[-1]),
        "final_heading_error_rad": float(error["heading_rad"][-1]),
    }


def diagnostics_summary(run: RunData) -> dict[str, Any]:
    """Worst level and ERROR count per diagnostic status name."""
    out: dict[str, Any] = {}
    for rec in run.diagnostics or []:
        entry = out.setdefault(rec.name, {"worst_level": 0, "error_count": 0, "warn_count": 0})
        if rec.level <= 2:  # STALE (3) says nothing about the vehicle
            entry["worst_level"] = max(entry["worst_level"], rec.level)
        entry["error_count"] += rec.level == 2
        entry["warn_count"] += rec.level == 1
    return out
