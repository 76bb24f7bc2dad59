"""URDF of a :class:`~omni_vehicle.model.Vehicle`: what ``robot_description`` carries.

Links ``base_link`` (the body origin on the ground), ``chassis`` (fixed; a box of
:func:`~omni_vehicle.viz.frames.chassis_box`), and per pod ``pod<i>`` (the caster housing) and
``wheel<i>`` (a cylinder of the tire's outer radius and width). Joints, named as in
``joint_states``: ``pod<i>_steer`` (``continuous`` about z: beta has no end stops) and
``pod<i>_wheel`` (``continuous`` about y), each with ``<limit effort velocity>`` from the pod's
motor data (``torque_Nm``, ``speed_radps``). Joint origins and axes are those of
:mod:`omni_vehicle.viz.frames`, so ``robot_state_publisher`` fed with ``joint_states`` gives the
same transforms as the plant's ``/tf``. Masses and inertias come from the vehicle file: the
chassis carries the chassis and the payload (yaw inertia about O), each pod its mass with the
wheel's spin inertia.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

from omni_vehicle.interfaces import steer_joint, wheel_joint
from omni_vehicle.viz.frames import (
    CHASSIS_THICKNESS_M,
    CHASSIS_Z_M,
    chassis_box,
    joint_origins,
    pod_link,
    wheel_link,
)

#: Pod housing drawn as a box (length along h, width, height), m.
POD_BOX_M = (0.12, 0.12, 0.2)


def _fmt(*values: float) -> str:
    return " ".join(f"{v:.9g}" for v in values)


def _origin(parent: ET.Element, xyz=(0.0, 0.0, 0.0), rpy=(0.0, 0.0, 0.0)) -> None:
    ET.SubElement(parent, "origin", xyz=_fmt(*xyz), rpy=_fmt(*rpy))


def _inertial(link: ET.Element, mass: float, ixx: float, iyy: float, izz: float, xyz=(0, 0, 0)):
    inertial = ET.SubElement(link, "inertial")
    _origin(inertial, xyz)
    ET.SubElement(inertial, "mass", value=_fmt(mass))
    ET.SubElement(inertial, "inertia", ixx=_fmt(ixx), ixy="0", ixz="0", iyy=_fmt(iyy), iyz="0",
                  izz=_fmt(izz))


def _visual(link: ET.Element, geometry: tuple[str, dict], xyz=(0, 0, 0), rpy=(0, 0, 0),
            material: str = "grey", collision: bool = True) -> None:
    for tag in ("visual", "collision") if collision else ("visual",):
        el = ET.SubElement(link, tag)
        _origin(el, xyz, rpy)
        geom = ET.SubElement(el, "geometry")
        ET.SubElement(geom, geometry[0], **geometry[1])
        if tag == "visual":
            ET.SubElement(el, "material", name=material)


def urdf_xml(vehicle, *, name: str = "omni_vehicle", base_frame: str = "base_link") -> str:
    """The URDF text of ``vehicle`` (see the module docstring).

    Parameters
    ----------
    vehicle : omni_vehicle.model.Vehicle
    name : str
        ``<robot name>``.
    base_frame : str
        Name of the root link (the plant's ``base_frame_id``).

    Returns
    -------
    str
        An XML document, UTF-8 declared.
    """
    robot = ET.Element("robot", name=name)
    for mat, rgba in (("grey", (0.6, 0.6, 0.65, 1.0)), ("black", (0.1, 0.1, 0.1, 1.0)),
                      ("orange", (0.95, 0.55, 0.1, 1.0))):
        ET.SubElement(ET.SubElement(robot, "material", name=mat), "color", rgba=_fmt(*rgba))
    ET.SubElement(robot, "link", name=base_frame)

    (x0, x1), (y0, y1) = chassis_box(vehicle)
    lx, ly = x1 - x0, y1 - y0
    chassis = ET.SubElement(robot, "link", name="chassis")
    _visual(chassis, ("box", {"size": _fmt(lx, ly, CHASSIS_THICKNESS_M)}))
    m_body = vehicle.chassis_mass_kg + vehicle.payload_mass_kg
    izz = vehicle.chassis_yaw_inertia_kgm2 + vehicle.payload_yaw_inertia_kgm2 + (
        vehicle.payload_mass_kg * (vehicle.payload_com_m[0] ** 2 + vehicle.payload_com_m[1] ** 2)
    )
    # Roll/pitch inertias of the slab (not used by the planar model; a positive-definite tensor).
    t2 = CHASSIS_THICKNESS_M**2
    _inertial(chassis, m_body, m_body * (ly**2 + t2) / 12.0, m_body * (lx**2 + t2) / 12.0, izz)
    fixed = ET.SubElement(robot, "joint", name="chassis_joint", type="fixed")
    _origin(fixed, (0.5 * (x0 + x1), 0.5 * (y0 + y1), CHASSIS_Z_M))
    ET.SubElement(fixed, "parent", link=base_frame)
    ET.SubElement(fixed, "child", link="chassis")

    for i, (pod, (steer_xyz, alpha, wheel_xyz)) in enumerate(
        zip(vehicle.pods, joint_origins(vehicle), strict=True)
    ):
        r = pod.tire.outer_radius_m
        w = pod.tire.width_m
        housing = ET.SubElement(robot, "link", name=pod_link(i))
        bx, by, bz = POD_BOX_M
        _visual(housing, ("box", {"size": _fmt(bx, by, bz)}),
                xyz=(0.0, 0.0, CHASSIS_Z_M - 0.5 * CHASSIS_THICKNESS_M - 0.5 * bz),
                material="orange")
        # A light arm from the steering axis to the wheel centre shows the caster offset d.
        _visual(housing, ("box", {"size": _fmt(pod.offset_m, 0.04, 0.04)}),
                xyz=(0.5 * pod.offset_m, 0.0, wheel_xyz[2]), material="orange", collision=False)
        m_housing = max(pod.mass_kg * 0.5, 1e-3)
        i_housing = max(pod.yaw_inertia_kgm2 * 0.5, 1e-6)
        _inertial(housing, m_housing, i_housing, i_housing, i_housing)

        steer = ET.SubElement(robot, "joint", name=steer_joint(i), type="continuous")
        _origin(steer, steer_xyz, (0.0, 0.0, alpha))
        ET.SubElement(steer, "parent", link=base_frame)
        ET.SubElement(steer, "child", link=pod_link(i))
        ET.SubElement(steer, "axis", xyz="0 0 1")
        ET.SubElement(steer, "limit", effort=_fmt(pod.steer_motor.torque_Nm),
                      velocity=_fmt(pod.steer_motor.speed_radps))

        wheel = ET.SubElement(robot, "link", name=wheel_link(i))
        # URDF cylinders lie along their z axis: roll by pi/2 puts it along the axle (y).
        _visual(wheel, ("cylinder", {"radius": _fmt(r), "length": _fmt(w)}),
                rpy=(math.pi / 2, 0.0, 0.0), material="black")
        m_wheel = max(pod.mass_kg * 0.5, 1e-3)
        i_side = m_wheel * (3 * r**2 + w**2) / 12.0
        _inertial(wheel, m_wheel, i_side, pod.spin_inertia_kgm2, i_side)

        joint = ET.SubElement(robot, "joint", name=wheel_joint(i), type="continuous")
        _origin(joint, wheel_xyz)
        ET.SubElement(joint, "parent", link=pod_link(i))
        ET.SubElement(joint, "child", link=wheel_link(i))
        ET.SubElement(joint, "axis", xyz="0 1 0")
        ET.SubElement(joint, "limit", effort=_fmt(pod.wheel_motor.torque_Nm),
                      velocity=_fmt(pod.wheel_motor.speed_radps))

    ET.indent(robot)
    body = ET.tostring(robot, encoding="unicode")
    return '<?xml version="1.0" encoding="utf-8"?>\n' + body + "\n"
