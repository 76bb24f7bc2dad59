"""Foxglove messages of the live view: ``foxglove.FrameTransforms`` and ``foxglove.SceneUpdate``.

The frame tree (:mod:`omni_vehicle.viz.frames`) and the marker scene
(:mod:`omni_vehicle.viz.scene`) are the one owner of the geometry; this module only turns their
plain numbers into the Foxglove SDK's message objects. The fixed transforms (base_link ->
chassis) are built once: the bridge sends them in every ``/tf`` message (a client that joins
late gets them too), but the objects are reused.
"""

from __future__ import annotations

import math

import numpy as np

from omni_vehicle.viz.frames import FrameTree, Transform


def frame_transform(t: Transform):
    """A ``foxglove.FrameTransform`` of one :class:`~omni_vehicle.viz.frames.Transform`."""
    from foxglove.messages import FrameTransform, Quaternion, Vector3

    (tx, ty, tz), (qx, qy, qz, qw) = t.translation, t.rotation
    return FrameTransform(parent_frame_id=t.parent, child_frame_id=t.child,
                          translation=Vector3(x=tx, y=ty, z=tz),
                          rotation=Quaternion(x=qx, y=qy, z=qz, w=qw))


class FrameTransformsBuilder:
    """``foxglove.FrameTransforms`` of the vehicle at one instant: the fixed transforms, then
    odom -> base_link -> pod<i> -> wheel<i> (:class:`~omni_vehicle.viz.frames.FrameTree`).

    Parameters
    ----------
    vehicle : omni_vehicle.model.Vehicle
    static : list of Transform
        The fixed transforms (:func:`omni_vehicle.viz.frames.static_transforms`).
    odom_frame, base_frame : str
        Names of the world and body frames.
    """

    def __init__(self, vehicle, static: list[Transform], *, odom_frame: str = "odom",
                 base_frame: str = "base_link"):
        self._tree = FrameTree(vehicle, odom_frame=odom_frame, base_frame=base_frame)
        self._static = [frame_transform(t) for t in static]

    def build(self, pose_world, beta, phi):
        """The ``FrameTransforms`` for pose (X, Y, theta) and joint angles beta, phi (N,)."""
        from foxglove.messages import FrameTransforms

        moving = [frame_transform(t) for t in self._tree.transforms(pose_world, beta, phi)]
        return FrameTransforms(transforms=self._static + moving)


#: Line strips longer than this keep their ``Point3`` objects between updates.
_CACHED_STRIP_POINTS = 32


class SceneUpdateBuilder:
    """``foxglove.SceneUpdate`` s of :class:`omni_vehicle.viz.scene.Marker` s, one after another.

    One entity per marker, id ``<ns>/<id>`` (stable, so the app replaces them). The commanded
    path grows to thousands of points, and building a ``Point3`` costs about a microsecond
    where handing a ready one to the line costs a few percent of that: a long line strip keeps
    the objects of the points it had last time (the path only appends and drops its oldest
    points), reused only where the coordinates are exactly equal. The message is the same as
    :func:`scene_update`'s, byte for byte.
    """

    def __init__(self):
        self._strips: dict[tuple[str, int], tuple[np.ndarray, list]] = {}
        #: ``Point3`` objects reused from the previous update by the last :meth:`build`.
        self.reused_points = 0

    def _points(self, key: tuple[str, int], pts: np.ndarray) -> list:
        from foxglove.messages import Point3

        pts = np.asarray(pts, dtype=float).reshape(-1, 3)
        if len(pts) <= _CACHED_STRIP_POINTS:
            return [Point3(x=x, y=y, z=z) for x, y, z in pts.tolist()]
        prev, objs = self._strips.get(key, (np.zeros((0, 3)), []))
        reused: list = []
        if len(prev) and len(pts):
            starts = np.flatnonzero(np.all(prev == pts[0], axis=1))  # the oldest points dropped
            if starts.size:
                s0 = int(starts[0])
                k = min(len(prev) - s0, len(pts))
                same = np.all(prev[s0:s0 + k] == pts[:k], axis=1)
                k = k if same.all() else int(np.argmin(same))
                reused = objs[s0:s0 + k]
        self.reused_points += len(reused)
        out = reused + [Point3(x=x, y=y, z=z) for x, y, z in pts[len(reused):].tolist()]
        self._strips[key] = (pts.copy(), out)
        return out

    def build(self, markers, frame_id: str):
        """The ``SceneUpdate`` of ``markers`` (all in ``frame_id``)."""
        from foxglove.messages import (
            ArrowPrimitive,
            Color,
            CylinderPrimitive,
            LinePrimitive,
            LinePrimitiveLineType,
            Pose,
            Quaternion,
            SceneEntity,
            SceneUpdate,
            Vector3,
        )

        entities = []
        self.reused_points = 0
        for m in markers:
            color = Color(r=m.color[0], g=m.color[1], b=m.color[2], a=m.color[3])
            kw = {}
            if m.kind == "line_strip":
                kw["lines"] = [LinePrimitive(
                    type=LinePrimitiveLineType.LineStrip, thickness=m.scale[0], color=color,
                    points=self._points((m.ns, m.id), m.points))]
            elif m.kind == "arrow":
                (x0, y0, z0), (x1, y1, z1) = m.points
                length = math.hypot(x1 - x0, y1 - y0)
                yaw = math.atan2(y1 - y0, x1 - x0)
                head = min(m.scale[2], 0.5 * length)
                kw["arrows"] = [ArrowPrimitive(
                    pose=Pose(position=Vector3(x=x0, y=y0, z=z0),
                              orientation=Quaternion(x=0.0, y=0.0, z=math.sin(0.5 * yaw),
                                                     w=math.cos(0.5 * yaw))),
                    shaft_length=max(length - head, 0.0), shaft_diameter=m.scale[0],
                    head_length=head, head_diameter=m.scale[1], color=color)]
            else:  # cylinder
                q = m.orientation
                kw["cylinders"] = [CylinderPrimitive(
                    pose=Pose(position=Vector3(x=m.position[0], y=m.position[1],
                                               z=m.position[2]),
                              orientation=Quaternion(x=q[0], y=q[1], z=q[2], w=q[3])),
                    size=Vector3(x=m.scale[0], y=m.scale[1], z=m.scale[2]), bottom_scale=1.0,
                    top_scale=1.0, color=color)]
            entities.append(SceneEntity(frame_id=frame_id, id=f"{m.ns}/{m.id}", **kw))
        return SceneUpdate(entities=entities)


def scene_update(markers, frame_id: str):
    """A ``foxglove.SceneUpdate`` of :class:`omni_vehicle.viz.scene.Marker` s: one entity per
    marker, id ``<ns>/<id>`` (stable, so the app replaces them)."""
    return SceneUpdateBuilder().build(markers, frame_id)
