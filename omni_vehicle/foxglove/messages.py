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


def scene_update(markers, frame_id: str):
    """A ``foxglove.SceneUpdate`` of :class:`omni_vehicle.viz.scene.Marker` s: one entity per
    marker, id ``<ns>/<id>`` (stable, so the app replaces them)."""
    from foxglove.messages import (
        ArrowPrimitive,
        Color,
        CylinderPrimitive,
        LinePrimitive,
        LinePrimitiveLineType,
        Point3,
        Pose,
        Quaternion,
        SceneEntity,
        SceneUpdate,
        Vector3,
    )

    entities = []
    for m in markers:
        color = Color(r=m.color[0], g=m.color[1], b=m.color[2], a=m.color[3])
        kw = {}
        if m.kind == "line_strip":
            kw["lines"] = [LinePrimitive(
                type=LinePrimitiveLineType.LineStrip, thickness=m.scale[0], color=color,
                points=[Point3(x=x, y=y, z=z) for x, y, z in np.asarray(m.points).tolist()])]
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
                pose=Pose(position=Vector3(x=m.position[0], y=m.position[1], z=m.position[2]),
                          orientation=Quaternion(x=q[0], y=q[1], z=q[2], w=q[3])),
                size=Vector3(x=m.scale[0], y=m.scale[1], z=m.scale[2]), bottom_scale=1.0,
                top_scale=1.0, color=color)]
        entities.append(SceneEntity(frame_id=frame_id, id=f"{m.ns}/{m.id}", **kw))
    return SceneUpdate(entities=entities)
