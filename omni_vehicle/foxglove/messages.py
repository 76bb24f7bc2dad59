"""Foxglove messages of the live view: ``foxglove.FrameTransforms`` and ``foxglove.SceneUpdate``.

The frame tree (:mod:`omni_vehicle.viz.frames`) and the marker scene
(:mod:`omni_vehicle.viz.scene`) are the one owner of the geometry; this module only turns their
plain numbers into Foxglove messages, two ways: the SDK's message objects
(:meth:`FrameTransformsBuilder.build`, :class:`SceneUpdateBuilder`, :func:`scene_update`), and
their protobuf bytes written directly (:meth:`FrameTransformsBuilder.encode`,
:class:`SceneUpdateEncoder`, through :mod:`._protobuf`), which is what the bridge sends: the
same bytes (the tests compare them with the SDK's ``encode()``) for a fraction of the cost. The
fixed transforms (base_link -> chassis) are built once: the bridge sends them in every ``/tf``
message (a client that joins late gets them too), but the objects and bytes are reused.
"""

from __future__ import annotations

import math

import numpy as np

from omni_vehicle.foxglove import _protobuf as pb
from omni_vehicle.viz.frames import FrameTree, Transform


def _transform_bytes(t: Transform) -> bytes:
    """The protobuf bytes of :func:`frame_transform` (t)."""
    return (pb.string(2, t.parent) + pb.string(3, t.child) + pb.sub(4, pb.doubles(t.translation))
            + pb.sub(5, pb.doubles(t.rotation)))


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
        self._static_bytes = b"".join(pb.sub(1, _transform_bytes(t)) for t in static)

    def build(self, pose_world, beta, phi):
        """The ``FrameTransforms`` for pose (X, Y, theta) and joint angles beta, phi (N,)."""
        from foxglove.messages import FrameTransforms

        moving = [frame_transform(t) for t in self._tree.transforms(pose_world, beta, phi)]
        return FrameTransforms(transforms=self._static + moving)

    def encode(self, pose_world, beta, phi) -> bytes:
        """The protobuf bytes of :meth:`build` (pose_world, beta, phi), written directly."""
        moving = self._tree.transforms(pose_world, beta, phi)
        return self._static_bytes + b"".join([pb.sub(1, _transform_bytes(t)) for t in moving])


def _arrow(m):
    """Start, orientation, shaft and head length of an arrow marker (the SDK's ArrowPrimitive
    points along its pose's x axis)."""
    (x0, y0, z0), (x1, y1, z1) = np.asarray(m.points, dtype=float).tolist()
    length = math.hypot(x1 - x0, y1 - y0)
    yaw = math.atan2(y1 - y0, x1 - x0)
    head = min(m.scale[2], 0.5 * length)
    return ((x0, y0, z0), (0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw)),
            max(length - head, 0.0), head)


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
                (x0, y0, z0), (qx, qy, qz, qw), shaft, head = _arrow(m)
                kw["arrows"] = [ArrowPrimitive(
                    pose=Pose(position=Vector3(x=x0, y=y0, z=z0),
                              orientation=Quaternion(x=qx, y=qy, z=qz, w=qw)),
                    shaft_length=shaft, shaft_diameter=m.scale[0],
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


class SceneUpdateEncoder:
    """The protobuf bytes of :func:`scene_update` (markers, frame_id), written directly.

    What :class:`SceneUpdateBuilder` makes as SDK objects, byte for byte, without them: the
    entity ids and frame are encoded once, a line strip's points by numpy in one go
    (:func:`._protobuf.points`), so a path of thousands of points costs about as much as a copy.
    """

    def __init__(self):
        self._heads: dict[tuple[str, str, int], bytes] = {}

    def _head(self, frame_id: str, ns: str, marker_id: int) -> bytes:
        head = self._heads.get((frame_id, ns, marker_id))
        if head is None:
            head = pb.string(2, frame_id) + pb.string(3, f"{ns}/{marker_id}")
            self._heads[(frame_id, ns, marker_id)] = head
        return head

    def encode(self, markers, frame_id: str) -> bytes:
        """The ``SceneUpdate`` of ``markers`` (all in ``frame_id``) as protobuf bytes."""
        sub, doubles, constant = pb.sub, pb.doubles, pb.constant_doubles
        out = []
        for m in markers:
            if m.kind == "line_strip":  # type LineStrip is 0, the default: left out
                body = sub(11, pb.double(3, m.scale[0]) + pb.points(5, m.points)
                           + sub(6, constant(tuple(m.color))))
            elif m.kind == "arrow":
                start, q, shaft, head = _arrow(m)
                body = sub(7, sub(1, sub(1, doubles(start)) + sub(2, doubles(q)))
                           + doubles((shaft, m.scale[0], head, m.scale[1]), 2)
                           + sub(6, constant(tuple(m.color))))
            else:  # cylinder: bottom and top scale 1
                body = sub(10, sub(1, sub(1, doubles(m.position)) + sub(2, doubles(m.orientation)))
                           + sub(2, constant(tuple(m.scale))) + constant((1.0, 1.0), 3)
                           + sub(5, constant(tuple(m.color))))
            out.append(sub(2, self._head(frame_id, m.ns, m.id) + body))
        return b"".join(out)
