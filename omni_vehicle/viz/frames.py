"""The vehicle's frame tree as plain numbers: odom -> base_link -> pod<i> -> wheel<i>.

One owner for the kinematic tree that the URDF (:mod:`.urdf`), the ``/tf`` transforms, the
Foxglove ``FrameTransforms`` and the marker scene all use, so a wheel drawn by the scene sits
exactly where the URDF model, moved by ``joint_states``, puts it.

Frames (REP 103 axes, REP 105 names; ``base_link`` is the body origin O on the ground plane):

- ``odom`` -> ``base_link``: the world pose (X, Y, theta);
- ``base_link`` -> ``chassis`` (fixed, ``/tf_static``): the chassis slab, ``CHASSIS_Z_M`` above
  the ground (:func:`chassis_box`);
- ``base_link`` -> ``pod<i>``: joint ``pod<i>_steer`` (revolute about z). The joint origin sits on
  the steering axis s_i with yaw a_i (the radial direction), so the joint angle is beta_i and the
  pod frame's x axis is the heading h_i;
- ``pod<i>`` -> ``wheel<i>``: joint ``pod<i>_wheel`` (revolute about the pod's y axis) at
  (d_i, 0, r_i), the wheel centre above the contact point p_i = s_i + d_i h_i. A positive wheel
  angle turns about +y, which rolls the wheel along +x = +h_i (the model's sign of phi_dot).

Quaternions are (x, y, z, w). Numpy only: no ROS here.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from omni_vehicle.interfaces import steer_joint, wheel_joint

#: Height of the chassis frame (the slab's centre) above the ground, m.
CHASSIS_Z_M = 0.55
#: Thickness of the chassis slab drawn, m.
CHASSIS_THICKNESS_M = 0.1


def pod_link(i: int) -> str:
    """Name of pod ``i``'s link / frame (0-based index; names are 1-based)."""
    return f"pod{i + 1}"


def wheel_link(i: int) -> str:
    """Name of pod ``i``'s wheel link / frame (0-based index)."""
    return f"wheel{i + 1}"


class Transform(NamedTuple):
    """One parent -> child transform: the child's origin and orientation in the parent."""

    parent: str
    child: str
    translation: tuple[float, float, float]
    rotation: tuple[float, float, float, float]  # quaternion (x, y, z, w)


def yaw_quaternion(yaw: float) -> tuple[float, float, float, float]:
    """Rotation by ``yaw`` about z as (x, y, z, w)."""
    return (0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw))


def pitch_quaternion(angle: float) -> tuple[float, float, float, float]:
    """Rotation by ``angle`` about y as (x, y, z, w)."""
    return (0.0, math.sin(0.5 * angle), 0.0, math.cos(0.5 * angle))


def chassis_box(vehicle) -> tuple[tuple[float, float], tuple[float, float]]:
    """The chassis outline in ``base_link``: ``((x_min, x_max), (y_min, y_max))``, m.

    The bounding rectangle of the steering axes grown by the largest caster offset (a pod swings
    within d_i of its axis): 2.3 m x 1.5 m for the default vehicle.
    """
    xy = np.array([p.position_m for p in vehicle.pods])
    grow = max(p.offset_m for p in vehicle.pods)
    return (
        (float(xy[:, 0].min() - grow), float(xy[:, 0].max() + grow)),
        (float(xy[:, 1].min() - grow), float(xy[:, 1].max() + grow)),
    )


def static_transforms(vehicle, base_frame: str = "base_link") -> list[Transform]:
    """The fixed frames (``/tf_static``): ``base_frame`` -> ``chassis``."""
    (x0, x1), (y0, y1) = chassis_box(vehicle)
    return [
        Transform(
            base_frame,
            "chassis",
            (0.5 * (x0 + x1), 0.5 * (y0 + y1), CHASSIS_Z_M),
            (0.0, 0.0, 0.0, 1.0),
        )
    ]


def joint_origins(vehicle) -> list[tuple[tuple[float, float, float], float, tuple[float, float,
                                                                                 float]]]:
    """Per pod: (steer joint xyz in base_link, steer joint yaw a_i, wheel joint xyz in pod<i>)."""
    return [
        (
            (pod.position_m[0], pod.position_m[1], 0.0),
            pod.angle_rad,
            (pod.offset_m, 0.0, pod.wheel_radius_m),
        )
        for pod in vehicle.pods
    ]


class FrameTree:
    """The frame tree of one vehicle, its fixed parts computed once.

    :func:`vehicle_transforms` builds one of these per call; a caller drawing the frames at a
    steady rate (the Foxglove bridge's ``/tf``) keeps one and calls :meth:`transforms`.

    Parameters
    ----------
    vehicle : omni_vehicle.model.Vehicle
    odom_frame, base_frame : str
        Names of the world and body frames.
    """

    def __init__(self, vehicle, *, odom_frame: str = "odom", base_frame: str = "base_link"):
        self.n_pods = vehicle.n_pods
        self.odom_frame = odom_frame
        self.base_frame = base_frame
        self._pods = [
            (pod_link(i), wheel_link(i), steer_xyz, alpha, wheel_xyz)
            for i, (steer_xyz, alpha, wheel_xyz) in enumerate(joint_origins(vehicle))
        ]

    def transforms(self, pose_world, beta, phi) -> list[Transform]:
        """The moving frames at one instant (see :func:`vehicle_transforms`)."""
        pose = np.asarray(pose_world, dtype=float).reshape(3)
        beta = np.asarray(beta, dtype=float).reshape(self.n_pods).tolist()
        phi = np.asarray(phi, dtype=float).reshape(self.n_pods).tolist()
        base = self.base_frame
        out = [
            Transform(self.odom_frame, base, (float(pose[0]), float(pose[1]), 0.0),
                      yaw_quaternion(float(pose[2])))
        ]
        for (pod, wheel, steer_xyz, alpha, wheel_xyz), b, p in zip(
            self._pods, beta, phi, strict=True
        ):
            out.append(Transform(base, pod, steer_xyz, yaw_quaternion(alpha + b)))
            out.append(Transform(pod, wheel, wheel_xyz, pitch_quaternion(p)))
        return out


def vehicle_transforms(
    vehicle,
    pose_world,
    beta,
    phi,
    *,
    odom_frame: str = "odom",
    base_frame: str = "base_link",
) -> list[Transform]:
    """The moving frames at one instant: odom -> base_link, then per pod base_link -> pod<i>
    and pod<i> -> wheel<i>.

    Parameters
    ----------
    vehicle : omni_vehicle.model.Vehicle
    pose_world : array_like, shape (3,)
        (X, Y, theta) of base_link in odom, m, m, rad.
    beta, phi : array_like, shape (N,)
        Steering angles (from the radial direction) and wheel angles, rad.

    Returns
    -------
    list of Transform
        1 + 2N transforms, parents before children.
    """
    tree = FrameTree(vehicle, odom_frame=odom_frame, base_frame=base_frame)
    return tree.transforms(pose_world, beta, phi)


def joint_of_child(child: str, n_pods: int) -> str | None:
    """The joint (``joint_states`` name) whose angle moves frame ``child``; None if fixed."""
    for i in range(n_pods):
        if child == pod_link(i):
            return steer_joint(i)
        if child == wheel_link(i):
            return wheel_joint(i)
    return None
