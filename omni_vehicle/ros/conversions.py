"""Conversions between ROS messages and numpy arrays: the one module that sees both.

Nodes never read message fields themselves: they call these functions, which validate what
they read (names, lengths, finiteness) and raise :class:`MessageError` with a text naming the
problem, so a callback can log it and carry on. Joints are looked up by name
(:func:`omni_vehicle.interfaces.joint_names`), never by position in the message.

Array conventions (``omni_vehicle.model``; REP 103): twists are ``(v_x, v_y, omega)`` in body
axes, m/s and rad/s; poses are ``(X, Y, theta)`` in the odom (world) frame; per-pod arrays have
shape ``(N,)``, steering joint ``pod<i>_steer`` and wheel joint ``pod<i>_wheel`` at index
``i - 1``.
"""

from __future__ import annotations

import array
import math
import struct
from collections.abc import Mapping, Sequence

import numpy as np
from builtin_interfaces.msg import Time as TimeMsg
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Twist, TwistStamped, WrenchStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from omni_vehicle.interfaces import TRACTION_ROW_FIELDS, joint_names

#: Variance reported on every pose and twist component of ``odom``. The plant publishes the
#: simulator's own state (ground truth of a planar model: z, roll and pitch are identically
#: zero), so the covariance is a small diagonal rather than an estimate of sensor error.
GROUND_TRUTH_VARIANCE = 1e-9

_CDR_LE = b"\x00\x01"  # encapsulation of little-endian plain CDR (what rmw_fastrtps writes)
_TWIST_FIELDS = ("linear.x", "linear.y", "linear.z", "angular.x", "angular.y", "angular.z")
_WRENCH_FIELDS = ("force.x", "force.y", "force.z", "torque.x", "torque.y", "torque.z")


class MessageError(ValueError):
    """A message that cannot be used; the text names the field or joint at fault."""


# --------------------------------------------------------------------------------------------
# time
# --------------------------------------------------------------------------------------------
def stamp_to_ns(stamp: TimeMsg) -> int:
    """``builtin_interfaces/Time`` as integer nanoseconds."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def ns_to_stamp(t_ns: int) -> TimeMsg:
    """Integer nanoseconds (>= 0) as ``builtin_interfaces/Time``."""
    sec, nanosec = divmod(int(t_ns), 1_000_000_000)
    return TimeMsg(sec=sec, nanosec=nanosec)


_TIME = struct.Struct("<iI")


def clock_ns_from_cdr(data: bytes) -> int:
    """The time of a serialized rosgraph_msgs/Clock (``raw=True`` bytes), integer ns.

    Raises
    ------
    MessageError
        The bytes are not a Clock message.
    """
    if len(data) == 4 + _TIME.size and bytes(data[:2]) == _CDR_LE:
        sec, nanosec = _TIME.unpack_from(data, 4)
        return sec * 1_000_000_000 + nanosec
    from rclpy.serialization import deserialize_message
    from rosgraph_msgs.msg import Clock

    try:
        return stamp_to_ns(deserialize_message(bytes(data), Clock).clock)
    except Exception as exc:  # noqa: BLE001 - rclpy raises several types for bad bytes
        raise MessageError(f"not a rosgraph_msgs/Clock ({len(data)} bytes): {exc}") from None


# --------------------------------------------------------------------------------------------
# JointState <-> arrays
# --------------------------------------------------------------------------------------------
def _double_array(values: np.ndarray) -> array.array:
    """Fast conversion for sequence<double> message fields (no per-element checks)."""
    out = array.array("d")
    out.frombytes(np.ascontiguousarray(values, dtype=np.float64).tobytes())
    return out


def joint_order(steer: np.ndarray, wheel: np.ndarray) -> np.ndarray:
    """(N,) steer and (N,) wheel values in joint-name order (pod1_steer, pod1_wheel, ...)."""
    out = np.empty(2 * len(steer))
    out[0::2] = steer
    out[1::2] = wheel
    return out


class JointLayout:
    """Index of the ``pod<i>_steer`` / ``pod<i>_wheel`` joints of N pods in a JointState.

    Producers send the same name order every time, so the lookup of one name list is cached
    and reused until the names change.

    Parameters
    ----------
    n_pods : int
        Number of pods N.
    """

    def __init__(self, n_pods: int):
        self.n_pods = int(n_pods)
        self.names = joint_names(self.n_pods)
        self._steer = [self.names[2 * i] for i in range(self.n_pods)]
        self._wheel = [self.names[2 * i + 1] for i in range(self.n_pods)]
        self._cached_names: tuple[str, ...] | None = None
        self._cached_index: tuple[np.ndarray, np.ndarray] | None = None

    def index(self, names: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
        """Positions of the steering and wheel joints in ``names``, shape (N,) each.

        Raises
        ------
        MessageError
            If a joint is missing or appears twice. Extra joints are allowed (ignored).
        """
        key = tuple(names)
        if key == self._cached_names:
            return self._cached_index
        where: dict[str, int] = {}
        for k, name in enumerate(key):
            if name in where:
                raise MessageError(f"joint {name!r} appears twice in name[]")
            where[name] = k
        missing = [n for n in self.names if n not in where]
        if missing:
            raise MessageError(
                f"missing joint(s) {', '.join(missing)} (got name = {list(key)}; expected "
                f"{', '.join(self.names)})"
            )
        index = (
            np.array([where[n] for n in self._steer], dtype=np.intp),
            np.array([where[n] for n in self._wheel], dtype=np.intp),
        )
        self._cached_names, self._cached_index = key, index
        return index

    def read(
        self, msg: JointState, field: str, *, joints: str = "both", finite: bool = True
    ) -> tuple[np.ndarray | None, np.ndarray | None]:
        """Read ``field`` (``position``, ``velocity`` or ``effort``) of the pod joints.

        Parameters
        ----------
        msg : sensor_msgs.msg.JointState
        field : str
            Which array of the message to read.
        joints : {"both", "steer", "wheel"}
            Which joints must be present and finite; the others are returned as ``None``.
        finite : bool
            If true, non-finite values of the requested joints are an error.

        Returns
        -------
        steer, wheel : ndarray (N,) or None
            Values of ``pod<i>_steer`` and ``pod<i>_wheel``.

        Raises
        ------
        MessageError
            Wrong names, a length that does not match ``name``, or NaN/inf values.
        """
        values = getattr(msg, field)
        if len(values) != len(msg.name):
            raise MessageError(
                f"{field}[] has {len(values)} entries but name[] has {len(msg.name)}"
            )
        steer_ix, wheel_ix = self.index(msg.name)
        data = np.asarray(values, dtype=np.float64)
        steer = data[steer_ix] if joints in ("both", "steer") else None
        wheel = data[wheel_ix] if joints in ("both", "wheel") else None
        if finite:
            for label, arr in (("steer", steer), ("wheel", wheel)):
                if arr is not None and not np.all(np.isfinite(arr)):
                    bad = int(np.flatnonzero(~np.isfinite(arr))[0])
                    name = self._steer[bad] if label == "steer" else self._wheel[bad]
                    raise MessageError(f"{field} of joint {name} is {arr[bad]}")
        return steer, wheel

    def message(
        self,
        stamp: TimeMsg,
        position: tuple[np.ndarray, np.ndarray] | None = None,
        velocity: tuple[np.ndarray, np.ndarray] | None = None,
        effort: tuple[np.ndarray, np.ndarray] | None = None,
        msg: JointState | None = None,
    ) -> JointState:
        """A JointState with all pod joints in ``joint_names`` order.

        Each of ``position``, ``velocity``, ``effort`` is ``(steer (N,), wheel (N,))`` or
        ``None`` (field left empty). ``msg`` may be a message to fill again (saves allocation).
        """
        if msg is None:
            msg = JointState()
            msg.name = list(self.names)
        msg.header.stamp = stamp
        for field, pair in (("position", position), ("velocity", velocity), ("effort", effort)):
            if pair is None:
                setattr(msg, field, array.array("d"))
                continue
            setattr(msg, field, _double_array(joint_order(*pair)))
        return msg


# --------------------------------------------------------------------------------------------
# Twist, TwistStamped, WrenchStamped
# --------------------------------------------------------------------------------------------
def _nonfinite(values: Sequence[float], labels: Sequence[str]) -> list[str]:
    return [
        f"{label} = {v}" for v, label in zip(values, labels, strict=True) if not math.isfinite(v)
    ]


def twist_to_array(msg: Twist | TwistStamped) -> np.ndarray:
    """Planar body twist ``(v_x, v_y, omega)`` of a Twist or TwistStamped, shape (3,).

    ``linear.z``, ``angular.x`` and ``angular.y`` are ignored (the vehicle is planar) but must
    be finite like the rest: a NaN anywhere means the sender is broken.

    Raises
    ------
    MessageError
        Naming every non-finite field.
    """
    t = msg.twist if isinstance(msg, TwistStamped) else msg
    return _planar_twist((t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y,
                          t.angular.z))


def _planar_twist(values: Sequence[float]) -> np.ndarray:
    """(v_x, v_y, omega) of the six Twist components, all of which must be finite."""
    if not all(map(math.isfinite, values)):
        raise MessageError("non-finite field(s): " + ", ".join(_nonfinite(values, _TWIST_FIELDS)))
    return np.array([values[0], values[1], values[5]], dtype=np.float64)


_TWIST6 = struct.Struct("<6d")


def twist_from_cdr(data: bytes) -> np.ndarray:
    """:func:`twist_to_array` of a serialized geometry_msgs/Twist (``raw=True`` bytes).

    A Twist is six doubles after the 4-byte CDR encapsulation header; reading them directly
    skips building three Python message objects per message, which is most of the cost of a
    1 kHz ``cmd_vel``. Any other encapsulation falls back to ``deserialize_message``.

    Raises
    ------
    MessageError
        Not a Twist, or a non-finite field (named).
    """
    if len(data) == 4 + _TWIST6.size and bytes(data[:2]) == _CDR_LE:
        return _planar_twist(_TWIST6.unpack_from(data, 4))
    from rclpy.serialization import deserialize_message

    try:
        msg = deserialize_message(bytes(data), Twist)
    except Exception as exc:  # noqa: BLE001 - rclpy raises several types for bad bytes
        raise MessageError(f"not a geometry_msgs/Twist ({len(data)} bytes): {exc}") from None
    return twist_to_array(msg)


def array_to_twist(twist_body: np.ndarray, out: Twist | None = None) -> Twist:
    """``(v_x, v_y, omega)`` as a Twist (other components zero)."""
    msg = Twist() if out is None else out
    msg.linear.x = float(twist_body[0])
    msg.linear.y = float(twist_body[1])
    msg.angular.z = float(twist_body[2])
    return msg


def array_to_twist_stamped(twist_body: np.ndarray, stamp: TimeMsg, frame_id: str) -> TwistStamped:
    """``(v_x, v_y, omega)`` as a TwistStamped in ``frame_id``."""
    msg = TwistStamped()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    array_to_twist(twist_body, msg.twist)
    return msg


def wrench_to_array(msg: WrenchStamped) -> tuple[np.ndarray, str]:
    """Planar wrench ``(F_x, F_y, M_z)`` at O (N, N, N m) and the ``header.frame_id``.

    Raises
    ------
    MessageError
        Naming every non-finite field.
    """
    w = msg.wrench
    values = (w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z)
    bad = _nonfinite(values, _WRENCH_FIELDS)
    if bad:
        raise MessageError("non-finite field(s): " + ", ".join(bad))
    return np.array([w.force.x, w.force.y, w.torque.z], dtype=np.float64), msg.header.frame_id


def array_to_wrench_stamped(
    wrench: Sequence[float], stamp: TimeMsg, frame_id: str
) -> WrenchStamped:
    """``(F_x, F_y, M_z)`` as a WrenchStamped in ``frame_id``."""
    msg = WrenchStamped()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.wrench.force.x = float(wrench[0])
    msg.wrench.force.y = float(wrench[1])
    msg.wrench.torque.z = float(wrench[2])
    return msg


# --------------------------------------------------------------------------------------------
# Odometry
# --------------------------------------------------------------------------------------------
def _diag6(variance: float) -> array.array:
    cov = np.zeros((6, 6))
    np.fill_diagonal(cov, variance)
    return _double_array(cov.ravel())


_GROUND_TRUTH_COV = _diag6(GROUND_TRUTH_VARIANCE)


def odometry_msg(
    stamp: TimeMsg,
    frame_id: str,
    child_frame_id: str,
    pose_world: Sequence[float],
    twist_body: Sequence[float],
    msg: Odometry | None = None,
) -> Odometry:
    """Odometry of a planar pose and body twist (REP 105: pose in ``frame_id``, twist in child).

    Parameters
    ----------
    pose_world : (3,)
        ``(X, Y, theta)`` of the body origin O in ``frame_id``, m and rad.
    twist_body : (3,)
        ``(v_x, v_y, omega)`` in ``child_frame_id`` axes, m/s and rad/s.

    The covariance of pose and twist is :data:`GROUND_TRUTH_VARIANCE` on the diagonal.
    """
    if msg is None:
        msg = Odometry()
        msg.pose.covariance = _GROUND_TRUTH_COV
        msg.twist.covariance = _GROUND_TRUTH_COV
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.child_frame_id = child_frame_id
    blocks = odometry_blocks(pose_world, twist_body)
    _set_pose(msg, blocks["pose"])
    _set_twist(msg, blocks["twist"])
    return msg


def _yaw(qx: float, qy: float, qz: float, qw: float) -> float:
    """Rotation about z of a unit quaternion, rad."""
    return math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))


def odometry_to_arrays(msg: Odometry) -> tuple[np.ndarray, np.ndarray]:
    """``(pose_world (3,), twist_body (3,))`` of an Odometry (yaw from the quaternion)."""
    q = msg.pose.pose.orientation
    yaw = _yaw(q.x, q.y, q.z, q.w)
    p = msg.pose.pose.position
    t = msg.twist.twist
    return (
        np.array([p.x, p.y, yaw], dtype=np.float64),
        np.array([t.linear.x, t.linear.y, t.angular.z], dtype=np.float64),
    )


_UINT32 = struct.Struct("<I")
_POSE7 = struct.Struct("<7d")


def odometry_pose_from_cdr(data: bytes) -> tuple[float, float, float]:
    """``(X, Y, theta)`` of a serialized nav_msgs/Odometry (a ``raw=True`` subscription's bytes).

    Reads the pose straight from the CDR bytes: header stamp, the two frame id strings, then
    position and orientation (doubles aligned to 8 from the start of the body), about a
    microsecond where deserializing the whole message into Python objects (two 36-element
    covariances, nested messages) costs tens. Any other encapsulation, or bytes too short for
    what they announce, falls back to ``rclpy.serialization.deserialize_message``.

    Raises
    ------
    MessageError
        The bytes are not an Odometry message.
    """
    if bytes(data[:2]) == _CDR_LE:
        body = memoryview(data)[4:]
        try:
            pos = 8  # header.stamp: int32 sec, uint32 nanosec
            for _ in range(2):  # header.frame_id, child_frame_id: uint32 length (with NUL), chars
                pos += -pos % 4
                (length,) = _UINT32.unpack_from(body, pos)
                pos += 4 + length
            pos += -pos % 8
            x, y, _z, qx, qy, qz, qw = _POSE7.unpack_from(body, pos)
        except struct.error:
            pass  # truncated or another layout: let the full deserializer decide
        else:
            return x, y, _yaw(qx, qy, qz, qw)
    from rclpy.serialization import deserialize_message

    try:
        msg = deserialize_message(bytes(data), Odometry)
    except Exception as exc:  # noqa: BLE001 - rclpy raises several types for bad bytes
        raise MessageError(f"not a nav_msgs/Odometry message ({len(data)} bytes): {exc}") from None
    pose, _ = odometry_to_arrays(msg)
    return float(pose[0]), float(pose[1]), float(pose[2])


# --------------------------------------------------------------------------------------------
# Serialized messages of a fixed shape (raw publishing)
# --------------------------------------------------------------------------------------------
_STAMP_SENTINEL = (0x12345678, 0x1ABCDEF0)


def _sentinels(count: int, block: int) -> np.ndarray:
    """``count`` doubles no real message holds, distinct from every other block's."""
    return -(np.arange(count, dtype=np.float64) + 1.0 + 1000.0 * block) * 1.2345678e-300


class CdrTemplate:
    """Bytes of one message shape, re-filled per message: publishing without message objects.

    ``Publisher.publish(bytes)`` skips rclpy's conversion of a Python message into C (most of a
    publish's cost, 8-13 us for a JointState or an Odometry here); building those bytes from
    a template costs about a microsecond. The template is the rmw's own serialization of a
    prototype whose variable fields hold sentinel values, so every offset is found, never
    computed from alignment rules; the constructor checks a round trip through
    ``deserialize_message`` and raises ``ValueError`` if anything does not match (callers then
    publish messages instead).

    Parameters
    ----------
    prototype : ROS message
        The constant fields (names, frame ids, covariances) as they must be sent. Its
        ``header.stamp`` is the stamp slot.
    blocks : dict of str to (setter, int)
        Name -> (function writing a sequence of doubles into the prototype, their count): each
        block of doubles must be contiguous in the message (a float64[] field, or consecutive
        float64 fields such as a Point followed by a Quaternion).
    """

    def __init__(self, prototype, blocks: dict):
        from rclpy.serialization import deserialize_message, serialize_message

        self._type = type(prototype)
        prototype.header.stamp = TimeMsg(sec=_STAMP_SENTINEL[0], nanosec=_STAMP_SENTINEL[1])
        for k, (setter, count) in enumerate(blocks.values()):
            setter(prototype, _sentinels(count, k))
        data = serialize_message(prototype)
        self._template = bytes(data)
        self._stamp_offset = self._find(struct.pack("<iI", *_STAMP_SENTINEL), "header.stamp")
        self._blocks = {
            name: (self._find(_sentinels(count, k).tobytes(), name), count)
            for k, (name, (_, count)) in enumerate(blocks.items())
        }
        # Self-check: random values in, the same values out of the rmw's deserializer.
        rng = np.random.default_rng(0)
        values = {name: rng.normal(size=count) for name, (_, count) in self._blocks.items()}
        decoded = deserialize_message(self.encode(1_234_567_890_123, **values), self._type)
        expected = deserialize_message(self._template, self._type)  # the constant fields
        for name, (setter, _) in blocks.items():
            setter(expected, values[name])
        probe = deserialize_message(serialize_message(expected), self._type)
        if stamp_to_ns(decoded.header.stamp) != 1_234_567_890_123 or any(
            getattr(decoded, f) != getattr(probe, f)
            for f in probe.get_fields_and_field_types()
            if f != "header"
        ):
            raise ValueError(f"the {self._type.__name__} template does not round-trip")

    def _find(self, needle: bytes, what: str) -> int:
        offset = self._template.find(needle)
        if offset < 0 or self._template.find(needle, offset + 1) >= 0:
            raise ValueError(f"{what} not found exactly once in the serialized prototype")
        return offset

    def encode(self, stamp_ns: int, **blocks) -> bytes:
        """The serialized message with ``header.stamp`` = ``stamp_ns`` and the given blocks."""
        buf = bytearray(self._template)
        sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
        struct.pack_into("<iI", buf, self._stamp_offset, sec, nanosec)
        for name, values in blocks.items():
            offset, count = self._blocks[name]
            block = np.ascontiguousarray(values, dtype="<f8")
            if block.shape != (count,):
                raise ValueError(f"{name} must have {count} values, got shape {block.shape}")
            buf[offset : offset + 8 * count] = block.tobytes()
        return bytes(buf)


def joint_state_template(names: Sequence[str], fields: Sequence[str]) -> CdrTemplate:
    """A :class:`CdrTemplate` of a JointState with ``names`` and the float64[] ``fields`` filled
    (one value per name, in name order; the other fields empty). Blocks are named by field."""
    proto = JointState()
    proto.name = list(names)

    def setter(field):
        return lambda msg, v: setattr(msg, field, _double_array(np.asarray(v)))

    return CdrTemplate(proto, {f: (setter(f), len(names)) for f in fields})


def odometry_template(frame_id: str, child_frame_id: str) -> CdrTemplate:
    """A :class:`CdrTemplate` of the plant's Odometry: blocks ``pose`` (position x, y, z,
    orientation x, y, z, w) and ``twist`` (linear x, y, z, angular x, y, z); the covariance is
    the ground-truth diagonal of :func:`odometry_msg`. Fill them with :func:`odometry_blocks`."""
    proto = Odometry()
    proto.header.frame_id = frame_id
    proto.child_frame_id = child_frame_id
    proto.pose.covariance = _GROUND_TRUTH_COV
    proto.twist.covariance = _GROUND_TRUTH_COV

    return CdrTemplate(proto, {"pose": (_set_pose, 7), "twist": (_set_twist, 6)})


def _set_pose(msg: Odometry, v: Sequence[float]) -> None:
    """Position x, y, z and orientation x, y, z, w of an Odometry from 7 values."""
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    p.x, p.y, p.z, q.x, q.y, q.z, q.w = (float(x) for x in v)


def _set_twist(msg: Odometry, v: Sequence[float]) -> None:
    """Linear x, y, z and angular x, y, z of an Odometry's twist from 6 values."""
    lin, ang = msg.twist.twist.linear, msg.twist.twist.angular
    lin.x, lin.y, lin.z, ang.x, ang.y, ang.z = (float(x) for x in v)


def odometry_blocks(pose_world: Sequence[float], twist_body: Sequence[float]) -> dict:
    """The ``pose`` and ``twist`` blocks of :func:`odometry_template` (as :func:`odometry_msg`)."""
    half = 0.5 * float(pose_world[2])
    return {
        "pose": (float(pose_world[0]), float(pose_world[1]), 0.0, 0.0, 0.0, math.sin(half),
                 math.cos(half)),
        "twist": (float(twist_body[0]), float(twist_body[1]), 0.0, 0.0, 0.0,
                  float(twist_body[2])),
    }


# --------------------------------------------------------------------------------------------
# traction table <-> Float64MultiArray
# --------------------------------------------------------------------------------------------
def traction_msg(table: np.ndarray, msg: Float64MultiArray | None = None) -> Float64MultiArray:
    """Per-pod traction numbers as a Float64MultiArray, dims ``[pod, field]``.

    Parameters
    ----------
    table : ndarray (N, len(TRACTION_ROW_FIELDS))
        Row i = pod i + 1, columns in :data:`omni_vehicle.interfaces.TRACTION_ROW_FIELDS` order.
        ``layout.dim[0]`` is labelled ``pod`` (size N, stride N * F), ``layout.dim[1]``
        ``field`` (size F, stride F); ``data[i * F + j]`` is field j of pod i + 1.
    """
    n, f = table.shape
    if f != len(TRACTION_ROW_FIELDS):
        raise ValueError(f"table must have {len(TRACTION_ROW_FIELDS)} columns, got {f}")
    if msg is None or len(msg.layout.dim) != 2 or msg.layout.dim[0].size != n:
        msg = Float64MultiArray()
        msg.layout.dim = [
            MultiArrayDimension(label="pod", size=n, stride=n * f),
            MultiArrayDimension(label="field", size=f, stride=f),
        ]
        msg.layout.data_offset = 0
    msg.data = _double_array(table.ravel())
    return msg


def traction_from_msg(msg: Float64MultiArray) -> np.ndarray:
    """Inverse of :func:`traction_msg`: the (N, F) table, checking the labelled layout."""
    dims = msg.layout.dim
    if len(dims) != 2 or dims[0].label != "pod" or dims[1].label != "field":
        raise MessageError("traction layout must have dims labelled [pod, field]")
    n, f = dims[0].size, dims[1].size
    if f != len(TRACTION_ROW_FIELDS) or len(msg.data) != msg.layout.data_offset + n * f:
        raise MessageError(f"traction data has {len(msg.data)} values for {n} x {f} layout")
    data = np.asarray(msg.data, dtype=np.float64)[msg.layout.data_offset :]
    return data.reshape(n, f)


# --------------------------------------------------------------------------------------------
# diagnostics
# --------------------------------------------------------------------------------------------
#: Diagnostic levels as ints (the message constants are one-byte ``bytes``).
OK, WARN, ERROR, STALE = 0, 1, 2, 3
LEVEL_NAMES = {OK: "OK", WARN: "WARN", ERROR: "ERROR", STALE: "STALE"}


def _format_value(value: object) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float | np.floating):
        return f"{float(value):.6g}"
    return str(value)


def diagnostic_status(
    name: str,
    level: int | bytes,
    message: str,
    values: Mapping[str, object],
    hardware_id: str = "",
) -> DiagnosticStatus:
    """A DiagnosticStatus whose KeyValues are ``values`` (floats with 6 significant digits)."""
    status = DiagnosticStatus()
    status.level = level if isinstance(level, bytes) else bytes([int(level)])
    status.name = name
    status.message = message
    status.hardware_id = hardware_id
    status.values = [KeyValue(key=k, value=_format_value(v)) for k, v in values.items()]
    return status


def diagnostic_array(stamp: TimeMsg, statuses: Sequence[DiagnosticStatus]) -> DiagnosticArray:
    """A DiagnosticArray of ``statuses`` stamped ``stamp``."""
    msg = DiagnosticArray()
    msg.header.stamp = stamp
    msg.status = list(statuses)
    return msg


def status_values(status: DiagnosticStatus) -> dict[str, str]:
    """The KeyValues of a status as a dict (for consumers and tests)."""
    return {kv.key: kv.value for kv in status.values}


def status_level(status: DiagnosticStatus) -> int:
    """The level of a status as an int (the message field is a one-byte ``bytes``)."""
    level = status.level
    return level[0] if isinstance(level, bytes) else int(level)
