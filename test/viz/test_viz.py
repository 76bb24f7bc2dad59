"""The ROS-free live-view builders: URDF, frame transforms, marker scene, commanded path."""

import math
import subprocess
import sys

import numpy as np
import pytest
import yourdfpy

from omni_vehicle.interfaces import joint_names
from omni_vehicle.model import Pod, Vehicle, pod_frames
from omni_vehicle.viz import (
    CommandedPath,
    chassis_box,
    scene_markers,
    static_transforms,
    traction_color,
    urdf_xml,
    vehicle_transforms,
)
from omni_vehicle.viz.scene import AMBER, GREEN, NAMESPACES, RED

THREE_POD = Vehicle(pods=tuple(
    Pod(position_m=p, offset_m=0.1 + 0.02 * k) for k, p in enumerate(((1.0, 0.0), (-0.5, 0.8),
                                                                       (-0.5, -0.8)))
))


def _quat_matrix(q):
    x, y, z, w = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def _homogeneous(t):
    m = np.eye(4)
    m[:3, :3] = _quat_matrix(t.rotation)
    m[:3, 3] = t.translation
    return m


def test_viz_imports_no_rclpy():
    code = "import sys, omni_vehicle.viz; assert 'rclpy' not in sys.modules, 'rclpy imported'"
    subprocess.run([sys.executable, "-c", code], check=True, timeout=60)


@pytest.mark.parametrize("vehicle", [Vehicle.default(), THREE_POD], ids=["4pods", "3pods"])
def test_urdf_names_axes_limits_geometry_match_vehicle(tmp_path, vehicle):
    path = tmp_path / "v.urdf"
    path.write_text(urdf_xml(vehicle))
    robot = yourdfpy.URDF.load(str(path), load_meshes=False)
    assert robot.actuated_joint_names == joint_names(vehicle.n_pods)
    joints = {j.name: j for j in robot.robot.joints}
    links = {lk.name: lk for lk in robot.robot.links}
    assert {"base_link", "chassis"} <= set(links)
    for i, pod in enumerate(vehicle.pods):
        steer, wheel = joints[f"pod{i + 1}_steer"], joints[f"pod{i + 1}_wheel"]
        assert (steer.parent, steer.child) == ("base_link", f"pod{i + 1}")
        assert (wheel.parent, wheel.child) == (f"pod{i + 1}", f"wheel{i + 1}")
        np.testing.assert_allclose(steer.axis, [0, 0, 1])
        np.testing.assert_allclose(wheel.axis, [0, 1, 0])
        np.testing.assert_allclose(steer.origin[:2, 3], pod.position_m, atol=1e-9)
        np.testing.assert_allclose(wheel.origin[:3, 3], [pod.offset_m, 0, pod.wheel_radius_m],
                                   atol=1e-9)
        assert steer.limit.effort == pytest.approx(pod.steer_motor.torque_Nm)
        assert steer.limit.velocity == pytest.approx(pod.steer_motor.speed_radps)
        assert wheel.limit.effort == pytest.approx(pod.wheel_motor.torque_Nm)
        assert wheel.limit.velocity == pytest.approx(pod.wheel_motor.speed_radps)
        cyl = links[f"wheel{i + 1}"].visuals[0].geometry.cylinder
        assert cyl.radius == pytest.approx(pod.tire.outer_radius_m)
        assert cyl.length == pytest.approx(pod.tire.width_m)
    box = links["chassis"].visuals[0].geometry.box.size
    (x0, x1), (y0, y1) = chassis_box(vehicle)
    np.testing.assert_allclose(box[:2], [x1 - x0, y1 - y0])


def test_urdf_forward_kinematics_equals_transforms(tmp_path):
    """The URDF moved by joint angles puts every frame where vehicle_transforms does."""
    vehicle = Vehicle.default()
    path = tmp_path / "v.urdf"
    path.write_text(urdf_xml(vehicle))
    robot = yourdfpy.URDF.load(str(path), load_meshes=False)
    rng = np.random.default_rng(3)
    beta, phi = rng.uniform(-3, 3, 4), rng.uniform(-20, 20, 4)
    robot.update_cfg({n: v for n, v in zip(joint_names(4), np.column_stack((beta, phi)).ravel(),
                                            strict=True)})
    tfs = vehicle_transforms(vehicle, (0, 0, 0), beta, phi)
    frames = {"base_link": np.eye(4)}
    for t in tfs[1:]:
        frames[t.child] = frames[t.parent] @ _homogeneous(t)
    for name, m in frames.items():
        np.testing.assert_allclose(robot.get_transform(name, "base_link"), m, atol=1e-9)


@pytest.mark.parametrize("vehicle", [Vehicle.default(), THREE_POD], ids=["4pods", "3pods"])
def test_wheel_frame_sits_above_the_model_contact_point(vehicle):
    rng = np.random.default_rng(1)
    pose = (2.0, -1.0, 0.7)
    beta = rng.uniform(-np.pi, np.pi, vehicle.n_pods)
    tfs = vehicle_transforms(vehicle, pose, beta, np.zeros(vehicle.n_pods))
    assert [t.child for t in tfs] == ["base_link"] + [
        f for i in range(vehicle.n_pods) for f in (f"pod{i + 1}", f"wheel{i + 1}")]
    world = {"odom": np.eye(4)}
    for t in tfs:
        world[t.child] = world[t.parent] @ _homogeneous(t)
    contact = pod_frames(vehicle, beta).contact_m  # the geometry's one owner
    c, s = math.cos(pose[2]), math.sin(pose[2])
    for i, pod in enumerate(vehicle.pods):
        expect = np.array([pose[0] + c * contact[i, 0] - s * contact[i, 1],
                           pose[1] + s * contact[i, 0] + c * contact[i, 1], pod.wheel_radius_m])
        np.testing.assert_allclose(world[f"wheel{i + 1}"][:3, 3], expect, atol=1e-12)
        # the pod frame's x axis is the heading h_i (rolling direction)
        h = pod_frames(vehicle, beta).heading[i]
        np.testing.assert_allclose(world[f"pod{i + 1}"][:2, 0],
                                   [c * h[0] - s * h[1], s * h[0] + c * h[1]], atol=1e-12)
    (static,) = static_transforms(vehicle)
    assert (static.parent, static.child) == ("base_link", "chassis")


def test_traction_colour_thresholds_and_sliding():
    u = np.array([0.0, 0.79, 0.8, 0.99, 1.0, np.inf, np.nan])
    colors = traction_color(u)
    expect = [GREEN, GREEN, AMBER, AMBER, RED, RED, RED]
    np.testing.assert_array_equal(colors, np.array(expect))
    # the model's sliding flag makes a wheel red whatever its utilisation
    sliding = np.array([True, False, False, True, False, False, False])
    colors = traction_color(u, sliding)
    np.testing.assert_array_equal(colors, np.array([RED, GREEN, AMBER, RED, RED, RED, RED]))


def _scene(vehicle, pose, beta, lr, ll, util, **kw):
    return {(m.ns, m.id): m for m in scene_markers(vehicle, pose, beta, lr, ll, util, **kw)}


def test_scene_ids_stable_and_colours_follow_utilisation():
    vehicle = Vehicle.default()
    a = _scene(vehicle, (0, 0, 0), np.zeros(4), np.full(4, 100.0), np.zeros(4),
               [0.1, 0.5, 0.85, 1.1])
    b = _scene(vehicle, (3, 1, 1.2), np.full(4, 0.4), np.full(4, -50.0), np.full(4, 20.0),
               [0.9, 0.1, 0.1, 0.1], path_xy=np.zeros((7, 2)))
    assert list(a) == list(b)  # same keys in the same order: a viewer replaces, never adds
    assert len(a) == 2 + 3 * 4
    assert {ns for ns, _ in a} == set(NAMESPACES)
    assert [a[("ground_force", i)].color for i in range(4)] == [GREEN, GREEN, AMBER, RED]
    assert [b[("ground_force", i)].color for i in range(4)] == [AMBER, GREEN, GREEN, GREEN]
    assert b[("commanded_path", 0)].points.shape == (7, 3)


def test_scene_sliding_field_decides_when_present():
    vehicle = Vehicle.default()
    args = (vehicle, (0, 0, 0), np.zeros(4), np.zeros(4), np.zeros(4), [0.1, 0.1, 0.9, 1.2])
    without = _scene(*args)
    with_flags = _scene(*args, sliding=[True, False, False, False])
    assert [without[("ground_force", i)].color for i in range(4)] == [GREEN, GREEN, AMBER, RED]
    assert [with_flags[("ground_force", i)].color for i in range(4)] == [RED, GREEN, AMBER, RED]


def test_force_arrow_points_along_ground_force_in_world():
    vehicle = Vehicle.default()
    beta = np.array([0.3, -0.2, 1.0, 0.0])
    lr, ll = np.array([1000.0, 0, -500, 0]), np.array([0.0, 2000, 0, 0])
    theta = 0.5
    scene = _scene(vehicle, (1, 2, theta), beta, lr, ll, np.zeros(4), force_scale_m_per_N=1e-3)
    frames = pod_frames(vehicle, beta)
    rot = np.array([[math.cos(theta), -math.sin(theta)], [math.sin(theta), math.cos(theta)]])
    for i in range(4):
        f_body = lr[i] * frames.heading[i] + ll[i] * frames.normal[i]
        start, end = scene[("ground_force", i)].points
        np.testing.assert_allclose(end[:2] - start[:2], 1e-3 * rot @ f_body, atol=1e-12)
        np.testing.assert_allclose(start[:2], np.array([1, 2]) + rot @ frames.contact_m[i],
                                   atol=1e-12)


def test_commanded_path_straight_line_and_arc():
    path = CommandedPath(min_spacing_m=0.0, cmd_timeout_s=10.0)
    assert path.points().shape == (0, 2)
    path.add(0.0, [1.0, 0.0, 0.0])  # no pose yet: ignored
    assert path.points().shape == (0, 2)
    path.add(0.0, [1.0, 0.0, 0.0], pose_world=(1.0, 1.0, math.pi / 2))
    path.add(2.0, [0.0, 0.0, 0.0])
    np.testing.assert_allclose(path.points(3.0)[-1], [1.0, 3.0], atol=1e-12)  # body x = north
    # a quarter circle of radius 1: v = 1, omega = 1 for pi/2 s
    arc = CommandedPath(min_spacing_m=0.0, cmd_timeout_s=10.0)
    arc.add(0.0, [1.0, 0.0, 1.0], pose_world=(0.0, 0.0, 0.0))
    np.testing.assert_allclose(arc.points(math.pi / 2)[-1], [1.0, 1.0], atol=1e-12)
    arc.reset()
    assert arc.points().shape == (0, 2)


def test_commanded_path_is_bounded_and_batches_agree():
    one = CommandedPath(max_points=50, min_spacing_m=0.0)
    batched = CommandedPath(max_points=10_000, min_spacing_m=0.0)
    for k in range(300):
        tw = [0.5, 0.1 * math.sin(k / 10), 0.2]
        one.add(k * 0.01, tw, (0, 0, 0))
        batched.add(k * 0.01, tw, (0, 0, 0))
        if k % 7 == 0:
            batched.points()  # integrating in pieces changes nothing
    assert len(one.points()) == 50
    np.testing.assert_allclose(one.points()[-1], batched.points()[-1], atol=1e-12)
    # the bounded path is the newest 50 points of the full one, also across the buffer's
    # compactions (300 points through a buffer of 100)
    assert len(batched.points()) == 301
    np.testing.assert_allclose(one.points(), batched.points()[-50:], atol=1e-12)
    np.testing.assert_allclose(one.points(3.5)[:-1], one.points(), atol=0)  # tail appended
    with pytest.raises(ValueError, match="max_points"):
        CommandedPath(max_points=1)


def test_shipped_foxglove_layout_uses_the_bridge_topics_and_traction_columns():
    import json
    import re

    from harness import REPO

    from omni_vehicle.interfaces import TRACTION_ROW_FIELDS
    from omni_vehicle.nodes.foxglove import DEFAULT_TOPICS

    layout = json.loads((REPO / "config" / "foxglove_layout.json").read_text())
    panels = layout["configById"]
    kinds = {key.split("!")[0] for key in panels}
    assert {"3D", "Plot", "DiagnosticSummary"} <= kinds
    topics = {"/" + t.lstrip("/") for t in DEFAULT_TOPICS} | {"/tf", "/scene"}
    assert set(panels["3D!omni"]["topics"]) <= topics
    f = len(TRACTION_ROW_FIELDS)  # the published row: utilisation is column 5 of each pod's
    util = TRACTION_ROW_FIELDS.index("traction_utilization")
    paths = [p["value"] for p in panels["Plot!traction"]["paths"]]
    assert paths == [f"/traction.data[{i * f + util}]" for i in range(4)]
    for key in ("Plot!wheeltorque", "Plot!steertorque"):
        for p in panels[key]["paths"]:
            assert re.match(r"/joint_states\.effort\[\d\]$", p["value"])
    assert joint_names(4)[1] == panels["Plot!wheeltorque"]["paths"][0]["label"]


def test_commanded_path_is_the_reports_integration_of_its_commands():
    """The live path, integrated a few commands at a time, is the report's commanded
    trajectory (integrate_twist) at the command times, and its tail is the last command held."""
    from omni_vehicle.report.trajectory import integrate_twist

    rng = np.random.default_rng(3)
    t = np.cumsum(rng.uniform(0.01, 0.4, 200))  # some gaps longer than the 0.25 s timeout
    tw = np.column_stack([rng.normal(0.3, 0.2, 200), rng.normal(0, 0.2, 200),
                          rng.normal(0, 0.5, 200)])
    pose0 = (1.0, -2.0, 0.4)
    path = CommandedPath(min_spacing_m=0.0, cmd_timeout_s=0.25)
    for k in range(200):
        path.add(t[k], tw[k], pose0)
        if k % 9 == 0:
            path.points(t[k])
    t_end = t[-1] + 0.1
    want = integrate_twist(t, tw, pose0, t_eval=np.append(t, t_end), cmd_timeout_s=0.25)
    got = path.points(t_end)
    np.testing.assert_allclose(got[1:], want[:, :2], atol=1e-12)  # row 0: the start pose
    np.testing.assert_allclose(got[0], pose0[:2], atol=0)
