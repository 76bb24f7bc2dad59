"""The latest messages the bridge draws ``/tf`` and ``/scene`` from, decoded only when drawn.

The raw subscriptions of ``odom``, ``joint_states`` and ``traction`` arrive at the plant's
100 Hz; ``/tf`` is drawn at ``tf_rate_hz`` and ``/scene`` at ``scene_rate_hz``. A message is
therefore only kept as bytes when it arrives (:meth:`LatestMessages.keep`, one dict store) and
decoded when something is drawn from it, at most once per message: the pose straight from the
CDR bytes (:func:`omni_vehicle.ros._cdr.odometry_pose_from_cdr`), the joint angles too
(:func:`omni_vehicle.ros._cdr.joint_positions_from_cdr`), the traction table through rclpy's
deserializer (10 Hz). A message that does not decode leaves the previous value in place and is
reported to ``on_error`` (the bridge logs it with a throttle).

No rclpy graph: rclpy's serialization is imported only to decode, and the class is tested alone.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from omni_vehicle.interfaces import joint_names
from omni_vehicle.ros._cdr import joint_positions_from_cdr, odometry_pose_from_cdr
from omni_vehicle.ros.conversions import MessageError

#: What the frames and the scene are drawn from, with the types (subscribed while /tf or /scene is).
DRAWN_FROM = {
    "odom": "nav_msgs/msg/Odometry",
    "joint_states": "sensor_msgs/msg/JointState",
    "traction": "std_msgs/msg/Float64MultiArray",
    "cmd_vel": "geometry_msgs/msg/Twist",
}
#: Topics kept as bytes by :meth:`LatestMessages.keep` (cmd_vel goes to the commanded path).
KEPT = ("odom", "joint_states", "traction")


class LatestMessages:
    """Latest ``odom``, ``joint_states`` and ``traction`` bytes and their decoded values.

    Parameters
    ----------
    n_pods : int
        Number of pods N (the joints ``pod<i>_steer`` / ``pod<i>_wheel`` looked up).
    on_error : callable, optional
        ``on_error(topic, text)`` for a message that does not decode.
    """

    def __init__(self, n_pods: int, on_error: Callable[[str, str], None] | None = None):
        self.n_pods = int(n_pods)
        self.raw: dict[str, bytes | None] = dict.fromkeys(KEPT)
        self._decoded: dict[str, object] = dict.fromkeys(KEPT)
        self._on_error = on_error
        self._joint_index: tuple[tuple[str, ...], np.ndarray] | None = None

    def keep(self, topic: str, data: bytes) -> None:
        """Keep ``data`` as the latest message of ``topic`` (one of :data:`KEPT`)."""
        self.raw[topic] = data

    def pose(self) -> tuple[float, float, float] | None:
        """(X, Y, theta) of the latest odom, m, m, rad; None before the first."""
        return self._latest("odom")

    def joints(self) -> tuple[np.ndarray, np.ndarray] | None:
        """(beta, phi) of the latest joint_states, rad, shape (N,) each; None before the first."""
        return self._latest("joint_states")

    def traction(self) -> np.ndarray | None:
        """The latest traction table, shape (N, F); None before the first."""
        return self._latest("traction")

    def _latest(self, topic: str):
        data = self.raw[topic]
        if data is not None:
            self.raw[topic] = None
            try:
                self._decoded[topic] = self._decode(topic, data)
            except (MessageError, ValueError, TypeError) as exc:
                if self._on_error is not None:
                    self._on_error(topic, f"{topic} not drawn: {exc}")
        return self._decoded[topic]

    def _decode(self, topic: str, data: bytes):
        if topic == "odom":
            return odometry_pose_from_cdr(data)
        from rclpy.serialization import deserialize_message

        if topic == "joint_states":
            try:
                names, position = joint_positions_from_cdr(data)
            except MessageError:  # another encapsulation: let rclpy decide
                from sensor_msgs.msg import JointState

                msg = deserialize_message(bytes(data), JointState)
                names, position = tuple(msg.name), np.asarray(msg.position, dtype=float)
            return self._pod_joints(names, position)
        from std_msgs.msg import Float64MultiArray

        from omni_vehicle.ros.conversions import traction_from_msg

        return traction_from_msg(deserialize_message(bytes(data), Float64MultiArray))

    def _pod_joints(self, names: tuple[str, ...], position: np.ndarray):
        """(beta, phi) of the pod joints, the name lookup cached while the names stay."""
        if self._joint_index is None or self._joint_index[0] != names:
            try:
                index = [names.index(j) for j in joint_names(self.n_pods)]
            except ValueError:
                raise MessageError(f"joint_states lacks the joints of {self.n_pods} pods") from None
            self._joint_index = (names, np.array(index))
        pos = position[self._joint_index[1]]
        return pos[0::2], pos[1::2]
