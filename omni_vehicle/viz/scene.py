"""The marker scene as plain data: chassis, steering axes, wheels, ground forces, commanded path.

Everything is in the world frame (``odom``), so a viewer needs no transforms to draw it. Each
marker has a fixed ``(ns, id)`` (:data:`NAMESPACES`; one id per pod), so a viewer that receives
the scene again replaces the markers instead of accumulating them (RViz and Foxglove both key
markers by namespace and id).

Colours of the ground-force arrows follow the traction diagnostics: green below
:data:`~omni_vehicle.interfaces.TRACTION_WARN` (0.8) utilisation, amber from it, red from
:data:`~omni_vehicle.interfaces.TRACTION_ERROR` (1.0, slip predicted) or while the model reports
the wheel sliding (``StepOutput.sliding`` where the model has it).

Numpy only; :mod:`omni_vehicle.ros.viz` turns these into ``visualization_msgs/MarkerArray``, the
Foxglove bridge into ``foxglove.SceneUpdate``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from omni_vehicle.interfaces import TRACTION_ERROR, TRACTION_WARN
from omni_vehicle.viz.frames import CHASSIS_Z_M, chassis_box, joint_origins

GREEN = (0.1, 0.75, 0.2, 1.0)
AMBER = (1.0, 0.65, 0.0, 1.0)
RED = (0.9, 0.1, 0.1, 1.0)
CHASSIS_COLOR = (0.3, 0.5, 0.9, 1.0)
AXIS_COLOR = (0.95, 0.55, 0.1, 1.0)
WHEEL_COLOR = (0.15, 0.15, 0.15, 1.0)
PATH_COLOR = (0.8, 0.2, 0.8, 1.0)

#: Marker namespaces; ids are 0 for the chassis and the path, the pod index for the others.
NAMESPACES = ("chassis", "steering_axis", "wheel", "ground_force", "commanded_path")

#: Default arrow length per newton of ground force: 10 kN draws 1 m.
FORCE_SCALE_M_PER_N = 1e-4


class Marker(NamedTuple):
    """One marker in the world frame.

    Attributes
    ----------
    ns : str
        Namespace (:data:`NAMESPACES`).
    id : int
        Stable id within the namespace.
    kind : str
        ``line_strip``, ``arrow``, ``cylinder``.
    position : tuple of 3 float
        Pose of the marker (cylinders), m; zero for point-based markers.
    orientation : tuple of 4 float
        Quaternion (x, y, z, w).
    scale : tuple of 3 float
        RViz ``scale``: line width (line strips); shaft diameter, head diameter, head length
        (arrows); diameter x, diameter y, height (cylinders), m.
    color : tuple of 4 float
        RGBA in [0, 1].
    points : ndarray, shape (K, 3)
        Points in the world frame (line strips, arrows: start and end), m; empty otherwise.
    """

    ns: str
    id: int
    kind: str
    position: tuple[float, float, float]
    orientation: tuple[float, float, float, float]
    scale: tuple[float, float, float]
    color: tuple[float, float, float, float]
    points: np.ndarray


_NO_POINTS = np.zeros((0, 3))
_IDENTITY = (0.0, 0.0, 0.0, 1.0)


def traction_color(utilization, sliding=None) -> np.ndarray:
    """RGBA per pod, shape (N, 4): green < 0.8, amber, red from 1.0 (or NaN) or while sliding.

    Parameters
    ----------
    utilization : array_like, shape (N,)
        Traction utilisation (ground force / friction limit; ``inf`` for a lifted wheel).
    sliding : array_like of bool, shape (N,), optional
        The model's sliding flags; a sliding wheel is red whatever its utilisation.
    """
    u = np.asarray(utilization, dtype=float)
    red = ~(u < TRACTION_ERROR)  # NaN counts as red: the number cannot be trusted
    if sliding is not None:
        red |= np.asarray(sliding, dtype=bool).reshape(u.shape)
    amber = ~red & (u >= TRACTION_WARN)
    out = np.tile(np.asarray(GREEN), (u.size, 1))
    out[amber] = AMBER
    out[red] = RED
    return out


def _quat_zx(yaw: float, roll: float) -> tuple[float, float, float, float]:
    """Rotation yaw about z, then roll about the new x: q = q_z(yaw) q_x(roll)."""
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    return (cy * sr, sy * sr, sy * cr, cy * cr)


def scene_markers(
    vehicle,
    pose_world,
    beta,
    lambda_roll_N,
    lambda_lat_N,
    utilization,
    *,
    sliding=None,
    path_xy=None,
    force_scale_m_per_N: float = FORCE_SCALE_M_PER_N,
) -> list[Marker]:
    """The scene at one instant (see the module docstring).

    Parameters
    ----------
    vehicle : omni_vehicle.model.Vehicle
    pose_world : array_like, shape (3,)
        (X, Y, theta), m, m, rad.
    beta : array_like, shape (N,)
        Steering angles, rad.
    lambda_roll_N, lambda_lat_N : array_like, shape (N,)
        Ground force on each wheel along +h_i and +n_i, N.
    utilization : array_like, shape (N,)
        Traction utilisation per wheel.
    sliding : array_like of bool, shape (N,), optional
        The model's sliding flags (red whatever the utilisation).
    path_xy : array_like, shape (K, 2), optional
        Commanded path in the world frame, m (:class:`CommandedPath`); an empty strip if None.
    force_scale_m_per_N : float
        Arrow length per newton.

    Returns
    -------
    list of Marker
        ``2 + 3 N`` markers: chassis, per pod steering axis, wheel and ground force, then the path.
    """
    n = vehicle.n_pods
    X, Y, theta = (float(v) for v in np.asarray(pose_world, dtype=float).reshape(3))
    beta = np.asarray(beta, dtype=float).reshape(n)
    lr = np.asarray(lambda_roll_N, dtype=float).reshape(n)
    ll = np.asarray(lambda_lat_N, dtype=float).reshape(n)
    colors = traction_color(utilization, sliding)
    c, s = math.cos(theta), math.sin(theta)

    def world(x: float, y: float, z: float) -> tuple[float, float, float]:
        return (X + c * x - s * y, Y + s * x + c * y, z)

    (x0, x1), (y0, y1) = chassis_box(vehicle)
    corners = np.array(
        [world(x, y, CHASSIS_Z_M) for x, y in ((x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0))]
    )
    markers = [
        Marker("chassis", 0, "line_strip", (0.0, 0.0, 0.0), _IDENTITY, (0.04, 0.0, 0.0),
               CHASSIS_COLOR, corners)
    ]
    axes, wheels, forces = [], [], []
    for i, (pod, (steer_xyz, alpha, wheel_xyz)) in enumerate(
        zip(vehicle.pods, joint_origins(vehicle), strict=True)
    ):
        sx, sy = steer_xyz[0], steer_xyz[1]
        axes.append(Marker(
            "steering_axis", i, "line_strip", (0.0, 0.0, 0.0), _IDENTITY, (0.03, 0.0, 0.0),
            AXIS_COLOR, np.array([world(sx, sy, 0.0), world(sx, sy, CHASSIS_Z_M)]),
        ))
        yaw = alpha + float(beta[i])  # heading h_i in body axes
        hx, hy = math.cos(yaw), math.sin(yaw)
        d, r = wheel_xyz[0], wheel_xyz[2]
        px, py = sx + d * hx, sy + d * hy  # contact point p_i = s_i + d_i h_i
        diameter = 2.0 * pod.tire.outer_radius_m
        wheels.append(Marker(
            "wheel", i, "cylinder", world(px, py, r), _quat_zx(theta + yaw, 0.5 * math.pi),
            (diameter, diameter, pod.tire.width_m), WHEEL_COLOR, _NO_POINTS,
        ))
        fx, fy = lr[i] * hx - ll[i] * hy, lr[i] * hy + ll[i] * hx  # lambda_roll h + lambda_lat n
        start = world(px, py, 0.02)
        end = world(px + force_scale_m_per_N * fx, py + force_scale_m_per_N * fy, 0.02)
        forces.append(Marker(
            "ground_force", i, "arrow", (0.0, 0.0, 0.0), _IDENTITY, (0.05, 0.1, 0.1),
            tuple(float(v) for v in colors[i]), np.array([start, end]),
        ))
    markers += axes + wheels + forces
    if path_xy is None or len(path_xy) == 0:
        path = _NO_POINTS
    else:
        xy = np.asarray(path_xy, dtype=float).reshape(-1, 2)
        path = np.column_stack((xy, np.full(len(xy), 0.01)))
    markers.append(Marker("commanded_path", 0, "line_strip", (0.0, 0.0, 0.0), _IDENTITY,
                          (0.03, 0.0, 0.0), PATH_COLOR, path))
    return markers


class CommandedPath:
    """The path the commanded body twists describe, integrated from the pose at the first one.

    The same rule as the report's commanded trajectory
    (:func:`omni_vehicle.report.trajectory.integrate_twist`: each command held until the next,
    at most ``cmd_timeout_s``, integrated exactly with the commanded heading). Commands are
    queued cheaply (:meth:`add`) and integrated when the points are asked for (:meth:`points`),
    so a scene nobody looks at costs almost nothing.

    Parameters
    ----------
    max_points : int
        Longest polyline kept (older points are dropped), >= 2.
    min_spacing_m : float
        Points closer than this to the previous kept point are skipped.
    cmd_timeout_s : float
        Longest hold of one command, s.
    """

    def __init__(self, max_points: int = 5000, min_spacing_m: float = 0.02,
                 cmd_timeout_s: float = 0.5):
        if max_points < 2:
            raise ValueError(f"max_points must be >= 2, got {max_points!r}")
        self._max_points = int(max_points)
        self._spacing = float(min_spacing_m)
        self._timeout = float(cmd_timeout_s)
        self._queue: list[tuple[float, float, float, float]] = []
        self._last: tuple | None = None  # (t, twist) of the last command integrated
        self._pose: tuple[float, float, float] | None = None  # the pose at that command
        # the kept points: the last min(n, max_points) rows of a buffer twice that long, so a
        # scene copies one slice and dropping the oldest is an occasional block move
        self._xy = np.empty((2 * self._max_points, 2))
        self._n = 0

    def add(self, t_s: float, twist_body, pose_world=None) -> None:
        """Queue a command (v_x, v_y, omega) received at ``t_s``; the first one needs the pose
        it starts from (``pose_world``, (3,)). Non-finite commands are the caller's to reject."""
        if self._pose is None:
            if pose_world is None:
                return
            self._pose = tuple(np.asarray(pose_world, dtype=float).reshape(3).tolist())
            self._append(self._pose[0], self._pose[1])
        v = np.asarray(twist_body, dtype=float).reshape(3)
        self._queue.append((float(t_s), float(v[0]), float(v[1]), float(v[2])))
        if len(self._queue) >= 4096:
            self._integrate()

    def reset(self) -> None:
        """Forget the path (a new run, a reset vehicle)."""
        self._queue.clear()
        self._last = None
        self._pose = None
        self._n = 0

    def _append(self, x: float, y: float) -> None:
        if self._n == self._xy.shape[0]:
            keep = self._max_points - 1
            self._xy[:keep] = self._xy[self._n - keep:self._n]
            self._n = keep
        self._xy[self._n, 0] = x
        self._xy[self._n, 1] = y
        self._n += 1

    def _integrate(self) -> None:
        """Advance the path through the queued commands (points() adds the held tail)."""
        from omni_vehicle.report.trajectory import advance_pose

        rows = self._queue
        if not rows:  # nothing new: integrating the last command alone adds no point
            return
        pose = self._pose
        px, py = self._xy[self._n - 1].tolist()
        if self._last is None:  # the first command starts at the pose given with it
            t0, tw = rows[0][0], rows[0][1:]
            rows = rows[1:]
            candidates = [(pose[0], pose[1])]
        else:
            t0, tw = self._last
            candidates = []
        for t, *twist in rows:  # each command held until the next, at most cmd_timeout_s
            pose = advance_pose(pose, tw, min(t - t0, self._timeout))
            candidates.append((pose[0], pose[1]))
            t0, tw = t, twist
        for x, y in candidates:
            if math.hypot(x - px, y - py) >= self._spacing:
                self._append(x, y)
                px, py = x, y
        # Restart the next batch from the last command, at its own time and pose.
        self._pose = pose
        self._last = (t0, tuple(tw))
        self._queue = []

    def points(self, t_now_s: float | None = None) -> np.ndarray:
        """The path up to ``t_now_s`` (the last command held until then), shape (K, 2), m."""
        if self._pose is None:
            return np.zeros((0, 2))
        self._integrate()
        kept = self._xy[max(0, self._n - self._max_points):self._n]
        if t_now_s is None or self._last is None:
            return kept.copy()
        from omni_vehicle.report.trajectory import advance_pose

        t0, tw = self._last
        out = np.empty((kept.shape[0] + 1, 2))
        out[:-1] = kept
        out[-1] = advance_pose(self._pose, tw, min(max(t_now_s - t0, 0.0), self._timeout))[:2]
        return out
