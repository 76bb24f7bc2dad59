"""Which client ``cmd_vel`` messages the Foxglove bridge forwards: a small ROS-free gate.

With ``allow_teleop:=true`` the bridge accepts exactly one kind of client channel, topic
``cmd_vel`` with schema ``geometry_msgs/msg/Twist`` (CDR or JSON), as Foxglove's Teleop panel
sends it. A message on it is forwarded only if it decodes (non-finite components are refused by
the kinematics node's own parser, :func:`omni_vehicle.ros._cdr.twist_from_cdr`), if its
steady-state wheel speeds stay within the wheel motors' limits (the vehicle file's, the limit
the kinematics node enforces by default), and if it comes no sooner than ``1 / max_rate_hz``
after the last forwarded one (a stuck key cannot flood the controller). Every refusal is
counted by reason.

The SDK calls the bridge from its own threads: the gate's state is behind one lock, and the
clock is injected (``time.monotonic`` by default) so the rate limit is tested without waiting.
"""

from __future__ import annotations

import json
import math
import threading
import time
from collections.abc import Callable

import numpy as np

from omni_vehicle.ros._cdr import twist_from_cdr
from omni_vehicle.ros.conversions import MessageError

TELEOP_TOPIC = "cmd_vel"
TELEOP_SCHEMAS = ("geometry_msgs/msg/Twist", "geometry_msgs/Twist")
TELEOP_ENCODINGS = ("cdr", "json")
#: Reasons a client message is refused (keys of :attr:`TeleopGate.rejected`).
REASONS = ("channel", "malformed", "non_finite", "out_of_limits", "rate_limited")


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


class TeleopGate:
    """Client channels and messages: accept, decode, check limits, rate-limit, count.

    Parameters
    ----------
    vehicle : omni_vehicle.model.Vehicle
        Whose wheel motors bound the commands (``pods[i].wheel_motor.speed_radps``).
    max_rate_hz : float
        Most messages forwarded per second (> 0).
    clock : callable, optional
        Monotonic seconds (``time.monotonic`` by default).
    on_reject : callable, optional
        ``on_reject(reason, text)`` after each refusal except ``rate_limited`` (the bridge logs
        it with a throttle).
    """

    def __init__(self, vehicle, max_rate_hz: float, clock: Callable[[], float] = time.monotonic,
                 on_reject: Callable[[str, str], None] | None = None):
        if not math.isfinite(max_rate_hz) or max_rate_hz <= 0.0:
            raise ValueError(f"max_rate_hz must be > 0, got {max_rate_hz!r}")
        self._vehicle = vehicle
        self._min_interval_s = 1.0 / float(max_rate_hz)
        self._limits = np.array([p.wheel_motor.speed_radps for p in vehicle.pods])
        self._clock = clock
        self._on_reject = on_reject
        self._lock = threading.Lock()
        self._channels: dict[tuple[int, int], str] = {}  # (client, channel) -> encoding
        self._rejected: dict[str, int] = {}
        self._forwarded = 0
        self._last_s = -math.inf

    @property
    def rejected(self) -> dict[str, int]:
        """Refused client messages by reason (see :data:`REASONS`)."""
        with self._lock:
            return dict(self._rejected)

    @property
    def forwarded(self) -> int:
        """Messages let through (:meth:`admit` returned a twist)."""
        return self._forwarded

    def refuse(self, reason: str, text: str) -> None:
        """Count a refusal (and report it to ``on_reject``)."""
        with self._lock:
            self._rejected[reason] = self._rejected.get(reason, 0) + 1
        if self._on_reject is not None:
            self._on_reject(reason, text)

    def advertise(self, client_id: int, channel_id: int, topic: str, schema_name: str,
                  encoding: str) -> bool:
        """A client advertises a channel: accepted (True) only for a cmd_vel Twist channel."""
        if topic.lstrip("/") != TELEOP_TOPIC or schema_name not in TELEOP_SCHEMAS or (
            encoding not in TELEOP_ENCODINGS
        ):
            self.refuse("channel", f"client channel {topic!r} ({schema_name}, {encoding}): "
                         "only cmd_vel geometry_msgs/msg/Twist is accepted")
            return False
        with self._lock:
            self._channels[(client_id, channel_id)] = encoding
        return True

    def unadvertise(self, client_id: int, channel_id: int) -> None:
        """A client withdrew a channel."""
        with self._lock:
            self._channels.pop((client_id, channel_id), None)

    def admit(self, client_id: int, channel_id: int, data: bytes) -> np.ndarray | None:
        """The (v_x, v_y, omega) to publish for this client message, or None (refused, counted).

        Never raises on a client's bytes.
        """
        with self._lock:
            encoding = self._channels.get((client_id, channel_id))
        if encoding is None:
            self.refuse("channel", f"data on client channel {channel_id}, not an accepted cmd_vel")
            return None
        try:
            twist = twist_from_json(data) if encoding == "json" else twist_from_cdr(data)
        except MessageError as exc:
            self.refuse("non_finite" if "non-finite" in str(exc) else "malformed", str(exc))
            return None
        except Exception as exc:  # noqa: BLE001 - never let a client's bytes stop the bridge
            self.refuse("malformed", f"undecodable cmd_vel ({exc})")
            return None
        speeds = steady_wheel_speed_radps(self._vehicle, twist)
        if np.any(speeds > self._limits):
            self.refuse("out_of_limits", f"cmd_vel {twist.tolist()} needs wheel speeds up to "
                         f"{speeds.max():.2f} rad/s, above the motor limit {self._limits.min():g}")
            return None
        now = self._clock()
        with self._lock:
            if now - self._last_s < self._min_interval_s:
                self._rejected["rate_limited"] = self._rejected.get("rate_limited", 0) + 1
                return None
            self._last_s = now
            self._forwarded += 1
        return twist
