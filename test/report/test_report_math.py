"""The report's pure pieces: exact twist integration, tracking error, internal forces, topics."""

from __future__ import annotations

import math

import numpy as np
import pytest

from omni_vehicle.report.loader import match_topics
from omni_vehicle.report.summary import (
    ground_force_matrix,
    internal_forces,
    motor_stats,
    motors_stats,
    slip_intervals,
    time_at_limit,
)
from omni_vehicle.report.trajectory import (
    advance_pose,
    integrate_twist,
    tracking_error,
    wrap_angle,
)


def test_zero_order_hold_integration_is_an_exact_arc():
    v, w = 0.4, 0.3
    t = np.arange(0.0, 10.0, 0.37)  # irregular relative to the arc: exactness, not step size
    tw = np.tile((v, 0.0, w), (t.size, 1))
    t_eval = np.linspace(0.0, t[-1], 50)
    pose = integrate_twist(t, tw, (1.0, 2.0, 0.0), t_eval=t_eval, cmd_timeout_s=1.0)
    expected = np.column_stack(
        (1.0 + v / w * np.sin(w * t_eval), 2.0 + v / w * (1 - np.cos(w * t_eval)), w * t_eval)
    )
    np.testing.assert_allclose(pose, expected, atol=1e-12)


@pytest.mark.parametrize("w", [0.0, 1e-12, -3e-7, 0.3, -2.5, 40.0])
def test_advance_pose_on_floats_is_integrate_twist_for_one_command(w):
    """The scalar SE(2) exponential of the live view equals the report's vectorised one, also
    for yaw rates at and near zero (no cancellation) and for several turns."""
    rng = np.random.default_rng(7)
    for _ in range(20):
        pose0 = rng.uniform(-5.0, 5.0, 3)
        tw = np.array([rng.normal(0, 0.5), rng.normal(0, 0.5), w])
        dt = float(rng.uniform(0.0, 2.0))
        want = integrate_twist(np.array([0.0]), tw[None], pose0, t_eval=np.array([dt]),
                               cmd_timeout_s=10.0)[0]
        got = advance_pose(pose0, tw, dt)
        assert isinstance(got, tuple) and len(got) == 3
        np.testing.assert_allclose(got, want, rtol=1e-13, atol=1e-13)


def test_poses_at_the_command_times_are_the_general_evaluation_there():
    """t_eval = the command times (the report's usual case) takes a shortcut; it gives what the
    general evaluation gives at those times, duplicate times and timeouts included."""
    rng = np.random.default_rng(3)
    t = np.sort(np.concatenate((rng.uniform(0.0, 8.0, 60), [2.0, 2.0, 2.0])))
    tw = rng.normal(size=(t.size, 3))
    general = integrate_twist(t, tw, (0.5, -1.0, 0.2), t_eval=np.append(t, 9.0), cmd_timeout_s=0.3)
    np.testing.assert_array_equal(integrate_twist(t, tw, (0.5, -1.0, 0.2), cmd_timeout_s=0.3),
                                  general[:-1])
    np.testing.assert_array_equal(
        integrate_twist(t, tw, (0.5, -1.0, 0.2), t_eval=t.copy(), cmd_timeout_s=0.3), general[:-1])


def test_motor_numbers_of_many_columns_are_each_columns_own_to_the_bit():
    """motors_stats computes every joint at once; each column's numbers are motor_stats of that
    column alone, to the bit, also where one column has non-finite samples (dropped there
    only); time_at_limit likewise."""
    rng = np.random.default_rng(5)
    t = np.cumsum(rng.uniform(0.005, 0.015, 400))
    w = rng.normal(size=(400, 3))
    tau = rng.normal(scale=300.0, size=(400, 3))
    clean = motors_stats(t, w, tau)
    assert clean == [motor_stats(t, w[:, j], tau[:, j]) for j in range(3)]
    tau[10:20, 1] = np.nan
    w[50, 2] = np.inf
    dirty = motors_stats(t, w, tau)
    assert dirty[0] == clean[0]
    assert dirty[1]["samples"] == 390 and dirty[2]["samples"] == 399
    for j in (1, 2):
        ok = np.isfinite(w[:, j]) & np.isfinite(tau[:, j])
        assert dirty[j] == motor_stats(t[ok], w[ok, j], tau[ok, j])
    at = time_at_limit(t, tau[:, 0], 400.0)
    assert 0.0 < at < t[-1] - t[0]
    assert at == pytest.approx(np.sum(np.diff(t)[np.abs(tau[:-1, 0]) >= 0.995 * 400.0]), rel=1e-12)


def test_pure_strafe_from_a_rotated_start_moves_along_the_rotated_axis():
    t = np.array([0.0, 1.0, 2.0])
    tw = np.array([[0.0, 0.5, 0.0]] * 3)
    pose = integrate_twist(t, tw, (0.0, 0.0, math.pi / 2), t_eval=np.array([2.0]), cmd_timeout_s=1)
    np.testing.assert_allclose(pose, [[-1.0, 0.0, math.pi / 2]], atol=1e-12)


def test_nothing_moves_before_the_first_command_or_after_the_timeout():
    t = np.array([1.0, 1.1])
    tw = np.array([[1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    pose = integrate_twist(
        t, tw, (0.0, 0.0, 0.0), t_eval=np.array([0.5, 1.05, 5.0]), cmd_timeout_s=0.2
    )
    np.testing.assert_allclose(pose[:, 0], [0.0, 0.05, 0.1 + 0.2], atol=1e-12)


def test_tracking_error_in_commanded_body_axes_and_wrapped_heading():
    cmd = np.array([[0.0, 0.0, math.pi / 2], [0.0, 0.0, math.pi - 0.01]])
    meas = np.array([[0.0, 0.1, math.pi / 2], [0.0, 0.0, -math.pi + 0.01]])
    e = tracking_error(meas, cmd)
    assert e["along_m"][0] == pytest.approx(0.1) and e["cross_m"][0] == pytest.approx(0.0)
    assert e["heading_rad"][1] == pytest.approx(0.02)
    assert wrap_angle(np.array([-math.pi]))[0] == pytest.approx(math.pi)


def test_internal_forces_have_zero_net_wrench_and_pure_net_forces_have_none():
    rng = np.random.default_rng(7)
    k, n = 20, 5
    ang = rng.uniform(-np.pi, np.pi, (k, n))
    h = np.stack((np.cos(ang), np.sin(ang)), axis=-1)
    nrm = np.stack((-np.sin(ang), np.cos(ang)), axis=-1)
    p = rng.uniform(-1.5, 1.5, (k, n, 2))
    lr, ll = rng.normal(0, 1000, (k, n)), rng.normal(0, 1000, (k, n))
    f_int = internal_forces(h, nrm, p, lr, ll)
    g = ground_force_matrix(p)
    np.testing.assert_allclose(np.einsum("kij,kj->ki", g, f_int.reshape(k, 2 * n)), 0, atol=1e-8)
    # the closed-form 3 x 3 solve is the pseudo-inverse split F - G^+ G F
    stacked = (lr[..., None] * h + ll[..., None] * nrm).reshape(k, 2 * n)
    via_pinv = stacked - np.einsum("kij,kjl,kl->ki", np.linalg.pinv(g), g, stacked)
    np.testing.assert_allclose(f_int.reshape(k, 2 * n), via_pinv, rtol=1e-9, atol=1e-7)
    # forces in the row space of G (what a net wrench needs, minimum norm) are not internal
    c = rng.normal(0, 100, (k, 3))
    f_net = np.einsum("kji,kj->ki", g, c).reshape(k, n, 2)
    lr_net = np.einsum("kni,kni->kn", f_net, h)
    ll_net = np.einsum("kni,kni->kn", f_net, nrm)
    np.testing.assert_allclose(internal_forces(h, nrm, p, lr_net, ll_net), 0, atol=1e-8)


def test_slip_interval_at_the_last_sample_is_closed_there():
    t = np.array([0.0, 0.1, 0.2, 0.3])
    u = np.array([[0.5], [1.0], [0.9], [1.1]])
    got = slip_intervals(t, u)
    assert [(s["start_s"], s["end_s"]) for s in got] == [(0.1, 0.1), (0.3, 0.3)]


def test_topics_match_by_last_name_component_and_type():
    recorded = {
        "/robot/joint_states": "sensor_msgs/msg/JointState",
        "/odom": "nav_msgs/msg/Odometry",
        "/robot/odom": "nav_msgs/msg/Odometry",
        "/cmd_vel": "geometry_msgs/msg/TwistStamped",
        "/traction": "std_msgs/msg/String",  # wrong type: not the plant's traction
    }
    got = match_topics(recorded)
    assert got == {"joint_states": "/robot/joint_states", "odom": "/odom", "cmd_vel": "/cmd_vel"}


def _joint_states(stamps_ns):
    from sensor_msgs.msg import JointState

    msgs = []
    for t in stamps_ns:
        m = JointState()
        m.header.stamp.sec, m.header.stamp.nanosec = divmod(int(t), 10**9)
        msgs.append(m)
    return msgs


def test_header_stamps_are_the_time_base_when_they_are_on_the_bag_clock():
    from omni_vehicle.report.loader import _on_header_stamps

    period = 10_000_000
    stamps = [5 * 10**9 + k * period for k in range(50)]
    # Logged one period early and with a jitter (the plant publishes before /clock moves on).
    logs = [t - period + (k % 3) * 1000 for k, t in enumerate(stamps)]
    items, source = _on_header_stamps(list(zip(logs, _joint_states(stamps), strict=True)))
    assert source == "header"
    assert [t for t, _ in items] == stamps


def test_old_header_stamps_fall_back_to_log_time():
    """A bag recorded from a replay carries the old run's stamps: the log time is kept."""
    from geometry_msgs.msg import Twist

    from omni_vehicle.report.loader import _on_header_stamps

    stamps = [1000 * 10**9 + k * 10_000_000 for k in range(20)]
    logs = [7 * 10**9 + k * 10_000_000 for k in range(20)]
    original = list(zip(logs, _joint_states(stamps), strict=True))
    items, source = _on_header_stamps(original)
    assert source == "log" and items == original
    # Messages without a header always use the log time.
    headerless = [(t, Twist()) for t in logs]
    assert _on_header_stamps(headerless) == (headerless, "log")
