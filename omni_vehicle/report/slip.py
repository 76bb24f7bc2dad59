"""Slip numbers of a recorded run: how long each pod slid, how far, the heat, the odometry drift.

Pure functions on :class:`~omni_vehicle.report.loader.RunData`; :func:`merge_slip_summary` adds
them to the summary mapping as one ``slip`` section, and :func:`slip_markdown` writes its part of
``summary.md``. A run without the slip fields of the ``traction`` rows
(:data:`omni_vehicle.interfaces.SLIP_TRACTION_FIELDS`) and without ``wheel_odom`` gets no
``slip`` section at all, so older bags give the report they always gave.

Definitions (per pod i, over the traction samples, time integrals by the trapezoidal rule on
the sample times, as the motor numbers of :mod:`.summary`; non-finite samples count as 0):

* ``time_sliding_s`` = int sliding_i dt, with sliding_i = 1 while the pod slides, else 0;
* ``slip_distance_m`` = int |v_slip,i| dt (``slip_speed_mps``): how far the contact point
  slid over the ground;
* ``friction_energy_J`` = int P_fric,i dt (``friction_power_W``): heat the sliding friction
  dissipated in the tire and floor;
* a sliding interval is a maximal run of samples of one pod with sliding_i = 1; start and end
  are its first and last sample times (as the predicted-slip intervals of :mod:`.summary`);
* wheel-odometry drift: between the last ``odom`` pose (the plant's ground truth) and the last
  ``wheel_odom`` pose (what the drive controller believes), the distance of the positions (m)
  and the heading difference odom - wheel_odom wrapped to (-pi, pi] (rad).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from omni_vehicle.interfaces import SLIP_TRACTION_FIELDS
from omni_vehicle.report.series import OdomSeries, RunData, TractionSeries
from omni_vehicle.report.trajectory import wrap_angle

DEFINITIONS = {
    "time_sliding_s": "time integral of the traction field sliding (1 while the pod slides), "
    "trapezoidal rule on sample times",
    "slip_distance_m": "time integral of slip_speed_mps (trapezoidal): distance the contact "
    "point slid over the ground",
    "friction_energy_J": "time integral of friction_power_W (trapezoidal): heat of the sliding "
    "friction",
    "sliding_interval": "maximal run of one pod's samples with sliding = 1; start/end = first/"
    "last sample time",
    "wheel_odometry_drift": "last odom pose - last wheel_odom pose: position distance (m) and "
    "heading difference wrapped to (-pi, pi] (rad)",
}


def _trapz(y: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Trapezoidal integral of each column of ``y`` (K, N) over ``t`` (K,); 0 for K < 2."""
    if t.size < 2:
        return np.zeros(y.shape[1:])
    return np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)[:, None], axis=0)


def has_slip_fields(tr: TractionSeries | None) -> bool:
    """Whether the traction rows carry every slip field."""
    return tr is not None and tr.has(*SLIP_TRACTION_FIELDS)


def _slip_arrays(tr: TractionSeries) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(sliding as bool, slip speed, friction power), each (K, N), non-finite -> 0 / False."""
    sliding = np.nan_to_num(tr.field("sliding"), nan=0.0, posinf=0.0, neginf=0.0) >= 0.5
    speed = np.nan_to_num(tr.field("slip_speed_mps"), nan=0.0, posinf=0.0, neginf=0.0)
    power = np.nan_to_num(tr.field("friction_power_W"), nan=0.0, posinf=0.0, neginf=0.0)
    return sliding, speed, power


def sliding_intervals(t_s: np.ndarray, sliding: np.ndarray,
                      slip_speed: np.ndarray) -> list[dict[str, Any]]:
    """Maximal runs of samples in which a pod slid, per pod.

    Parameters
    ----------
    t_s : ndarray, shape (K,)
    sliding : ndarray of bool, shape (K, N)
    slip_speed : ndarray, shape (K, N)
        m/s.

    Returns
    -------
    list of dict
        ``{"pod": i (1-based), "start_s", "end_s", "duration_s", "peak_slip_speed_mps"}``,
        sorted by start time then pod.
    """
    out = []
    for i in range(sliding.shape[1]):
        edges = np.diff(np.concatenate(([0], sliding[:, i].astype(np.int8), [0])))
        starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
        for a, b in zip(starts, ends, strict=True):
            out.append({
                "pod": i + 1,
                "start_s": float(t_s[a]),
                "end_s": float(t_s[b]),
                "duration_s": float(t_s[b] - t_s[a]),
                "peak_slip_speed_mps": float(np.max(slip_speed[a : b + 1, i])),
            })
    return sorted(out, key=lambda d: (d["start_s"], d["pod"]))


def pod_slip_totals(tr: TractionSeries, arrays=None) -> list[dict[str, Any]]:
    """Per pod: time sliding, slip distance, friction energy and peaks (module docstring).

    ``arrays``: :func:`_slip_arrays` of ``tr`` when the caller has them already.
    """
    sliding, speed, power = _slip_arrays(tr) if arrays is None else arrays
    t = tr.t_s
    time_s = _trapz(sliding.astype(float), t)
    dist = _trapz(speed, t)
    energy = _trapz(power, t)
    return [
        {
            "pod": i + 1,
            "time_sliding_s": float(time_s[i]),
            "slip_distance_m": float(dist[i]),
            "friction_energy_J": float(energy[i]),
            "peak_slip_speed_mps": float(np.max(speed[:, i])) if t.size else 0.0,
            "peak_friction_power_W": float(np.max(power[:, i])) if t.size else 0.0,
        }
        for i in range(tr.n_pods)
    ]


def wheel_odometry_drift(odom: OdomSeries, wheel_odom: OdomSeries) -> dict[str, Any] | None:
    """Distance and heading difference between the last ``odom`` and ``wheel_odom`` poses.

    Returns None when either series is empty.
    """
    if not (odom.t_s.size and wheel_odom.t_s.size):
        return None
    truth, est = odom.pose_world[-1], wheel_odom.pose_world[-1]
    return {
        "distance_m": float(np.hypot(truth[0] - est[0], truth[1] - est[1])),
        "yaw_rad": float(wrap_angle(np.array(truth[2] - est[2]))),
        "odom_time_s": float(odom.t_s[-1]),
        "wheel_odom_time_s": float(wheel_odom.t_s[-1]),
        "odom_pose": [float(v) for v in truth],
        "wheel_odom_pose": [float(v) for v in est],
    }


def slip_summary(run: RunData) -> dict[str, Any] | None:
    """The ``slip`` section of summary.json, or None when the run has nothing to say about slip.

    Keys: ``pods`` (list of :func:`pod_slip_totals` entries, or None without the slip fields),
    ``sliding_intervals``, ``total_friction_energy_J``, ``wheel_odometry_drift``
    (:func:`wheel_odometry_drift`, or None without ``odom`` and ``wheel_odom``).
    """
    tr = run.traction
    slip_fields = has_slip_fields(tr)
    if not slip_fields and run.wheel_odom is None:
        return None
    out: dict[str, Any] = {"pods": None, "sliding_intervals": [],
                           "total_friction_energy_J": None, "wheel_odometry_drift": None}
    if slip_fields:
        arrays = _slip_arrays(tr)
        pods = pod_slip_totals(tr, arrays)
        sliding, speed, _ = arrays
        out["pods"] = pods
        out["sliding_intervals"] = sliding_intervals(tr.t_s, sliding, speed)
        out["total_friction_energy_J"] = float(sum(p["friction_energy_J"] for p in pods))
    if run.odom is not None and run.wheel_odom is not None:
        out["wheel_odometry_drift"] = wheel_odometry_drift(run.odom, run.wheel_odom)
    return out


def merge_slip_summary(summary: dict[str, Any], run: RunData) -> None:
    """Add the ``slip`` section (and its definitions) to ``summary`` when the run has one."""
    section = slip_summary(run)
    if section is None:
        return
    summary["slip"] = section
    summary.setdefault("definitions", {}).update(DEFINITIONS)


def _fmt(v, digits: int = 4) -> str:
    return "n/a" if v is None else f"{v:.{digits}g}" if isinstance(v, float) else str(v)


def slip_markdown(summary: dict[str, Any]) -> list[str]:
    """The ``## Slip`` lines of summary.md (none when the summary has no ``slip`` section)."""
    slip = summary.get("slip")
    if not slip:
        return []
    lines = ["", "## Slip", ""]
    pods = slip.get("pods")
    if pods:
        lines += [
            "| pod | time sliding (s) | slip distance (m) | friction energy (J) | "
            "peak slip speed (m/s) | peak friction power (W) |",
            "|---|---|---|---|---|---|",
        ]
        lines += [
            f"| {p['pod']} | {_fmt(p['time_sliding_s'])} | {_fmt(p['slip_distance_m'])} | "
            f"{_fmt(p['friction_energy_J'])} | {_fmt(p['peak_slip_speed_mps'])} | "
            f"{_fmt(p['peak_friction_power_W'])} |"
            for p in pods
        ]
        n = len(slip["sliding_intervals"])
        lines += ["", f"{n} sliding interval(s); total friction energy "
                      f"{_fmt(slip['total_friction_energy_J'])} J (time integrals, trapezoidal)."]
    else:
        lines.append("No slip fields in the traction rows (a no-slip run or an older bag).")
    drift = slip.get("wheel_odometry_drift")
    if drift:
        lines += ["", f"Wheel-odometry drift at the end: {_fmt(drift['distance_m'])} m and "
                      f"{_fmt(drift['yaw_rad'])} rad (odom - wheel_odom, last poses)."]
    return lines
