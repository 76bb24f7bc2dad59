"""Bad input, property-based: commands, wrenches, setpoints, parameter files and bag files.

Messages: plant (as fast as possible, /clock), kinematics and recorder (sim time) share one
executor with a probe; hypothesis sends batches of bad ``cmd_vel`` (NaN, inf, huge),
``external_wrench`` (NaN, huge, unknown frame_id) and ``pod_setpoints`` (wrong names, wrong
lengths, NaN, huge) and then spins until every node has published again. Nothing may raise out
of a callback (the executor would re-raise it here), every published joint_states, odom,
pod_setpoints and traction field must be finite (pod_setpoints wheel positions are NaN by
contract), and the recorder, fed garbage on a topic of its own, must have recorded every command
sent. Parameter files: a broken vehicle description is a ``ValueError`` naming the field, from
``load_vehicle`` in-process and as exit status 2 with one line from a node process. Bag files:
random bytes and truncations give exit status 2 and one ``error:`` line, never a traceback.
"""

from __future__ import annotations

import contextlib
import io
import math
import subprocess
from pathlib import Path

import numpy as np
import pytest
import yaml
from geometry_msgs.msg import Twist, WrenchStamped
from harness import REPO, cli_command, spin_until
from hypothesis import example, given, settings
from hypothesis import strategies as st
from nav_msgs.msg import Odometry
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String

from omni_vehicle.interfaces import joint_names
from omni_vehicle.model import load_vehicle
from omni_vehicle.nodes.kinematics import KinematicsNode
from omni_vehicle.nodes.plant import PlantNode
from omni_vehicle.nodes.recorder import RecorderNode

N_PODS = 4
NAMES = joint_names(N_PODS)
#: frame_id of the bad pod_setpoints sent here, to tell them from the kinematics node's.
BAD_FRAME = "bad_input"
VEHICLE_YAML = REPO / "config" / "navy_vehicle.yaml"

# ------------------------------------------------------------------------------ strategies
bad_floats = st.one_of(
    st.sampled_from([math.nan, math.inf, -math.inf, 1e308, -1e308, 1e12, -1e12, 0.0]),
    st.floats(allow_nan=True, allow_infinity=True),
)
twists = st.tuples(*[bad_floats] * 6)
wrench_frames = st.sampled_from(["", "base_link", "odom", "map", "base_link ", "wrong/frame"])
name_lists = st.one_of(
    st.just(list(NAMES)),
    st.permutations(NAMES).map(list),
    st.lists(st.sampled_from([*NAMES, "pod5_steer", "wheel", ""]), max_size=10),
    st.just(list(NAMES[:-1])),  # one joint missing
    st.just([*NAMES, NAMES[0]]),  # a duplicate
)


@st.composite
def setpoint_messages(draw):
    names = draw(name_lists)
    n_values = draw(st.one_of(st.just(len(names)), st.integers(0, 12)))
    velocity = draw(st.lists(bad_floats, min_size=n_values, max_size=n_values))
    position = draw(st.one_of(st.just([]), st.lists(bad_floats, min_size=len(names),
                                                    max_size=len(names))))
    msg = JointState(name=names)
    msg.header.frame_id = BAD_FRAME
    msg.velocity = velocity
    msg.position = position
    return ("pod_setpoints", msg)


@st.composite
def cmd_vel_messages(draw):
    v = draw(twists)
    msg = Twist()
    (msg.linear.x, msg.linear.y, msg.linear.z, msg.angular.x, msg.angular.y,
     msg.angular.z) = v
    return ("cmd_vel", msg)


@st.composite
def wrench_messages(draw):
    v = draw(twists)
    msg = WrenchStamped()
    msg.header.frame_id = draw(wrench_frames)
    w = msg.wrench
    w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z = v
    return ("external_wrench", msg)


@st.composite
def garbage_messages(draw):
    text = draw(st.one_of(st.text(max_size=50), st.just("\x00" * 10000),
                          st.just("x" * 1_000_000)))
    return ("garbage", String(data=text))


def _cmd_vel(vx: float, vy: float, wz: float):
    msg = Twist()
    msg.linear.x, msg.linear.y, msg.angular.z = vx, vy, wz
    return ("cmd_vel", msg)


def _wrench(fx: float, fy: float, mz: float, frame_id: str):
    msg = WrenchStamped()
    msg.header.frame_id = frame_id
    msg.wrench.force.x, msg.wrench.force.y, msg.wrench.torque.z = fx, fy, mz
    return ("external_wrench", msg)


def _setpoints(names: list[str], velocity: list[float]):
    msg = JointState(name=names)
    msg.header.frame_id = BAD_FRAME
    msg.velocity = velocity
    return ("pod_setpoints", msg)


bad_messages = st.one_of(cmd_vel_messages(), wrench_messages(), setpoint_messages(),
                         garbage_messages())


# ------------------------------------------------------------------------------ the rig
def _finite(values) -> bool:
    return bool(np.all(np.isfinite(np.asarray(values, dtype=np.float64))))


def check_joint_states(msg) -> None:
    assert _finite(msg.position) and _finite(msg.velocity) and _finite(msg.effort), msg


def check_setpoints(msg) -> None:
    if msg.header.frame_id == BAD_FRAME:
        return  # one of ours, not the kinematics node's
    assert _finite(msg.velocity), msg
    steer = [p for name, p in zip(msg.name, msg.position, strict=True) if name.endswith("_steer")]
    assert _finite(steer), msg  # wheel positions are NaN by contract


def check_odom(msg) -> None:
    p, t = msg.pose.pose, msg.twist.twist
    values = [p.position.x, p.position.y, p.position.z, p.orientation.x, p.orientation.y,
              p.orientation.z, p.orientation.w, t.linear.x, t.linear.y, t.linear.z,
              t.angular.x, t.angular.y, t.angular.z, *msg.pose.covariance,
              *msg.twist.covariance]
    assert _finite(values), msg


def check_traction(msg) -> None:
    assert _finite(msg.data), msg


class Rig:
    """Plant, kinematics, recorder and a probe in one executor on the plant's sim time."""

    def __init__(self, executor, ros_context, bag_dir: Path):
        import rclpy

        def params(**kw):
            return [Parameter(k, value=v) for k, v in kw.items()]

        self.executor = executor
        self.plant = PlantNode(context=ros_context, parameter_overrides=params(
            real_time_factor=0.0, publish_clock=True))
        self.kinematics = KinematicsNode(context=ros_context, parameter_overrides=params(
            use_sim_time=True))
        self.recorder = RecorderNode(context=ros_context, parameter_overrides=params(
            use_sim_time=True, output=str(bag_dir), qos_depth=10000, discovery_period_s=0.05,
            topics=["cmd_vel", "joint_states", "odom", "garbage"]))
        self.probe = rclpy.create_node("bad_input_probe", context=ros_context,
                                       parameter_overrides=params(use_sim_time=True))
        self.counts = {"joint_states": 0, "pod_setpoints": 0, "odom": 0, "traction": 0}
        for msg_type, topic, check in (
            (JointState, "joint_states", check_joint_states),
            (JointState, "pod_setpoints", check_setpoints),
            (Odometry, "odom", check_odom),
            (Float64MultiArray, "traction", check_traction),
        ):
            self.probe.create_subscription(
                msg_type, topic, lambda m, c=check, t=topic: self._on(t, c, m), 100)
        self.failures: list[str] = []
        self.pubs = {
            "cmd_vel": self.probe.create_publisher(Twist, "cmd_vel", 1000),
            "external_wrench": self.probe.create_publisher(WrenchStamped, "external_wrench", 10),
            "pod_setpoints": self.probe.create_publisher(JointState, "pod_setpoints", 10),
            "garbage": self.probe.create_publisher(String, "garbage", 1000),
        }
        self.sent = {"cmd_vel": 0, "garbage": 0}
        for node in (self.plant, self.kinematics, self.recorder, self.probe):
            executor.add_node(node)

    def _on(self, topic, check, msg) -> None:
        self.counts[topic] += 1
        try:
            check(msg)
        except AssertionError as exc:
            self.failures.append(f"{topic}: {exc}")

    def wait_recording(self) -> None:
        wanted = {"/cmd_vel", "/joint_states", "/odom", "/garbage"}

        def ready() -> bool:
            return wanted <= set(self.recorder.recorded_topics) and all(
                self.pubs[t].get_subscription_count() >= 1 for t in ("cmd_vel", "garbage"))

        spin_until(self.executor, ready, 20.0, "the recorder to subscribe")

    def send(self, topic: str, msg) -> None:
        if topic == "external_wrench" or topic == "pod_setpoints":
            msg.header.stamp = self.plant.get_clock().now().to_msg()
        self.pubs[topic].publish(msg)
        if topic in self.sent:
            self.sent[topic] += 1

    def spin_until_everyone_published(self, what: str) -> None:
        """Every node publishes again: 3 fresh joint_states, odom, traction and 2 setpoints."""
        before = dict(self.counts)
        need = {"joint_states": 3, "odom": 3, "traction": 3, "pod_setpoints": 2}
        spin_until(self.executor, lambda: all(
            self.counts[t] - before[t] >= k for t, k in need.items()), 20.0, what)
        assert not self.failures, self.failures[:3]


def test_bad_commands_wrenches_setpoints_and_garbage_never_kill_a_node_or_publish_nan(
    executor, ros_context, tmp_path
):
    rig = Rig(executor, ros_context, tmp_path / "bag")
    rig.wait_recording()
    rig.spin_until_everyone_published("a first round of outputs")

    @settings(max_examples=30, deadline=None, database=None)
    @given(batch=st.lists(bad_messages, min_size=1, max_size=4))
    @example(batch=[_cmd_vel(math.nan, 0.0, math.inf), _cmd_vel(1e308, -1e308, 1e308)])
    @example(batch=[_wrench(1e12, -1e12, 1e12, "base_link"), _wrench(1e308, 0.0, 0.0, "odom")])
    @example(batch=[_wrench(math.nan, 0.0, 0.0, ""), _wrench(10.0, 0.0, 0.0, "map")])
    @example(batch=[_setpoints(list(NAMES), [1e12] * 8), _setpoints(list(NAMES), [math.nan] * 8),
                    _setpoints(["wheel"] * 8, [1.0] * 8), _setpoints(list(NAMES), [1.0] * 3)])
    def every_node_survives(batch):
        for topic, msg in batch:
            rig.send(topic, msg)
        rig.spin_until_everyone_published(f"outputs after {[t for t, _ in batch]}")
        # Back to sane inputs, so each batch starts from a driving, wrench-free vehicle.
        rig.send("external_wrench", WrenchStamped())
        ok = Twist()
        ok.linear.x = 0.1
        rig.send("cmd_vel", ok)
        rig.spin_until_everyone_published("outputs after sane inputs")

    every_node_survives()
    # The explicit examples alone are rejected by both nodes (logged, counted): safe reactions.
    assert {"pod_setpoints", "external_wrench"} <= set(rig.plant.rejected_messages)
    assert "cmd_vel" in rig.kinematics.rejected_messages
    assert rig.recorder.error is None
    # The recorder lost nothing: every command sent (garbage ones included) is in the bag,
    # despite the garbage topic (megabyte strings, NUL bytes) recorded next to it.
    spin_until(executor, lambda: rig.recorder.writer.topics.get("/cmd_vel") is not None, 5.0,
               "the cmd_vel topic in the writer")
    sent = dict(rig.sent)
    rig.recorder.close()
    from omni_vehicle.bag import BagReader

    counts = {name: info.count for name, info in BagReader(tmp_path / "bag").topics.items()}
    assert counts.get("/cmd_vel", 0) == sent["cmd_vel"], (counts, sent)
    assert counts.get("/garbage", 0) == sent["garbage"], (counts, sent)
    assert counts.get("/joint_states", 0) > 40 and counts.get("/odom", 0) > 40, counts


# ------------------------------------------------------------------------------ parameter files
def _vehicle_doc() -> dict:
    return yaml.safe_load(VEHICLE_YAML.read_text())


def _section(doc: dict) -> dict:
    return doc["/**"]["ros__parameters"]["vehicle"]


#: Fields that must be > 0 (or >= 0): (path inside the vehicle section, the name in the error).
POSITIVE_FIELDS = [
    (("chassis_mass_kg",), "chassis_mass_kg"),
    (("chassis_yaw_inertia_kgm2",), "chassis_yaw_inertia_kgm2"),
    (("payload_mass_kg",), "payload_mass_kg"),
    (("gravity_mps2",), "gravity_mps2"),
    (("material", "youngs_modulus_Pa"), "youngs_modulus_Pa"),
    (("material", "friction_coefficient"), "friction_coefficient"),
    (("pods", "defaults", "offset_m"), "offset_m"),
    (("pods", "defaults", "wheel_radius_m"), "wheel_radius_m"),
    (("pods", "defaults", "mass_kg"), "mass_kg"),
    (("pods", "defaults", "spin_inertia_kgm2"), "spin_inertia_kgm2"),
    (("pods", "defaults", "steer_motor", "torque_Nm"), "torque_Nm"),
    (("pods", "defaults", "wheel_motor", "speed_radps"), "speed_radps"),
    (("pods", "pod2", "position_m"), "position_m"),
]


def _set_path(section: dict, path: tuple, value) -> None:
    node = section
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value


@settings(max_examples=50, deadline=None, database=None)
@given(field=st.sampled_from(POSITIVE_FIELDS),
       value=st.sampled_from([-1.0, -1e9, math.nan, math.inf, "heavy", None, [1.0, 2.0, 3.0],
                              {"a": 1}]))
def test_broken_vehicle_field_is_a_value_error_naming_the_field(field, value, tmp_path_factory):
    path, name = field
    # position_m may be negative: a scalar, a string, None, three coordinates are all wrong.
    doc = _vehicle_doc()
    _set_path(_section(doc), path, value)
    bad = tmp_path_factory.mktemp("vehicle") / "vehicle.yaml"
    bad.write_text(yaml.safe_dump(doc))
    with pytest.raises(ValueError, match=name):
        load_vehicle(bad)


@pytest.mark.parametrize(
    ("mutate", "match"),
    [
        (lambda s: s["pods"].pop("pod3") and s["pods"].pop("pod4"), "at least 3 pods"),
        (lambda s: s.pop("chassis_mass_kg") and s.update(chassis_mass=1.0), "chassis_mass"),
        (lambda s: s["pods"]["pod1"].pop("position_m"), "position_m"),
        (lambda s: s.update(pods=[]), "at least 3 pods"),
        (lambda s: s.update(material="rubber"), "material"),
    ],
    ids=["two_pods", "misspelt_field", "missing_position", "no_pods", "material_not_a_map"],
)
def test_structurally_broken_vehicle_is_a_value_error_naming_the_field(tmp_path, mutate, match):
    doc = _vehicle_doc()
    mutate(_section(doc))
    bad = tmp_path / "vehicle.yaml"
    bad.write_text(yaml.safe_dump(doc))
    with pytest.raises(ValueError, match=match):
        load_vehicle(bad)


def _one_line_error(result: subprocess.CompletedProcess) -> str:
    output = result.stdout + result.stderr
    assert "Traceback" not in output, output
    errors = [ln for ln in result.stderr.splitlines() if ln.strip()]
    assert len(errors) == 1, output
    return errors[0]


def _negative_mass_vehicle(tmp_path: Path) -> Path:
    doc = _vehicle_doc()
    _section(doc)["chassis_mass_kg"] = -1814.0
    path = tmp_path / "negative_mass.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def test_plant_with_a_params_file_naming_a_broken_vehicle_exits_2_with_one_line(tmp_path):
    params = tmp_path / "plant_params.yaml"
    params.write_text(yaml.safe_dump(
        {"/**": {"ros__parameters": {"vehicle_file": str(_negative_mass_vehicle(tmp_path))}}}))
    result = subprocess.run(cli_command("plant", "--ros-args", "--params-file", str(params)),
                            capture_output=True, text=True, timeout=120, cwd=REPO)
    assert result.returncode == 2, result.stdout + result.stderr
    assert "chassis_mass_kg" in _one_line_error(result)


def test_kinematics_with_a_wrongly_typed_params_file_exits_2_naming_the_parameter(tmp_path):
    params = tmp_path / "kinematics_params.yaml"
    params.write_text(yaml.safe_dump({"/**": {"ros__parameters": {"rate_hz": "fast"}}}))
    result = subprocess.run(
        cli_command("kinematics", "--ros-args", "--params-file", str(params)),
        capture_output=True, text=True, timeout=120, cwd=REPO)
    assert result.returncode == 2, result.stdout + result.stderr
    assert "rate_hz" in _one_line_error(result)


def test_plant_given_a_vehicle_params_file_with_a_negative_mass_refuses_to_start(tmp_path):
    """config/navy_vehicle.yaml says "nodes take it with --params-file": a node given such a
    file with a broken vehicle must refuse it, not silently simulate the default vehicle."""
    from harness import NodeProcess

    bad = _negative_mass_vehicle(tmp_path)
    argv = cli_command("plant", "--ros-args", "-r", "__ns:=/sys_bad_params",
                       "--params-file", str(bad))
    with NodeProcess(argv, tmp_path / "plant.log") as proc:
        started = False
        for _ in range(1200):  # at most 120 s: the process either exits or reports its set-up
            try:
                proc.proc.wait(timeout=0.1)
                break
            except subprocess.TimeoutExpired:
                if "pods, dt" in proc.output():
                    started = True
                    break
        status = proc.stop()
        output = proc.output() if not proc._log.closed else proc.log_path.read_text()
    assert not started and status == 2, (
        f"the plant started (exit {status} on SIGINT) with a vehicle params file whose "
        f"chassis_mass_kg is < 0:\n{output}")
    assert "chassis_mass_kg" in output and "Traceback" not in output, output


# ------------------------------------------------------------------------------ bag files
@pytest.fixture(scope="module")
def small_bag(tmp_path_factory) -> Path:
    """A real bag (20 Twists, no compression) to cut."""
    from rclpy.serialization import serialize_message

    from omni_vehicle.bag import BagWriter

    out = tmp_path_factory.mktemp("bags") / "good"
    writer = BagWriter(out, compression="none")
    writer.add_topic("/cmd_vel", "geometry_msgs/msg/Twist", [])
    for k in range(20):
        msg = Twist()
        msg.linear.x = float(k)
        writer.write("/cmd_vel", serialize_message(msg), (k + 1) * 10_000_000)
    writer.close()
    return next(out.glob("*.mcap"))


def _bag_info(path: Path) -> tuple[int, str]:
    from omni_vehicle.bag.cli import main

    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        status = main(["info", str(path)])
    return status, err.getvalue()


@settings(max_examples=50, deadline=None, database=None)
@given(blob=st.binary(max_size=2000), magic=st.booleans(), cut=st.integers(0, 4000),
       use_real=st.booleans())
def test_bag_info_on_random_or_truncated_bytes_is_ok_or_one_error_line(
    small_bag, tmp_path_factory, blob, magic, cut, use_real
):
    from omni_vehicle.bag.reader import MCAP_MAGIC

    data = small_bag.read_bytes()[:cut] if use_real else (MCAP_MAGIC if magic else b"") + blob
    path = tmp_path_factory.mktemp("cut") / "bag.mcap"
    path.write_bytes(data)
    status, err = _bag_info(path)  # an exception here fails the test: never a traceback
    assert status in (0, 2)
    if status == 2:
        lines = err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("error:"), err


def test_bag_info_and_replay_processes_refuse_garbage_with_one_line(tmp_path, small_bag):
    garbage = tmp_path / "garbage.mcap"
    garbage.write_bytes(np.random.default_rng(8).bytes(4096))
    info = subprocess.run(cli_command("bag", "info", str(garbage)), capture_output=True,
                          text=True, timeout=60, cwd=REPO)
    assert info.returncode == 2
    assert _one_line_error(info).startswith("error:")
    truncated = tmp_path / "truncated.mcap"
    truncated.write_bytes(small_bag.read_bytes()[:20])  # inside the header record
    replay = subprocess.run(cli_command("replay", "--ros-args", "-p", f"bag:={truncated}"),
                            capture_output=True, text=True, timeout=60, cwd=REPO)
    assert replay.returncode == 2, replay.stdout + replay.stderr
    assert "error" in _one_line_error(replay)
