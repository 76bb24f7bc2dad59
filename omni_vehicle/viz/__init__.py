"""ROS-free builders of the live view: URDF, frame transforms and the marker scene.

Plain data and numpy only (no rclpy): :mod:`.frames` owns the frame tree odom -> base_link ->
pod<i> -> wheel<i>, :mod:`.urdf` writes it as a URDF, :mod:`.scene` builds the markers.
:mod:`omni_vehicle.ros.viz` turns them into ROS messages, :mod:`omni_vehicle.foxglove.messages`
into Foxglove messages (for the bridge, :mod:`omni_vehicle.nodes.foxglove`).
"""

from omni_vehicle.viz.frames import (
    FrameTree,
    Transform,
    chassis_box,
    static_transforms,
    vehicle_transforms,
)
from omni_vehicle.viz.scene import CommandedPath, Marker, scene_markers, traction_color
from omni_vehicle.viz.urdf import urdf_xml

__all__ = [
    "CommandedPath",
    "FrameTree",
    "Marker",
    "Transform",
    "chassis_box",
    "scene_markers",
    "static_transforms",
    "traction_color",
    "urdf_xml",
    "vehicle_transforms",
]
