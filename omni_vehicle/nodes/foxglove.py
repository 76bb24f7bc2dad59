"""Foxglove bridge node: the suite's topics, frame transforms and the scene over WebSocket.

A Foxglove WebSocket server on the Foxglove SDK (``foxglove-sdk``; subprotocol
``foxglove.sdk.v1``, the messages of ``foxglove.websocket.v1`` that foxglove_bridge speaks), so
the Foxglove app connects to ``ws://localhost:8765`` without a ROS install. It bridges

- every topic in ``topics`` (default: the suite's, plus ``markers`` and ``robot_description``)
  as raw CDR with its ``ros2msg`` schema, the text our bags store
  (:func:`omni_vehicle.bag.schema.schema_text`); the ROS topic is subscribed only while a client
  subscribes to its channel (checked every 0.2 s), so an unwatched bridge costs the plant nothing;
- ``/tf`` as ``foxglove.FrameTransforms``: odom -> base_link -> pod<i> -> wheel<i> (and
  base_link -> chassis), from the latest ``odom`` and ``joint_states`` at ``tf_rate_hz``, the
  frames of the URDF;
- ``/scene`` as ``foxglove.SceneUpdate``: the marker scene of :mod:`omni_vehicle.viz.scene` from
  ``odom``, ``joint_states``, ``traction`` and ``cmd_vel`` at ``scene_rate_hz``.

Security: it binds ``host`` (127.0.0.1 by default; another address gets a WARN, since anyone who
reaches the port sees the data). Clients can neither publish, call services nor set
parameters, unless ``allow_teleop:=true``: then the server advertises ``clientPublish`` and
accepts exactly one kind of client channel, topic ``cmd_vel`` with schema
``geometry_msgs/msg/Twist`` (CDR or JSON), as Foxglove's Teleop panel sends it. Commands are
rate-limited to ``teleop_max_rate_hz``; non-finite commands are rejected by the kinematics
node's own parser (:func:`omni_vehicle.ros.conversions.twist_from_cdr`), and so are commands
whose steady-state wheel speed exceeds a wheel motor's limit (the vehicle file's, the limit the
kinematics node enforces by default). Every refusal is counted by reason
(:attr:`FoxgloveBridge.rejected`) and logged with a throttle; a bad frame never stops the
bridge.
"""

from __future__ import annotations

import dataclasses
import json
import math
import threading
import time

import numpy as np
from rclpy.node import Node
from rclpy.qos import QoSProfile

from omni_vehicle.bag.schema import canonical_type_name, schema_text
from omni_vehicle.interfaces import SUITE_TOPICS, TRACTION_ROW_FIELDS, joint_names
from omni_vehicle.ros.conversions import MessageError, odometry_pose_from_cdr, twist_from_cdr
from omni_vehicle.ros.diagnostics import ThrottledWarnings
from omni_vehicle.ros.params import ConfigError, declare_config, load_node_vehicle, ros_param
from omni_vehicle.ros.runner import run_node
from omni_vehicle.ros.viz import LATCHED_QOS
from omni_vehicle.viz.frames import static_transforms, vehicle_transforms
from omni_vehicle.viz.scene import CommandedPath, scene_markers

#: Topics bridged by default, with their types (relative names resolve in the node's namespace).
DEFAULT_TOPICS: dict[str, str] = {
    "cmd_vel": "geometry_msgs/msg/Twist",
    "cmd_vel_limited": "geometry_msgs/msg/Twist",
    "pod_setpoints": "sensor_msgs/msg/JointState",
    "joint_states": "sensor_msgs/msg/JointState",
    "odom": "nav_msgs/msg/Odometry",
    "wheel_odom": "nav_msgs/msg/Odometry",
    "traction": "std_msgs/msg/Float64MultiArray",
    "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
    "/clock": "rosgraph_msgs/msg/Clock",
    "markers": "visualization_msgs/msg/MarkerArray",
    "robot_description": "std_msgs/msg/String",
}
assert set(SUITE_TOPICS) <= set(DEFAULT_TOPICS)

TELEOP_TOPIC = "cmd_vel"
TELEOP_SCHEMAS = ("geometry_msgs/msg/Twist", "geometry_msgs/Twist")
#: What the frames and the scene are drawn from (subscribed while /tf or /scene is).
_DRAWN_FROM = {
    "odom": "nav_msgs/msg/Odometry",
    "joint_states": "sensor_msgs/msg/JointState",
    "traction": "std_msgs/msg/Float64MultiArray",
    "cmd_vel": "geometry_msgs/msg/Twist",
}
_UTIL = TRACTION_ROW_FIELDS.index("traction_utilization")
_ROLL = TRACTION_ROW_FIELDS.index("lambda_roll_N")
_LAT = TRACTION_ROW_FIELDS.index("lambda_lat_N")


@dataclasses.dataclass(frozen=True)
class FoxgloveConfig:
    """Parameters of the Foxglove bridge (one ROS parameter per field)."""

    host: str = ros_param(
        "127.0.0.1",
        "Address the WebSocket server binds. Anything but loopback exposes the vehicle's data "
        "(and with allow_teleop its cmd_vel) to the network: a WARN says so.",
    )
    port: int = ros_param(8765, "TCP port (0 = any free port, logged).", low=0, high=65535)
    allow_teleop: bool = ros_param(
        False,
        "Let clients publish cmd_vel (geometry_msgs/Twist, e.g. Foxglove's Teleop panel) and "
        "nothing else. Off: clients cannot publish, call services or set parameters.",
    )
    teleop_max_rate_hz: float = ros_param(
        50.0,
        "Most client cmd_vel messages forwarded per second; faster ones are dropped and "
        "counted (a stuck key cannot flood the controller).",
        unit="Hz",
        low=0.1,
        high=1000.0,
    )
    scene_rate_hz: float = ros_param(
        10.0,
        "Rate of the /scene SceneUpdate (wall time), built only while a client subscribes.",
        unit="Hz",
        low=0.1,
        high=100.0,
    )
    tf_rate_hz: float = ros_param(
        30.0,
        "Rate of the /tf FrameTransforms (wall time), from the latest odom and joint_states, "
        "built only while a client subscribes; Foxglove interpolates between them.",
        unit="Hz",
        low=0.1,
        high=1000.0,
    )
    vehicle_file: str = ros_param(
        "",
        "Vehicle YAML drawn in the scene and frames; '' = the shipped navy_vehicle.yaml. Must "
        "be the plant's, or the wheels are drawn in the wrong places.",
    )
    odom_frame_id: str = ros_param("odom", "World frame (the plant's odom_frame_id).")
    base_frame_id: str = ros_param("base_link", "Body frame (the plant's base_frame_id).")

    def __post_init__(self):
        if not self.host:
            raise ValueError("host must be an address to bind, got ''")
        for name in ("teleop_max_rate_hz", "scene_rate_hz", "tf_rate_hz"):
            value = getattr(self, name)
            if not math.isfinite(value) or value <= 0.0:
                raise ValueError(f"{name} must be > 0, got {value!r}")


def is_loopback(host: str) -> bool:
    """Whether ``host`` is a loopback address or ``localhost``."""
    import ipaddress

    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def steady_wheel_speed_radps(vehicle, twist_body) -> np.ndarray:
    """Wheel rate of each pod once its caster has aligned with the commanded twist, rad/s (N,):
    the speed of the steering axis over the wheel radius (the caster trails behind it)."""
    vx, vy, w = (float(v) for v in twist_body)
    out = np.empty(vehicle.n_pods)
    for i, pod in enumerate(vehicle.pods):
        sx, sy = pod.position_m
        out[i] = math.hypot(vx - w * sy, vy + w * sx) / pod.wheel_radius_m
    return out


def twist_from_json(data: bytes) -> np.ndarray:
    """(v_x, v_y, omega) of a JSON ``{"linear": {...}, "angular": {...}}`` Twist.

    Raises
    ------
    MessageError
        Not such an object, or a non-finite / non-numeric component.
    """
    try:
        msg = json.loads(bytes(data).decode("utf-8"))
        lin, ang = msg.get("linear", {}), msg.get("angular", {})
        values = [float(lin.get(k, 0.0)) for k in "xyz"] + [float(ang.get(k, 0.0)) for k in "xyz"]
    except (ValueError, TypeError, AttributeError, UnicodeDecodeError) as exc:
        raise MessageError(f"not a JSON geometry_msgs/Twist: {exc}") from None
    if not all(math.isfinite(v) for v in values):
        raise MessageError("non-finite field(s) in a JSON Twist")
    return np.array([values[0], values[1], values[5]])


class _Listener:
    """The SDK's server callbacks (they run on the SDK's threads: only counters and a publish)."""

    def __init__(self, bridge: FoxgloveBridge):
        self._bridge = bridge

    def on_subscribe(self, client, channel) -> None:
        self._bridge._on_client_subscription(channel.topic, +1)

    def on_unsubscribe(self, client, channel) -> None:
        self._bridge._on_client_subscription(channel.topic, -1)

    def on_client_advertise(self, client, channel) -> None:
        self._bridge._on_client_advertise(client.id, channel)

    def on_client_unadvertise(self, client, client_channel_id: int) -> None:
        self._bridge._client_channels.pop((client.id, client_channel_id), None)

    def on_message_data(self, client, client_channel_id: int, data: bytes) -> None:
        self._bridge._on_client_message(client.id, client_channel_id, data)


class FoxgloveBridge(Node):
    """The Foxglove WebSocket bridge as a ROS node (see the module docstring).

    Parameters
    ----------
    node_name : str
        Node name (default ``foxglove``).
    topics : dict, optional
        ``{topic: type}`` to bridge instead of :data:`DEFAULT_TOPICS` (Python use).
    **kwargs
        Passed to :class:`rclpy.node.Node`.
    """

    def __init__(self, node_name: str = "foxglove", topics: dict[str, str] | None = None,
                 **kwargs):
        super().__init__(node_name, **kwargs)
        try:
            self._setup(dict(DEFAULT_TOPICS if topics is None else topics))
        except ConfigError:
            self.destroy_node()
            raise

    def _setup(self, topics: dict[str, str]) -> None:
        import foxglove
        from foxglove.channels import FrameTransformsChannel, SceneUpdateChannel
        from foxglove.websocket import Capability

        cfg = declare_config(self, FoxgloveConfig)
        self._config = cfg
        self._vehicle = load_node_vehicle(self, cfg.vehicle_file)
        self._warnings = ThrottledWarnings(self.get_logger())
        self._lock = threading.Lock()
        self._rejected: dict[str, int] = {}
        self._forwarded = 0
        self._client_channels: dict[tuple[int, int], str] = {}  # -> encoding, accepted only
        self._subscribed: dict[str, int] = {}
        self._last_teleop_s = -math.inf
        self._joint_index = None
        self._pose = None
        self._joints = None  # (beta, phi)
        self._joints_raw = None  # latest joint_states bytes not decoded yet
        self._traction = None
        self._traction_raw = None
        self._path = CommandedPath()

        self._fox_context = foxglove.Context()
        self._channels = {}
        from omni_vehicle.nodes.recorder import import_message_type

        # ROS subscriptions exist only while something needs them (see _reconcile): a bridge
        # nobody watches must not make the plant build odom, traction or markers.
        self._sources: dict[str, tuple] = {}  # topic -> (class, qos)
        self._ros_subs: dict[str, object] = {}
        self._by_name: dict[str, str] = {}  # resolved channel topic -> topic
        for topic, msgtype in topics.items():
            cls = import_message_type(msgtype)
            if cls is None:
                self.get_logger().warning(f"not bridging {topic}: type {msgtype} not installed")
                continue
            name = self.resolve_topic_name(topic)
            schema = foxglove.Schema(name=canonical_type_name(msgtype), encoding="ros2msg",
                                     data=schema_text(msgtype).encode())
            self._channels[topic] = foxglove.Channel(name, schema=schema, message_encoding="cdr",
                                                     context=self._fox_context)
            self._by_name[name] = topic
            qos = LATCHED_QOS if topic == "robot_description" else QoSProfile(depth=10)
            self._sources[topic] = (cls, qos)
        self._tf_channel = FrameTransformsChannel("/tf", context=self._fox_context)
        self._scene_channel = SceneUpdateChannel("/scene", context=self._fox_context)
        self._static = static_transforms(self._vehicle, cfg.base_frame_id)
        for topic, cls_name in _DRAWN_FROM.items():
            if topic not in self._sources:  # still needed for the frames and the scene
                self._sources[topic] = (import_message_type(cls_name), QoSProfile(depth=10))

        self._teleop_pub = None
        capabilities = []
        if cfg.allow_teleop:
            from geometry_msgs.msg import Twist

            self._teleop_pub = self.create_publisher(Twist, TELEOP_TOPIC, 10)
            capabilities.append(Capability.ClientPublish)
        if not is_loopback(cfg.host):
            self.get_logger().warning(
                f"binding {cfg.host}: every host that reaches port {cfg.port} sees the vehicle's "
                "data" + (" and can drive it (allow_teleop)" if cfg.allow_teleop else "")
                + "; use host 127.0.0.1 and an SSH tunnel unless the network is trusted"
            )
        try:
            self._server = foxglove.start_server(
                name="omni_vehicle",
                host=cfg.host,
                port=cfg.port,
                capabilities=capabilities,
                server_listener=_Listener(self),
                supported_encodings=["cdr", "json"] if cfg.allow_teleop else None,
                context=self._fox_context,
            )
        except Exception as exc:  # noqa: BLE001 - the SDK raises RuntimeError and others
            raise ConfigError(f"cannot start the WebSocket server on {cfg.host}:{cfg.port}: "
                              f"{exc} (is the port in use? set port)") from None
        self.create_timer(1.0 / cfg.scene_rate_hz, self._on_scene_timer)
        self.create_timer(0.2, self._reconcile)
        self.create_timer(1.0 / cfg.tf_rate_hz, self._publish_tf)
        self.get_logger().info(
            f"Foxglove WebSocket server on ws://{cfg.host}:{self._server.port} "
            f"({len(self._channels)} topics, /tf, /scene; teleop "
            + ("on: cmd_vel only" if cfg.allow_teleop else "off") + ")"
        )

    # ------------------------------------------------------------------------------ props
    @property
    def port(self) -> int:
        """The port the server listens on."""
        return self._server.port

    @property
    def rejected(self) -> dict[str, int]:
        """Refused client messages by reason (``malformed``, ``non_finite``, ``out_of_limits``,
        ``rate_limited``, ``channel``: not the accepted cmd_vel channel)."""
        with self._lock:
            return dict(self._rejected)

    @property
    def forwarded_commands(self) -> int:
        """Client cmd_vel messages published."""
        return self._forwarded

    def destroy_node(self):
        server = getattr(self, "_server", None)
        if server is not None:
            server.stop()
            self._server = None
        return super().destroy_node()

    @property
    def ros_subscriptions(self) -> set[str]:
        """Topics the bridge subscribes to in ROS right now."""
        return set(self._ros_subs)

    # ------------------------------------------------------------------------------ ROS side
    def _needed(self) -> set[str]:
        with self._lock:
            wanted = {t for t, n in self._subscribed.items() if n > 0}
        needed = {self._by_name[t] for t in wanted if t in self._by_name}
        if self._tf_channel.has_sinks() or self._scene_channel.has_sinks():
            needed |= {"odom", "joint_states"}
        if self._scene_channel.has_sinks():
            needed |= {"traction", "cmd_vel"}
        return needed & set(self._sources)

    def _reconcile(self) -> None:
        """Subscribe the topics a client (or the frames and scene) needs; drop the others."""
        needed = self._needed()
        for topic in needed - set(self._ros_subs):
            cls, qos = self._sources[topic]
            self._ros_subs[topic] = self.create_subscription(
                cls, topic, self._forwarder(topic, self._channels.get(topic)), qos, raw=True)
        for topic in set(self._ros_subs) - needed:
            self.destroy_subscription(self._ros_subs.pop(topic))

    def _forwarder(self, topic: str, channel):
        keep = topic in ("odom", "joint_states", "traction", "cmd_vel")
        # The node clock costs microseconds a call; off sim time it is the system clock.
        sim_time = self.get_parameter("use_sim_time").value
        clock = self.get_clock()

        def forward(data: bytes) -> None:
            if channel is not None and channel.has_sinks():
                now = clock.now().nanoseconds if sim_time else time.time_ns()
                channel.log(bytes(data), log_time=now)
            if keep:
                self._keep(topic, data)

        return forward

    def _keep(self, topic: str, data: bytes) -> None:
        try:
            if topic == "odom":
                self._pose = odometry_pose_from_cdr(data)
            elif topic == "cmd_vel":
                if self._pose is not None:
                    self._path.add(self.get_clock().now().nanoseconds * 1e-9,
                                   twist_from_cdr(data), self._pose)
            elif topic == "joint_states":
                self._joints_raw = data  # decoded only when frames or the scene are built
            elif topic == "traction":
                self._traction_raw = data
        except (MessageError, ValueError, TypeError) as exc:
            self._warnings.warn(topic, f"{topic} not drawn: {exc}")

    def _latest_joints(self):
        """(beta, phi) of the latest joint_states, decoded once per message; None if none."""
        data = self._joints_raw
        if data is not None:
            from rclpy.serialization import deserialize_message
            from sensor_msgs.msg import JointState

            self._joints_raw = None
            try:
                self._joints = self._read_joints(deserialize_message(bytes(data), JointState))
            except (MessageError, ValueError, TypeError) as exc:
                self._warnings.warn("joint_states", f"joint_states not drawn: {exc}")
        return self._joints

    def _latest_traction(self):
        data = self._traction_raw
        if data is not None:
            from rclpy.serialization import deserialize_message
            from std_msgs.msg import Float64MultiArray

            from omni_vehicle.ros.conversions import traction_from_msg

            self._traction_raw = None
            try:
                self._traction = traction_from_msg(deserialize_message(bytes(data),
                                                                       Float64MultiArray))
            except (MessageError, ValueError, TypeError) as exc:
                self._warnings.warn("traction", f"traction not drawn: {exc}")
        return self._traction

    def _read_joints(self, msg):
        n = self._vehicle.n_pods
        names = list(msg.name)
        if self._joint_index is None or self._joint_index[0] != names:
            try:
                index = [names.index(j) for j in joint_names(n)]
            except ValueError:
                raise MessageError(f"joint_states lacks the joints of {n} pods") from None
            self._joint_index = (names, np.array(index))
        pos = np.asarray(msg.position, dtype=float)[self._joint_index[1]]
        return pos[0::2], pos[1::2]

    def _publish_tf(self) -> None:
        if self._pose is None or not self._tf_channel.has_sinks():
            return
        joints = self._latest_joints()
        if joints is None:
            return
        from foxglove.messages import FrameTransform, FrameTransforms, Quaternion, Vector3

        tfs = self._static + vehicle_transforms(
            self._vehicle, self._pose, *joints, odom_frame=self._config.odom_frame_id,
            base_frame=self._config.base_frame_id)
        self._tf_channel.log(FrameTransforms(transforms=[
            FrameTransform(parent_frame_id=t.parent, child_frame_id=t.child,
                           translation=Vector3(x=t.translation[0], y=t.translation[1],
                                               z=t.translation[2]),
                           rotation=Quaternion(x=t.rotation[0], y=t.rotation[1], z=t.rotation[2],
                                               w=t.rotation[3]))
            for t in tfs
        ]))

    def _on_scene_timer(self) -> None:
        if self._pose is None or not self._scene_channel.has_sinks():
            return
        joints = self._latest_joints()
        if joints is None:
            return
        n = self._vehicle.n_pods
        table = self._latest_traction()
        if table is None or table.shape[0] != n:
            table = np.zeros((n, len(TRACTION_ROW_FIELDS)))
        sliding = None  # rows of older plants (and bags) have no sliding column
        if "sliding" in TRACTION_ROW_FIELDS and table.shape[1] == len(TRACTION_ROW_FIELDS):
            sliding = table[:, TRACTION_ROW_FIELDS.index("sliding")] > 0.5
        markers = scene_markers(
            self._vehicle, self._pose, joints[0], table[:, _ROLL], table[:, _LAT],
            table[:, _UTIL], sliding=sliding,
            path_xy=self._path.points(self.get_clock().now().nanoseconds * 1e-9))
        self._scene_channel.log(scene_update(markers, self._config.odom_frame_id))

    # ------------------------------------------------------------------------------ clients
    def _on_client_subscription(self, topic: str, delta: int) -> None:
        with self._lock:
            self._subscribed[topic] = self._subscribed.get(topic, 0) + delta

    def _reject(self, reason: str, text: str) -> None:
        with self._lock:
            self._rejected[reason] = self._rejected.get(reason, 0) + 1
        self._warnings.warn(f"teleop_{reason}", f"client message refused: {text}")

    def _on_client_advertise(self, client_id: int, channel) -> None:
        topic = channel.topic.lstrip("/")
        if topic != TELEOP_TOPIC or channel.schema_name not in TELEOP_SCHEMAS or (
            channel.encoding not in ("cdr", "json")
        ):
            self._reject("channel", f"client channel {channel.topic!r} ({channel.schema_name}, "
                         f"{channel.encoding}): only cmd_vel geometry_msgs/msg/Twist is accepted")
            return
        self._client_channels[(client_id, channel.id)] = channel.encoding

    def _on_client_message(self, client_id: int, channel_id: int, data: bytes) -> None:
        encoding = self._client_channels.get((client_id, channel_id))
        if encoding is None or self._teleop_pub is None:
            self._reject("channel", f"data on client channel {channel_id}, not an accepted cmd_vel")
            return
        try:
            twist = twist_from_json(data) if encoding == "json" else twist_from_cdr(data)
        except MessageError as exc:
            reason = "non_finite" if "non-finite" in str(exc) else "malformed"
            self._reject(reason, str(exc))
            return
        except Exception as exc:  # noqa: BLE001 - never let a client's bytes stop the bridge
            self._reject("malformed", f"undecodable cmd_vel ({exc})")
            return
        speeds = steady_wheel_speed_radps(self._vehicle, twist)
        limits = np.array([p.wheel_motor.speed_radps for p in self._vehicle.pods])
        if np.any(speeds > limits):
            self._reject("out_of_limits", f"cmd_vel {twist.tolist()} needs wheel speeds up to "
                         f"{speeds.max():.2f} rad/s, above the motor limit {limits.min():g}")
            return
        now = time.monotonic()
        with self._lock:
            if now - self._last_teleop_s < 1.0 / self._config.teleop_max_rate_hz:
                self._rejected["rate_limited"] = self._rejected.get("rate_limited", 0) + 1
                return
            self._last_teleop_s = now
            self._forwarded += 1
        from geometry_msgs.msg import Twist

        msg = Twist()
        msg.linear.x, msg.linear.y, msg.angular.z = (float(v) for v in twist)
        self._teleop_pub.publish(msg)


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
                points=[Point3(x=p[0], y=p[1], z=p[2]) for p in m.points])]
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


def main(args: list[str] | None = None) -> int:
    """Run the Foxglove bridge (``args``: full argv, program name first)."""
    return run_node(FoxgloveBridge, args)
