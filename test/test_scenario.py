"""Scenario segments -> twist(t): analytic endpoints of the default manoeuvre, blends, errors."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from omni_vehicle.config_files import default_scenario_path
from omni_vehicle.scenario import Scenario, Segment, load_scenario

REPO = Path(__file__).resolve().parents[1]
TOP_SPEED_MPS = 0.44704  # 1 mph, the paper's top speed


def _cosine_segment_endpoints(scenario: Scenario, pose0=(0.0, 0.0, 0.0)):
    """Endpoints segment by segment, by hand, for scenarios whose blends are analytic.

    Valid when every body-frame segment is a pure rotation (no translation): then the world
    velocity of a blend is (1 - w) v_prev + w v_cur with constant world vectors, and
    integral(w) over a blend of length b is b / 2 for both blend shapes.
    """
    x, y, th = pose0
    out = []
    prev = (0.0, 0.0, 0.0)
    for seg in scenario.segments:
        assert seg.frame == "world" or seg.speed_mps == 0.0
        b, T = seg.blend_s, seg.duration_s
        cur = seg.twist
        x += prev[0] * b / 2 + cur[0] * (T - b / 2)
        y += prev[1] * b / 2 + cur[1] * (T - b / 2)
        th += prev[2] * b / 2 + cur[2] * (T - b / 2)
        out.append((x, y, th))
        prev = cur
    return np.array(out)


def test_default_scenario_is_the_papers_fig14_manoeuvre():
    sc = Scenario.default()
    names = [s.name for s in sc.segments]
    assert names == ["move_y", "move_x", "rotate", "translate_rotate", "stop"]
    # first +y, then +x with no stop in between (an "immediate" switch: one blend, >= 0.28 m/s)
    assert sc.segments[0].twist[:2] == (0.0, 0.4) and sc.segments[1].twist[:2] == (0.4, 0.0)
    t_switch = sc.start_times_s[1]
    speeds = [
        np.hypot(*sc.twist_world(t)[:2]) for t in np.linspace(t_switch - 1, t_switch + 2, 301)
    ]
    assert min(speeds) >= 0.4 / np.sqrt(2) - 1e-9
    assert sc.segments[2].speed_mps == 0.0 and sc.segments[2].twist[2] != 0.0
    assert sc.segments[3].speed_mps > 0.0 and sc.segments[3].twist[2] != 0.0
    assert sc.peak_speed_mps <= TOP_SPEED_MPS
    assert 35.0 <= sc.duration_s <= 45.0
    assert sc.has_world_segments


@pytest.mark.parametrize("name", ["maneuver_fig14.yaml", "maneuver_short.yaml"])
def test_commanded_twist_integrates_to_the_analytic_segment_endpoints(name):
    sc = load_scenario(REPO / "config" / name)
    path = sc.target_path(dt_s=0.01)
    expected = _cosine_segment_endpoints(sc)
    ends = np.cumsum([s.duration_s for s in sc.segments])
    for end, pose in zip(ends, expected, strict=True):
        i = int(np.argmin(np.abs(path.t_s - end)))
        assert path.t_s[i] == pytest.approx(end, abs=1e-9)
        np.testing.assert_allclose(path.pose_world[i], pose, atol=1e-7)
        assert sc.heading(end) == pytest.approx(pose[2], abs=1e-12)


def test_default_endpoints_match_the_numbers_documented_in_the_yaml():
    path = Scenario.default().target_path(dt_s=0.01)
    documented = {
        8.0: (0.0, 3.0, 0.0),
        16.0: (3.0, 3.2, 0.0),
        25.0: (3.2, 3.2, 2.55),
        36.0: (0.05, 1.1, 0.6),
        39.0: (-0.1, 1.0, 0.5),
    }
    for t, pose in documented.items():
        i = int(np.argmin(np.abs(path.t_s - t)))
        np.testing.assert_allclose(path.pose_world[i], pose, atol=1e-7)


def test_target_path_samples_are_increasing_and_no_coarser_than_dt():
    path = Scenario.default().target_path(dt_s=0.05)
    dt = np.diff(path.t_s)
    assert np.all(dt > 0) and dt.max() <= 0.05 + 1e-12
    assert path.pose_world.shape == (path.t_s.size, 3) == path.twist_body.shape


def test_body_frame_arc_integrates_to_the_exact_circle():
    # constant body twist v_x = v, omega = w: a circle of radius v / w (blend-free)
    v, w, T = 0.4, 0.25, 10.0
    sc = Scenario((Segment(duration_s=T, twist=(v, 0.0, w)),))
    pose = sc.target_path(dt_s=0.01).pose_world[-1]
    expected = (v / w * math.sin(w * T), v / w * (1 - math.cos(w * T)), w * T)
    np.testing.assert_allclose(pose, expected, atol=1e-9)


def test_world_frame_segment_is_rotated_by_the_current_heading():
    sc = Scenario((Segment(duration_s=1.0, twist=(0.4, 0.0, 0.0), frame="world"),))
    vx, vy, omega = sc.twist_body(0.5, theta=math.pi / 2)
    np.testing.assert_allclose((vx, vy, omega), (0.0, -0.4, 0.0), atol=1e-12)
    np.testing.assert_allclose(sc.twist_world(0.5, theta=1.0), (0.4, 0.0, 0.0), atol=1e-12)


@pytest.mark.parametrize(
    ("shape", "w_mid", "w_quarter"),
    [("cosine", 0.5, 0.5 * (1 - math.cos(math.pi / 4))), ("linear", 0.5, 0.25)],
)
def test_blend_moves_smoothly_from_the_previous_twist(shape, w_mid, w_quarter):
    sc = Scenario(
        (
            Segment(duration_s=2.0, twist=(0.4, 0.0, 0.0)),
            Segment(duration_s=2.0, twist=(0.0, 0.4, 0.0), blend_s=1.0),
        ),
        blend_shape=shape,
    )
    assert sc.twist_body(1.99) == (0.4, 0.0, 0.0)
    np.testing.assert_allclose(sc.twist_body(2.0), (0.4, 0.0, 0.0), atol=1e-12)
    np.testing.assert_allclose(sc.twist_body(2.5), (0.4 * (1 - w_mid), 0.4 * w_mid, 0), atol=1e-12)
    np.testing.assert_allclose(
        sc.twist_body(2.25), (0.4 * (1 - w_quarter), 0.4 * w_quarter, 0), atol=1e-12
    )
    assert sc.twist_body(3.0) == (0.0, 0.4, 0.0)


def test_first_segment_blends_from_rest_and_zero_blend_is_a_step():
    sc = Scenario(
        (
            Segment(duration_s=1.0, twist=(0.2, 0.0, 0.0), blend_s=0.5),
            Segment(duration_s=1.0, twist=(0.0, 0.0, 0.3), blend_s=0.0),
        )
    )
    assert sc.twist_body(0.0) == pytest.approx((0.0, 0.0, 0.0))
    assert sc.twist_body(1.0) == (0.0, 0.0, 0.3)


def test_twist_is_zero_before_the_start_and_held_at_zero_after_the_end():
    sc = Scenario.default()
    assert sc.twist_body(-1.0) == (0.0, 0.0, 0.0)
    for t in (sc.duration_s, sc.duration_s + 0.01, sc.duration_s + 100.0):
        assert sc.twist_body(t, theta=1.0) == (0.0, 0.0, 0.0)
    assert sc.heading(sc.duration_s + 100.0) == pytest.approx(sc.heading(sc.duration_s))
    assert sc.segment_index(sc.duration_s) is None


def test_scenario_round_trips_through_its_dict():
    sc = Scenario.default()
    again = Scenario.from_dict(yaml.safe_load(yaml.safe_dump(sc.to_dict())))
    assert again == sc


def test_twist_may_be_a_list():
    sc = Scenario.from_dict({"segments": [{"duration_s": 1, "twist": [0.1, 0.2, 0.3]}]})
    assert sc.segments[0].twist == (0.1, 0.2, 0.3) and sc.segments[0].frame == "body"


@pytest.mark.parametrize(
    ("segment", "match"),
    [
        ({"duration_s": -1.0, "twist": [0, 0, 0]}, r"segments\[1\]\.duration_s must be > 0"),
        ({"duration_s": 0.0, "twist": [0, 0, 0]}, r"segments\[1\]\.duration_s must be > 0"),
        ({"duration_s": "x", "twist": [0, 0, 0]}, r"segments\[1\]\.duration_s must be a number"),
        ({"duration_s": 1.0, "twist": [0, 0]}, r"segments\[1\]\.twist must be 3 numbers"),
        ({"duration_s": 1.0, "twist": [0, float("nan"), 0]}, r"twist\.v_y must be finite"),
        ({"duration_s": 1.0, "twist": {"vx": 1}}, r"segments\[1\]: twist: unknown key"),
        ({"duration_s": 1.0, "twist": [0, 0, 0], "frame": "map"}, r"frame must be one of"),
        ({"duration_s": 1.0, "twist": [0, 0, 0], "blend_s": 2.0}, r"blend_s must be >= 0 and <="),
        ({"duration_s": 1.0, "twist": [0, 0, 0], "blend_s": -0.1}, r"blend_s must be >= 0"),
        ({"duration_s": 1.0}, r"segments\[1\]\.twist is required"),
        ({"duration_s": 1.0, "twist": [0, 0, 0], "durations": 1}, r"unknown key.*'durations'"),
        ("fast", r"segments\[1\]: must be a mapping"),
    ],
)
def test_invalid_segment_is_rejected_naming_the_field(segment, match):
    good = {"duration_s": 1.0, "twist": [0.1, 0.0, 0.0]}
    with pytest.raises(ValueError, match=match):
        Scenario.from_dict({"segments": [good, segment]})


def test_invalid_scenario_level_fields_are_rejected():
    with pytest.raises(ValueError, match="segments must be a non-empty list"):
        Scenario.from_dict({"segments": []})
    with pytest.raises(ValueError, match="blend_shape must be one of"):
        segments = [{"duration_s": 1, "twist": [0, 0, 0]}]
        Scenario.from_dict({"blend_shape": "cubic", "segments": segments})
    with pytest.raises(ValueError, match=r"unknown key\(s\) \['segment'\]"):
        Scenario.from_dict({"segment": []})
    with pytest.raises(ValueError, match="dt_s must be > 0"):
        Scenario.default().target_path(dt_s=0.0)


def test_load_scenario_names_the_file_in_errors(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("scenario:\n  segments:\n    - {duration_s: 1, twist: [0, 0, 0], blend_s: 5}\n")
    with pytest.raises(ValueError, match=r"bad\.yaml: segments\[0\]\.blend_s"):
        load_scenario(bad)
    with pytest.raises(ValueError, match="cannot read scenario file"):
        load_scenario(tmp_path / "missing.yaml")
    (tmp_path / "params.yaml").write_text("/**:\n  ros__parameters: {rate_hz: 10.0}\n")
    with pytest.raises(ValueError, match="top-level 'scenario' mapping"):
        load_scenario(tmp_path / "params.yaml")


def test_every_shipped_scenario_loads_within_the_top_speed():
    files = sorted((REPO / "config").glob("maneuver_*.yaml"))
    assert default_scenario_path() in files
    for f in files:
        sc = load_scenario(f)
        assert sc.peak_speed_mps <= TOP_SPEED_MPS, f


@pytest.mark.parametrize("path", sorted((REPO / "config").glob("maneuver_*.yaml")), ids=str)
def test_shipped_scenarios_stay_inside_the_kinematics_default_acceleration_limits(path):
    # kinematics node defaults: max_linear_accel_mps2 = 1.0, max_angular_accel_radps2 = 1.0
    sc = load_scenario(path)
    dt = 1e-3
    t = np.arange(0.0, sc.duration_s + dt, dt)
    world = np.array([sc.twist_world(ti, sc.heading(ti)) for ti in t])
    accel = np.diff(world, axis=0) / dt
    assert np.max(np.hypot(accel[:, 0], accel[:, 1])) <= 1.0
    assert np.max(np.abs(accel[:, 2])) <= 1.0


def test_scenario_module_does_not_import_rclpy():
    code = "import sys, omni_vehicle.scenario; sys.exit('rclpy' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code], cwd=REPO).returncode == 0
