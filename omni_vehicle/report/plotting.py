"""The report figures' shared layout and drawing helpers (fixed-inch layout, pod colours).

Layout is fixed in inches (no constrained layout: it doubled the drawing time): a title band at
the top, an optional legend band under it, then the axes grid. Pods keep one colour in every
figure (C0 = pod 1).
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
from matplotlib import colormaps  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from omni_vehicle.report.analysis import Analysis  # noqa: E402
from omni_vehicle.report.summary import beta_at  # noqa: E402

DPI = 100
CMD_STYLE = {"color": "0.3", "linestyle": "--", "linewidth": 1.5}
_TITLE_IN = 0.32  # suptitle band at the top, inches
_LEGEND_IN = 0.35  # legend band under it


class MissingData(Exception):
    """A figure cannot be drawn: the message names the missing topic or input."""


def pod_color(i: int) -> str:
    return f"C{i % 10}"


def need(a: Analysis, *names: str) -> None:
    missing = [n for n in names if getattr(a.run, n, None) is None]
    if missing:
        raise MissingData("needs " + ", ".join(missing))


def new_figure(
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


def finish(fig: Figure, title: str, handles=None, ncol: int | None = None) -> Figure:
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


def per_pod_lines(ax, t, values, scale=1.0, label_fmt="pod {i}", **kw) -> list:
    lines = []
    for i in range(values.shape[1]):
        (line,) = ax.plot(t, values[:, i] * scale, color=pod_color(i), **kw)
        line.set_label(label_fmt.format(i=i + 1))
        lines.append(line)
    return lines


def time_axis(ax, label: bool = True) -> None:
    ax.set_xlabel("time t (s)" if label else "")
    ax.grid(True, alpha=0.35)


def path_extent(*xy: np.ndarray) -> float:
    pts = np.concatenate([p[:, :2] for p in xy if p is not None and len(p)])
    span = np.ptp(pts, axis=0)
    return float(max(span.max(), 1.0))


def even_along_path(pose: np.ndarray, n: int, radius_m: float = 1.0) -> np.ndarray:
    """``n`` sample indices evenly spaced in travelled distance + radius * turned angle."""
    step = np.hypot(*np.diff(pose[:, :2], axis=0).T) + radius_m * np.abs(np.diff(pose[:, 2]))
    s = np.concatenate(([0.0], np.cumsum(step)))
    if s[-1] <= 0.0:
        return np.array([0])
    return np.unique(np.searchsorted(s, np.linspace(0.0, s[-1], n)).clip(0, len(pose) - 1))


def arrows(ax, pose, idx, length_m, color="0.15", zorder=6) -> None:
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


def outline_body(vehicle) -> np.ndarray:
    """Closed rectangle around the steering axes grown by the largest pod offset, (5, 2) m."""
    s = np.array([p.position_m for p in vehicle.pods])
    pad = max(p.offset_m for p in vehicle.pods)
    x0, y0 = s.min(axis=0) - pad
    x1, y1 = s.max(axis=0) + pad
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]])


def draw_vehicles(ax, a: Analysis, idx: np.ndarray) -> list:
    """Outline, wheels and heading arrow at the odom samples ``idx``; legend handles."""
    from omni_vehicle.model.geometry import pod_frames

    od, vehicle = a.run.odom, a.vehicle
    n = vehicle.n_pods
    beta = beta_at(a.run.joint_states, od.t_s[idx], n)
    if beta is None:
        return []
    frames = pod_frames(vehicle, beta)
    outline = outline_body(vehicle)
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
            ax.plot([sw[0], cw[0]], [sw[1], cw[1]], color=pod_color(i), linewidth=1.0, zorder=5)
            ax.plot(
                wheel[:, 0],
                wheel[:, 1],
                color=pod_color(i),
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
    arrows(ax, od.pose_world, idx, 0.6, zorder=7)
    handles = [
        ax.plot([], [], color=pod_color(i), linewidth=3.6, label=f"pod {i + 1} wheel")[0]
        for i in range(n)
    ]
    handles.append(
        ax.plot([], [], color="0.4", linewidth=1.3, label="outline (time order: light to dark)")[0]
    )
    return handles
