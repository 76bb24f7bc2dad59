"""The slip report: traction rows with the slip fields, a wheel_odom topic, and bags without them.

Synthetic bags written with the project's BagWriter (as report_bag.py does), 2 s at 50 Hz, whose
slip fields are closed-form so every summary number has a value computed here by hand:

* pod 1 slides on samples 20..29 (m = 10 samples, t = 0.40 .. 0.58 s) at 0.1 m/s and 500 W;
* pod 3 slides from sample 50 (t = 1.0 s) to the end with slip speed 0.2 (t - 1) m/s and friction
  power 1000 (t - 1) W (linear: the trapezoidal rule is exact);
* pods 2 and 4 never slide;
* odom ends at (1.0, 0.5, 0.3), wheel_odom at (1.03, 0.46, 0.25).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from report_bag import write_bag

from omni_vehicle.interfaces import SLIP_TRACTION_FIELDS, TRACTION_FIELDS
from omni_vehicle.report import analyse, load_run, write_report
from omni_vehicle.report.figures import (
    OPTIONAL_FIGURES,
    fig18_spatial_response,
    fig20_traction,
)
from omni_vehicle.report.loader import KNOWN_TRACTION_FIELDS, traction_fields
from omni_vehicle.report.series import OdomSeries
from omni_vehicle.report.slip import wheel_odometry_drift

RATE_HZ = 50.0
DT = 1.0 / RATE_HZ
K = 101  # t = 0 .. 2 s
N = 4
T0_NS = 3_000_000_000
ODOM_END = (1.0, 0.5, 0.3)
WHEEL_END = (1.03, 0.46, 0.25)


def _tables(slip_fields: bool) -> np.ndarray:
    """(K, N, F) traction rows: today's eight fields, then (optionally) the slip fields."""
    t = np.arange(K) * DT
    fields = KNOWN_TRACTION_FIELDS if slip_fields else TRACTION_FIELDS
    table = np.zeros((K, N, len(fields)))
    col = {name: j for j, name in enumerate(fields)}
    fz = 16_000.0 + 100.0 * np.arange(N)
    table[:, :, col["normal_load_N"]] = fz
    table[:, :, col["friction_limit_N"]] = 0.57 * fz
    util = 0.2 + 0.5 * np.sin(np.pi * t / 2.0)[:, None] * (1 + 0.2 * np.arange(N))
    table[:, :, col["traction_utilization"]] = util
    table[:, :, col["ground_force_N"]] = util * 0.57 * fz
    table[:, :, col["lambda_roll_N"]] = util * 0.57 * fz
    table[:, :, col["rolling_resistance_Nm"]] = 12.0
    if slip_fields:
        sl, v, p = col["sliding"], col["slip_speed_mps"], col["friction_power_W"]
        table[20:30, 0, sl], table[20:30, 0, v], table[20:30, 0, p] = 1.0, 0.1, 500.0
        table[50:, 2, sl] = 1.0
        table[:, 2, v] = 0.2 * np.clip(t - 1.0, 0.0, None)
        table[:, 2, p] = 1000.0 * np.clip(t - 1.0, 0.0, None)
    return table


def _odometry(pose, t_ns):
    from nav_msgs.msg import Odometry

    od = Odometry()
    od.header.stamp.sec, od.header.stamp.nanosec = divmod(t_ns, 1_000_000_000)
    od.header.frame_id, od.child_frame_id = "odom", "base_link"
    od.pose.pose.position.x, od.pose.pose.position.y = float(pose[0]), float(pose[1])
    od.pose.pose.orientation.z = math.sin(pose[2] / 2)
    od.pose.pose.orientation.w = math.cos(pose[2] / 2)
    return od


def write_slip_bag(path, *, slip_fields=True, wheel_odom=True, label="field"):
    """Write the module's bag; returns the traction table written."""
    from rclpy.serialization import serialize_message
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension

    from omni_vehicle.bag import BagWriter

    table = _tables(slip_fields)
    f = table.shape[2]
    s = np.arange(K) / (K - 1)  # path parameter 0 .. 1
    odom = np.outer(s, ODOM_END)
    wheel = np.outer(s, WHEEL_END)
    with BagWriter(path) as bag:
        bag.add_topic("/traction", "std_msgs/msg/Float64MultiArray", "")
        bag.add_topic("/odom", "nav_msgs/msg/Odometry", "")
        if wheel_odom:
            bag.add_topic("/wheel_odom", "nav_msgs/msg/Odometry", "")
        for k in range(K):
            t_ns = T0_NS + round(k * DT * 1e9)
            tr = Float64MultiArray()
            tr.layout.dim = [MultiArrayDimension(label="pod", size=N, stride=N * f),
                             MultiArrayDimension(label=label, size=f, stride=f)]
            tr.data = table[k].ravel().tolist()
            bag.write("/traction", serialize_message(tr), t_ns)
            bag.write("/odom", serialize_message(_odometry(odom[k], t_ns)), t_ns)
            if wheel_odom:
                bag.write("/wheel_odom", serialize_message(_odometry(wheel[k], t_ns)), t_ns)
    return table


@pytest.fixture(scope="module")
def slip_report(tmp_path_factory):
    root = tmp_path_factory.mktemp("slip")
    write_slip_bag(root / "bag")
    return write_report(root / "bag", root / "report")


def test_summary_gives_time_sliding_slip_distance_and_friction_energy_per_pod(slip_report):
    pods = slip_report.summary["slip"]["pods"]
    assert [p["pod"] for p in pods] == [1, 2, 3, 4]
    # pod 1: m = 10 samples at 1 between zeros -> trapezoid (m - 1) dt + 2 (dt / 2) = m dt
    m = 10
    assert pods[0]["time_sliding_s"] == pytest.approx(m * DT, abs=1e-12)
    assert pods[0]["slip_distance_m"] == pytest.approx(0.1 * m * DT, abs=1e-12)
    assert pods[0]["friction_energy_J"] == pytest.approx(500.0 * m * DT, abs=1e-9)
    # pod 3: sliding from t = 1.0 s to the end (1 s) plus the rising edge's half sample;
    # int_1^2 0.2 (t - 1) dt = 0.1 m and int_1^2 1000 (t - 1) dt = 500 J
    assert pods[2]["time_sliding_s"] == pytest.approx(1.0 + DT / 2, abs=1e-9)
    assert pods[2]["slip_distance_m"] == pytest.approx(0.1, abs=1e-9)
    assert pods[2]["friction_energy_J"] == pytest.approx(500.0, abs=1e-6)
    assert pods[2]["peak_slip_speed_mps"] == pytest.approx(0.2)
    for p in (pods[1], pods[3]):
        assert p["time_sliding_s"] == p["slip_distance_m"] == p["friction_energy_J"] == 0.0
    total = slip_report.summary["slip"]["total_friction_energy_J"]
    assert total == pytest.approx(500.0 * m * DT + 500.0, abs=1e-6)


def test_sliding_intervals_are_the_runs_of_the_sliding_field(slip_report):
    intervals = slip_report.summary["slip"]["sliding_intervals"]
    assert [(s["pod"], s["start_s"], s["end_s"]) for s in intervals] == [
        (1, pytest.approx(20 * DT), pytest.approx(29 * DT)),
        (3, pytest.approx(50 * DT), pytest.approx(100 * DT)),
    ]
    assert intervals[0]["peak_slip_speed_mps"] == pytest.approx(0.1)


def test_wheel_odometry_drift_at_the_end(slip_report):
    drift = slip_report.summary["slip"]["wheel_odometry_drift"]
    # |(1.0, 0.5) - (1.03, 0.46)| = hypot(0.03, 0.04) = 0.05; 0.3 - 0.25 = 0.05 rad
    assert drift["distance_m"] == pytest.approx(0.05, abs=1e-12)
    assert drift["yaw_rad"] == pytest.approx(0.05, abs=1e-12)
    assert drift["odom_time_s"] == drift["wheel_odom_time_s"] == pytest.approx(2.0)


def test_drift_heading_is_wrapped():
    t = np.array([0.0, 1.0])
    truth = OdomSeries(t, np.array([[0, 0, 0], [1.0, 1.0, 3.1]]), np.zeros((2, 3)))
    est = OdomSeries(t, np.array([[0, 0, 0], [1.0, 1.0, -3.1]]), np.zeros((2, 3)))
    # 3.1 - (-3.1) = 6.2 rad is -0.0832 rad the short way round
    assert wheel_odometry_drift(truth, est)["yaw_rad"] == pytest.approx(6.2 - 2 * math.pi)


def test_files_show_the_slip_section_and_the_slip_figure(slip_report):
    on_disk = json.loads(slip_report.summary_json.read_text())
    assert on_disk["slip"] == json.loads(json.dumps(slip_report.summary["slip"]))
    assert "time_sliding_s" in on_disk["definitions"]
    md = slip_report.summary_md.read_text()
    assert "## Slip" in md and "Wheel-odometry drift at the end: 0.05 m" in md
    assert {"fig18", "fig20", "slip"} <= set(slip_report.figures)
    assert slip_report.figures["slip"].name == "slip.png"
    assert slip_report.figures["slip"].stat().st_size > 20_000
    assert "slip" not in slip_report.skipped


def test_fig18_overlays_the_wheel_odometry_path(slip_report):
    a = slip_report.analysis
    fig = fig18_spatial_response(a)
    (line,) = [ln for ln in fig.axes[0].lines if ln.get_label() == "wheel odometry (wheel_odom)"]
    np.testing.assert_allclose(line.get_xydata()[-1], WHEEL_END[:2])


def _purple_spans(fig) -> int:
    from matplotlib.colors import to_rgba

    return sum(
        1 for ax in fig.axes for p in ax.patches
        if np.allclose(p.get_facecolor()[:3], to_rgba("purple")[:3])
    )


def test_fig20_marks_where_pods_slid_apart_from_predicted_slip(slip_report, tmp_path):
    fig = fig20_traction(slip_report.analysis)
    assert _purple_spans(fig) == 2  # pod 1 once, pod 3 once
    assert "slid 0.20 s" in fig.axes[0].get_title() and "slid 0.00 s" in fig.axes[1].get_title()
    write_slip_bag(tmp_path / "old", slip_fields=False)
    old = fig20_traction(analyse(load_run(tmp_path / "old")))
    assert _purple_spans(old) == 0 and "slid" not in old.axes[0].get_title()


def test_fields_are_read_by_their_labels(tmp_path):
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension

    from omni_vehicle.ros.conversions import MessageError

    def msg(label, size):
        m = Float64MultiArray()
        m.layout.dim = [MultiArrayDimension(label="pod", size=1, stride=size),
                        MultiArrayDimension(label=label, size=size, stride=size)]
        return m

    assert traction_fields(msg("field", 8)) == TRACTION_FIELDS
    assert traction_fields(msg("field", 11)) == TRACTION_FIELDS + SLIP_TRACTION_FIELDS
    assert traction_fields(msg("field:a, b", 2)) == ("a", "b")
    with pytest.raises(MessageError, match="match no known layout"):
        traction_fields(msg("field", 9))
    with pytest.raises(MessageError, match="names 2 fields for width 3"):
        traction_fields(msg("field:a,b", 3))
    # a bag whose layout lists the names, slip fields first: read by name, not by position
    names = SLIP_TRACTION_FIELDS + TRACTION_FIELDS
    path = tmp_path / "named"
    table = write_slip_bag(path, label="field:" + ",".join(names))
    run = load_run(path)
    assert run.traction.fields == names
    # the columns written in KNOWN order now carry the names given: pod 1's "sliding" is the
    # first column, which the bag filled with normal_load_N
    np.testing.assert_allclose(run.traction.field("sliding"), table[:, :, 0])


def test_bags_without_slip_fields_or_wheel_odom_give_todays_report(tmp_path):
    # today's full synthetic bag (report_bag.py): no slip section, no slip figure (that it then
    # draws exactly FIGURES with nothing skipped is test_report_summary's)
    bag = tmp_path / "today"
    write_bag(bag)
    result = write_report(bag, tmp_path / "today_report", figures=False)
    assert "slip" not in result.summary and "time_sliding_s" not in result.summary["definitions"]
    assert not any(available(result.analysis) for *_, available in OPTIONAL_FIGURES)
    assert "## Slip" not in result.summary_md.read_text()
    assert load_run(bag).traction.fields == TRACTION_FIELDS
    # and the same rows with the slip fields appended give today's traction numbers unchanged
    write_slip_bag(tmp_path / "old", slip_fields=False, wheel_odom=False)
    write_slip_bag(tmp_path / "new", slip_fields=True, wheel_odom=False)
    old = write_report(tmp_path / "old", tmp_path / "old_report", figures=False).summary
    new = write_report(tmp_path / "new", tmp_path / "new_report", figures=False).summary
    assert "slip" not in old and new["slip"]["wheel_odometry_drift"] is None
    assert old["traction"] == new["traction"] and old["topics"] == new["topics"]


def test_wheel_odom_alone_gives_the_drift_without_slip_fields(tmp_path):
    write_slip_bag(tmp_path / "b", slip_fields=False, wheel_odom=True)
    s = write_report(tmp_path / "b", tmp_path / "r", figures=False).summary
    assert s["slip"]["pods"] is None and s["slip"]["sliding_intervals"] == []
    assert s["slip"]["wheel_odometry_drift"]["distance_m"] == pytest.approx(0.05, abs=1e-12)
    assert "wheel_odom" in s["topics"]["found"] and "wheel_odom" not in s["topics"]["missing"]
