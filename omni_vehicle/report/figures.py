"""The paper's Fig. 14-22 (and the internal force) as PNG files, from an :class:`Analysis`.

matplotlib's Agg renderer through :class:`matplotlib.figure.Figure` objects (no pyplot state, no
display). Every figure function takes the analysis and returns a ``Figure``, or raises
:class:`MissingData` saying which topic it needs; :data:`FIGURES` lists them in order with their
file names. Pods keep one colour in every figure (C0 = pod 1). Layout is fixed in inches (no
constrained layout: it doubled the drawing time) and legends sit above the axes, out of the
data.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
from matplotlib import colormaps  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from omni_vehicle.interfaces import (  # noqa: E402
    TRACTION_ERROR,
    TRACTION_WARN,
    steer_joint,
    wheel_joint,
)
from omni_vehicle.report.analysis import Analysis  # noqa: E402
from omni_vehicle.report.slip import (  # noqa: E402
    has_slip_fields,
    pod_slip_totals,
    sliding_intervals,
)
from omni_vehicle.report.summary import beta_at, motor_limits, slip_intervals  # noqa: E402

DPI = 100
_CMD_STYLE = {"color": "0.3", "linestyle": "--", "linewidth": 1.5}
_TITLE_IN = 0.32  # suptitle band at the top, inches
_LEGEND_IN = 0.35  # legend band under it


class MissingData(Exception):
    """A figure cannot be drawn: the message names the missing topic or input."""


def _pod_color(i: int) -> str:
    return f"C{i % 10}"


def _need(a: Analysis, *names: str) -> None:
    missing = [n for n in names if getattr(a.run, n, None) is None]
    if missing:
        raise MissingData("needs " + ", ".join(missing))


def _new_figure(
    width_in: float,
    height_in: float,
    nrows: int = 1,
    ncols: int = 1,
    *,
    legend_band: bool = True,
    extra_top_in: float = 0.0,
    left_in: float = 0.95,
    right_in: float = 0.3,
    bottom_in: float = 0.6,
    hspace: float = 0.12,
    wspace: float = 0.22,
    **subplot_kw,
):
    """A Figure with a fixed layout: title band, optional legend band, then the axes grid."""
    fig = Figure(figsize=(width_in, height_in), dpi=DPI)
    top_in = _TITLE_IN + (_LEGEND_IN if legend_band else 0.0) + 0.12 + extra_top_in
    fig.subplots_adjust(
        left=left_in / width_in,
        right=1.0 - right_in / width_in,
        bottom=bottom_in / height_in,
        top=1.0 - top_in / height_in,
        hspace=hspace,
        wspace=wspace,
    )
    axes = fig.subplots(nrows, ncols, **subplot_kw) if nrows * ncols else None
    return fig, axes


def _finish(fig: Figure, title: str, handles=None, ncol: int | None = None) -> Figure:
    """Title in the top band; the legend of ``handles`` (artists with labels) under it."""
    h = fig.get_figheight()
    fig.suptitle(title, fontsize=13, fontweight="bold", y=1.0 - 0.08 / h, va="top")
    if handles:
        fig.legend(
            handles=handles,
            loc="center",
            bbox_to_anchor=(0.5, 1.0 - (_TITLE_IN + _LEGEND_IN / 2 + 0.04) / h),
            ncol=ncol or len(handles),
            frameon=False,
            fontsize=10,
        )
    fig.align_ylabels()
    return fig


def _per_pod_lines(ax, t, values, scale=1.0, label_fmt="pod {i}", **kw) -> list:
    lines = []
    for i in range(values.shape[1]):
        (line,) = ax.plot(t, values[:, i] * scale, color=_pod_color(i), **kw)
        line.set_label(label_fmt.format(i=i + 1))
        lines.append(line)
    return lines


def _time_axis(ax, label: bool = True) -> None:
    ax.set_xlabel("time t (s)" if label else "")
    ax.grid(True, alpha=0.35)


def _path_extent(*xy: np.ndarray) -> float:
    pts = np.concatenate([p[:, :2] for p in xy if p is not None and len(p)])
    span = np.ptp(pts, axis=0)
    return float(max(span.max(), 1.0))


def _even_along_path(pose: np.ndarray, n: int, radius_m: float = 1.0) -> np.ndarray:
    """``n`` sample indices evenly spaced in travelled distance + radius * turned angle."""
    step = np.hypot(*np.diff(pose[:, :2], axis=0).T) + radius_m * np.abs(np.diff(pose[:, 2]))
    s = np.concatenate(([0.0], np.cumsum(step)))
    if s[-1] <= 0.0:
        return np.array([0])
    return np.unique(np.searchsorted(s, np.linspace(0.0, s[-1], n)).clip(0, len(pose) - 1))


def _arrows(ax, pose, idx, length_m, color="0.15", zorder=6) -> None:
    """Heading arrows at ``pose[idx]``; the axes limits include their tips (quiver's do not)."""
    tips = pose[idx, :2] + length_m * np.column_stack((np.cos(pose[idx, 2]), np.sin(pose[idx, 2])))
    ax.update_datalim(np.vstack((tips, pose[idx, :2])))
    ax.autoscale_view()
    ax.quiver(
        pose[idx, 0],
        pose[idx, 1],
        np.cos(pose[idx, 2]) * length_m,
        np.sin(pose[idx, 2]) * length_m,
        angles="xy",
        scale_units="xy",
        scale=1.0,
        color=color,
        width=0.0045,
        zorder=zorder,
    )


# ------------------------------------------------------------------------------------ Fig. 14
def fig14_target_trajectory(a: Analysis) -> Figure:
    """Commanded path in the plane and commanded X, Y, theta against time."""
    if a.cmd is None:
        raise MissingData("needs cmd_vel (or cmd_vel_limited)")
    t, pose = a.cmd.t_s, a.cmd_pose
    fig, _ = _new_figure(13, 6.5, 0, 0)
    gs = fig.add_gridspec(3, 2, width_ratios=(1.1, 1), hspace=0.12, wspace=0.2)
    ax = fig.add_subplot(gs[:, 0])
    (path,) = ax.plot(pose[:, 0], pose[:, 1], color="C3", linewidth=2.2, label="target path")
    length = 0.08 * _path_extent(pose)
    _arrows(ax, pose, _even_along_path(pose, 14), length)
    (start,) = ax.plot(*pose[0, :2], "o", color="g", markersize=9, label="start", zorder=7)
    (end,) = ax.plot(*pose[-1, :2], "s", color="k", markersize=8, label="end", zorder=7)
    (arrow,) = ax.plot(
        [], [], color="0.15", marker=r"$\rightarrow$", markersize=14, linestyle="", label="heading"
    )
    ax.set_xlabel("X (m)")
    ax.set_ylabel("Y (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.margins(0.1)
    ax.grid(True, alpha=0.35)
    labels = ("X (m)", "Y (m)", "theta (rad)")
    for k in range(3):
        axk = fig.add_subplot(gs[k, 1])
        axk.plot(t, pose[:, k], color="C3", linewidth=1.8)
        axk.set_ylabel(labels[k])
        _time_axis(axk, label=k == 2)
        if k < 2:
            axk.tick_params(labelbottom=False)
    title = f"Fig. 14  Target trajectory (integral of {a.summary.get('cmd_source')})"
    return _finish(fig, title, [path, arrow, start, end])


# ------------------------------------------------------------------------------------ Fig. 15
def fig15_normal_load(a: Analysis) -> Figure:
    """Normal load F_z on each wheel against time."""
    _need(a, "traction")
    tr = a.run.traction
    fz = tr.field("normal_load_N")
    fig, ax = _new_figure(11, 5.5)
    lines = _per_pod_lines(ax, tr.t_s, fz, scale=1e-3, linewidth=1.8)
    share = ax.axhline(np.nanmean(fz) * 1e-3, **_CMD_STYLE, label="mean (equal share)")
    ax.set_ylabel("normal load F_z (kN)")
    _time_axis(ax)
    return _finish(fig, "Fig. 15  Normal load on each wheel (Eq. 21)", [*lines, share])


# ------------------------------------------------------------------------------------ Fig. 16
def fig16_resistance(a: Analysis) -> Figure:
    """Rolling and turning resistance torques per wheel."""
    _need(a, "traction")
    tr = a.run.traction
    fig, axes = _new_figure(11, 7, 2, 1, sharex=True)
    lines = _per_pod_lines(axes[0], tr.t_s, tr.field("rolling_resistance_Nm"), linewidth=1.6)
    axes[0].set_ylabel("rolling resistance (N m)")
    _per_pod_lines(axes[1], tr.t_s, tr.field("turning_resistance_Nm"), linewidth=1.6)
    axes[1].set_ylabel("turning resistance (N m)")
    _time_axis(axes[0], label=False)
    _time_axis(axes[1])
    return _finish(fig, "Fig. 16  Rolling and turning resistance (Eq. 24-30)", lines)


# ------------------------------------------------------------------------------------ Fig. 17
def fig17_time_response(a: Analysis) -> Figure:
    """Measured X, Y, theta against the commanded trajectory."""
    _need(a, "odom")
    od = a.run.odom
    fig, axes = _new_figure(11, 8, 3, 1, sharex=True)
    labels = ("X (m)", "Y (m)", "theta (rad)")
    handles = []
    for k, ax in enumerate(axes):
        (meas,) = ax.plot(
            od.t_s, od.pose_world[:, k], color="C0", linewidth=2.2, label="measured (odom)"
        )
        if a.cmd_pose_at_odom is not None:
            (cmd,) = ax.plot(od.t_s, a.cmd_pose_at_odom[:, k], **_CMD_STYLE, label="command")
            handles = [meas, cmd]
        else:
            handles = [meas]
        ax.set_ylabel(labels[k])
        _time_axis(ax, label=k == 2)
    return _finish(fig, "Fig. 17  Time response", handles)


# ------------------------------------------------------------------------------------ Fig. 18
def _outline_body(vehicle) -> np.ndarray:
    """Closed rectangle around the steering axes grown by the largest pod offset, (5, 2) m."""
    s = np.array([p.position_m for p in vehicle.pods])
    pad = max(p.offset_m for p in vehicle.pods)
    x0, y0 = s.min(axis=0) - pad
    x1, y1 = s.max(axis=0) + pad
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]])


def _draw_vehicles(ax, a: Analysis, idx: np.ndarray) -> list:
    """Outline, wheels and heading arrow at the odom samples ``idx``; legend handles."""
    from omni_vehicle.model.geometry import pod_frames

    od, vehicle = a.run.odom, a.vehicle
    n = vehicle.n_pods
    beta = beta_at(a.run.joint_states, od.t_s[idx], n)
    if beta is None:
        return []
    frames = pod_frames(vehicle, beta)
    outline = _outline_body(vehicle)
    axes_b = np.array([p.position_m for p in vehicle.pods])
    radius = np.array([p.wheel_radius_m for p in vehicle.pods])
    greys = colormaps["Greys"]
    labelled: list[np.ndarray] = []
    for j, k in enumerate(idx):
        x, y, th = od.pose_world[k]
        c, s = np.cos(th), np.sin(th)
        rot = np.array([[c, -s], [s, c]])
        ow = outline @ rot.T + (x, y)
        shade = 0.35 + 0.55 * j / max(len(idx) - 1, 1)
        ax.fill(ow[:, 0], ow[:, 1], color=greys(shade), alpha=0.06, zorder=1)
        ax.plot(ow[:, 0], ow[:, 1], color=greys(shade), linewidth=1.3, zorder=4)
        for i in range(n):
            sw = axes_b[i] @ rot.T + (x, y)
            cw = frames.contact_m[j, i] @ rot.T + (x, y)
            hw = frames.heading[j, i] @ rot.T
            wheel = np.array([cw - radius[i] * hw, cw + radius[i] * hw])
            ax.plot([sw[0], cw[0]], [sw[1], cw[1]], color=_pod_color(i), linewidth=1.0, zorder=5)
            ax.plot(
                wheel[:, 0],
                wheel[:, 1],
                color=_pod_color(i),
                linewidth=3.6,
                solid_capstyle="butt",
                zorder=6,
            )
        if all(np.hypot(x - p[0], y - p[1]) > 0.6 for p in labelled):
            ax.annotate(
                f"{od.t_s[k]:.0f} s",
                (x, y),
                textcoords="offset points",
                xytext=(6, -12),
                fontsize=9,
                color="0.15",
                zorder=8,
            )
            labelled.append(np.array([x, y]))
    _arrows(ax, od.pose_world, idx, 0.6, zorder=7)
    handles = [
        ax.plot([], [], color=_pod_color(i), linewidth=3.6, label=f"pod {i + 1} wheel")[0]
        for i in range(n)
    ]
    handles.append(
        ax.plot([], [], color="0.4", linewidth=1.3, label="outline (time order: light to dark)")[0]
    )
    return handles


def fig18_spatial_response(a: Analysis) -> Figure:
    """Measured and commanded path with the vehicle outline and pod headings at intervals."""
    _need(a, "odom")
    od = a.run.odom
    fig, ax = _new_figure(10.5, 9.5, legend_band=True)
    handles = []
    if a.cmd_pose is not None:
        handles += ax.plot(
            a.cmd_pose[:, 0], a.cmd_pose[:, 1], **_CMD_STYLE, label="command", zorder=3
        )
    handles += ax.plot(
        od.pose_world[:, 0],
        od.pose_world[:, 1],
        color="C0",
        linewidth=2.2,
        label="measured (odom)",
        zorder=3,
    )
    if a.run.wheel_odom is not None:  # what the drive controller believes (drifts under slip)
        wo = a.run.wheel_odom.pose_world
        handles += ax.plot(wo[:, 0], wo[:, 1], color="C4", linewidth=1.8, linestyle="-.",
                           label="wheel odometry (wheel_odom)", zorder=3)
    title = "Fig. 18  Spatial response: outline, wheels and heading at intervals"
    if a.vehicle is not None and a.run.joint_states is not None:
        handles += _draw_vehicles(ax, a, _even_along_path(od.pose_world, 9))
    else:
        title += " (no outline: needs joint_states and the vehicle)"
    ax.set_xlabel("X (m)")
    ax.set_ylabel("Y (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.35)
    return _finish(fig, title, handles, ncol=4)


# ------------------------------------------------------------------------------------ Fig. 19
def fig19_tracking_error(a: Analysis) -> Figure:
    """Position (along / cross track) and heading error against time."""
    _need(a, "odom")
    if a.error is None:
        raise MissingData("needs cmd_vel (or cmd_vel_limited)")
    t, e = a.run.odom.t_s, a.error
    fig, axes = _new_figure(11, 7, 2, 1, sharex=True)
    h = axes[0].plot(t, e["along_m"] * 1e3, color="C0", linewidth=1.5, label="along track (x)")
    h += axes[0].plot(t, e["cross_m"] * 1e3, color="C1", linewidth=1.5, label="cross track (y)")
    h += axes[0].plot(t, e["position_m"] * 1e3, color="k", linewidth=2.0, label="|position|")
    axes[0].set_ylabel("position error (mm)")
    h += axes[1].plot(t, e["heading_rad"] * 1e3, color="C2", linewidth=1.8, label="heading")
    axes[1].set_ylabel("heading error (mrad)")
    for k, ax in enumerate(axes):
        _time_axis(ax, label=k == 1)
        ax.axhline(0.0, color="0.5", linewidth=0.8)
    title = "Fig. 19  Tracking error (measured - command; x, y = commanded body axes)"
    return _finish(fig, title, h)


# ------------------------------------------------------------------------------------ Fig. 20
def _grid(n: int) -> tuple[int, int]:
    cols = 2 if n > 1 else 1
    return (n + cols - 1) // cols, cols


def fig20_traction(a: Analysis) -> Figure:
    """Ground force against the friction limit per pod, slip intervals shaded."""
    _need(a, "traction")
    tr = a.run.traction
    force, limit = tr.field("ground_force_N"), tr.field("friction_limit_N")
    util = tr.field("traction_utilization")
    slips = slip_intervals(tr.t_s, util)
    rows, cols = _grid(tr.n_pods)
    fig, axes = _new_figure(
        12.5,
        3.0 * rows + 1.4,
        rows,
        cols,
        sharex=True,
        sharey=True,
        squeeze=False,
        hspace=0.28,
        wspace=0.08,
    )
    dt = float(np.median(np.diff(tr.t_s))) if tr.t_s.size > 1 else 0.0
    slid = []  # intervals where a pod actually slid (friction contact), if recorded
    if has_slip_fields(tr):
        slid = sliding_intervals(tr.t_s, np.nan_to_num(tr.field("sliding")) >= 0.5,
                                 np.nan_to_num(tr.field("slip_speed_mps")))
        totals = pod_slip_totals(tr)
    handles = []
    for i in range(tr.n_pods):
        ax = axes.flat[i]
        lim = ax.plot(
            tr.t_s, limit[:, i] * 1e-3, color="k", linewidth=1.8, label="friction limit mu F_z"
        )
        warn = ax.plot(
            tr.t_s,
            TRACTION_WARN * limit[:, i] * 1e-3,
            color="0.5",
            linestyle=":",
            linewidth=1.2,
            label=f"{TRACTION_WARN:g} x limit (warning)",
        )
        ax.plot(tr.t_s, force[:, i] * 1e-3, color=_pod_color(i), linewidth=1.8)
        for s in (s for s in slips if s["pod"] == i + 1):
            ax.axvspan(
                s["start_s"] - dt / 2, s["end_s"] + dt / 2, color="red", alpha=0.25, linewidth=0
            )
        for s in (s for s in slid if s["pod"] == i + 1):  # a band along the top of the axes
            ax.axvspan(s["start_s"] - dt / 2, s["end_s"] + dt / 2, ymin=0.9, ymax=1.0,
                       color="purple", alpha=0.75, linewidth=0)
        umax = float(np.nanmax(util[:, i])) if np.isfinite(util[:, i]).any() else float("nan")
        verdict = "  SLIP" if umax >= TRACTION_ERROR else ""
        if has_slip_fields(tr):
            verdict += f", slid {totals[i]['time_sliding_s']:.2f} s"
        ax.set_title(f"pod {i + 1}: max utilisation {umax:.2f}{verdict}", fontsize=10.5)
        if i % cols == 0:
            ax.set_ylabel("force (kN)")
        ax.set_ylim(bottom=0.0)
        _time_axis(ax, label=i >= tr.n_pods - cols)
        if i == 0:
            handles = lim + warn
    for ax in axes.flat[tr.n_pods :]:
        ax.set_visible(False)
    handles.append(
        axes.flat[0].plot(
            [], [], color="0.4", linewidth=1.8, label="ground force |lambda| (pod colour)"
        )[0]
    )
    handles.append(
        axes.flat[0].fill_between(
            [], [], color="red", alpha=0.25, label="predicted slip (utilisation >= 1)"
        )
    )
    if has_slip_fields(tr):
        handles.append(axes.flat[0].fill_between(
            [], [], color="purple", alpha=0.75, label="slid (sliding = 1)"))
    title = "Fig. 20  Traction: wheel/ground force (Lagrange multipliers) against friction"
    return _finish(fig, title, handles)


# --------------------------------------------------------------------------------- Fig. 21, 22
def _limit(vehicle, name: str) -> float | None:
    limits = motor_limits(vehicle, name)
    return None if limits is None else limits.torque_Nm


def _joint_torques(a: Analysis, joint, title: str, what: str) -> Figure:
    _need(a, "joint_states")
    js = a.run.joint_states
    n = a.run.n_pods or 0
    cols = [js.names.index(joint(i)) for i in range(n) if joint(i) in js.names]
    if not cols:
        raise MissingData(f"joint_states has no {what} joints")
    fig, axes = _new_figure(11, 7.5, 2, 1, sharex=True, height_ratios=(2, 1))
    handles = []
    for i, c in enumerate(cols):
        handles += axes[0].plot(
            js.t_s, js.effort[:, c], color=_pod_color(i), linewidth=1.6, label=js.names[c]
        )
        axes[1].plot(
            js.t_s, js.effort[:, c] * js.velocity[:, c], color=_pod_color(i), linewidth=1.3
        )
    limits = [_limit(a.vehicle, js.names[c]) for c in cols]
    if limits and all(v is not None for v in limits) and len(set(limits)) == 1:
        for sign in (1.0, -1.0):
            (lim,) = axes[0].plot(
                js.t_s[[0, -1]],
                [sign * limits[0]] * 2,
                color="k",
                linestyle="--",
                linewidth=1.2,
                label="motor torque limit",
            )
        handles.append(lim)
    axes[0].set_ylabel(f"{what} motor torque (N m)")
    axes[1].set_ylabel("power torque x rate (W)")
    for k, ax in enumerate(axes):
        _time_axis(ax, label=k == 1)
        ax.axhline(0.0, color="0.5", linewidth=0.8)
    return _finish(fig, title, handles)


def fig21_wheel_torques(a: Analysis) -> Figure:
    """Wheel motor torques (and power) per pod."""
    return _joint_torques(a, wheel_joint, "Fig. 21  Wheel torques", "wheel")


def fig22_turning_torques(a: Analysis) -> Figure:
    """Steering (turning) motor torques (and power) per pod."""
    return _joint_torques(a, steer_joint, "Fig. 22  Turning (steering) torques", "steering")


# ------------------------------------------------------------------------------ internal force
def fig_internal_force(a: Analysis) -> Figure:
    """Magnitude of the self-equilibrated (fighting) ground force of each pod."""
    _need(a, "traction", "joint_states")
    if a.internal_force_N is None:
        raise MissingData(a.summary.get("internal_force", {}).get("note", "not computed"))
    tr = a.run.traction
    fig, ax = _new_figure(11, 5.5)
    lines = _per_pod_lines(ax, tr.t_s, a.internal_force_N * 1e-3, linewidth=1.7)
    ax.set_ylabel("internal force |F_int,i| (kN)")
    ax.set_ylim(bottom=0.0)
    _time_axis(ax)
    title = "Internal (fighting) force per pod: the part with zero net force and moment"
    return _finish(fig, title, lines)


# ---------------------------------------------------------------------------------------- slip
def fig_slip(a: Analysis) -> Figure:
    """Slip speed and friction power of each pod against time (friction contact only)."""
    _need(a, "traction")
    tr = a.run.traction
    if not has_slip_fields(tr):
        raise MissingData("needs the slip fields of the traction rows")
    fig, axes = _new_figure(11, 7, 2, 1, sharex=True)
    lines = _per_pod_lines(axes[0], tr.t_s, tr.field("slip_speed_mps") * 1e3, linewidth=1.6)
    axes[0].set_ylabel("slip speed |v_slip| (mm/s)")
    _per_pod_lines(axes[1], tr.t_s, tr.field("friction_power_W"), linewidth=1.6)
    axes[1].set_ylabel("friction power (W)")
    for k, ax in enumerate(axes):
        ax.set_ylim(bottom=0.0)
        _time_axis(ax, label=k == 1)
    title = "Wheel slip: contact-point slip speed and the power the sliding friction dissipates"
    return _finish(fig, title, lines)


#: Figures drawn only when the run has their data (no "skipped" entry otherwise, so a bag
#: without it gives the report it always gave): (name, file name, function, available).
OPTIONAL_FIGURES: tuple[tuple[str, str, Callable[[Analysis], Figure],
                              Callable[[Analysis], bool]], ...] = (
    ("slip", "slip.png", fig_slip, lambda a: has_slip_fields(a.run.traction)),
)

#: (name, file name, function), in report order.
FIGURES: tuple[tuple[str, str, Callable[[Analysis], Figure]], ...] = (
    ("fig14", "fig14_target_trajectory.png", fig14_target_trajectory),
    ("fig15", "fig15_normal_load.png", fig15_normal_load),
    ("fig16", "fig16_resistance.png", fig16_resistance),
    ("fig17", "fig17_time_response.png", fig17_time_response),
    ("fig18", "fig18_spatial_response.png", fig18_spatial_response),
    ("fig19", "fig19_tracking_error.png", fig19_tracking_error),
    ("fig20", "fig20_traction.png", fig20_traction),
    ("fig21", "fig21_wheel_torques.png", fig21_wheel_torques),
    ("fig22", "fig22_turning_torques.png", fig22_turning_torques),
    ("internal_force", "internal_force.png", fig_internal_force),
)


def write_figures(a: Analysis, out_dir: Path) -> tuple[dict[str, Path], dict[str, str]]:
    """Draw every figure that the data allows into ``out_dir``.

    Returns
    -------
    written : dict of str to Path
        Figure name -> PNG path.
    skipped : dict of str to str
        Figure name -> why it was not drawn (a missing topic, or the error that stopped it: one
        bad figure never costs the others or the summary).
    """
    written, skipped = {}, {}
    optional = tuple((n, f, fn) for n, f, fn, available in OPTIONAL_FIGURES if available(a))
    for name, filename, func in FIGURES + optional:
        try:
            fig = func(a)
            path = Path(out_dir) / filename
            fig.savefig(path, dpi=DPI)
        except MissingData as exc:
            skipped[name] = str(exc)
            continue
        except Exception as exc:
            skipped[name] = f"failed: {exc!r}"
            continue
        written[name] = path
    return written, skipped
