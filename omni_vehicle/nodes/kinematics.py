"""Kinematics node: ``cmd_vel`` -> per-pod steering and wheel rate setpoints.

Subscribes ``cmd_vel`` (geometry_msgs/Twist, or TwistStamped with ``cmd_vel_stamped:=true``; body
axes, REP 103) and ``joint_states`` (the current steering angles beta_i, looked up by name).
Every ``1 / rate_hz`` of the node clock (``use_sim_time`` works) it ramps the executed twist
towards the command within the acceleration limits, solves the model's inverse kinematics at the
current beta, scales the whole twist down if a joint limit would be exceeded
(:mod:`omni_vehicle.control.limiter`), and publishes

- ``pod_setpoints`` (sensor_msgs/JointState): ``velocity`` = beta_dot / phi_dot setpoints, rad/s,
  ``position`` = the beta the setpoints were computed for (steer joints) and NaN (wheels);
- ``cmd_vel_limited`` (same type as the input): the twist actually executed;
- ``/diagnostics``: status ``omni_vehicle/kinematics`` with counters of rejected messages.

Safe reactions: until the first joint_states, and whenever the last one is older than
``joint_states_timeout_s`` (plant stopped), it publishes zero setpoints and says so once; a
command older than ``cmd_vel_timeout_s`` (receipt time, counted from the first tick after it,
or ``header.stamp`` in stamped mode) ramps to zero within the acceleration limits; a message
with NaN/inf fields is ignored with a throttled warning naming the field, and the last valid
command is kept until the timeout. Plain Twist is read from its CDR bytes (raw subscription).

Lockstep simulation (plant ``lockstep:=true``): when a joint_states message arrives stamped
exactly at the time of the last control period (it was published after that period's tick), the
period is recomputed with the new beta and its setpoints are published again with the same
stamp, so the setpoints for sim time t always use beta(t) whatever the order of arrival.
"""

from __future__ import annotations

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Twist, TwistStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from sensor_msgs.msg import JointState

from omni_vehicle.control.limiter import effective_limits, limit_command
from omni_vehicle.interfaces import WHEEL_ODOM_TOPIC
from omni_vehicle.model import InverseKinematics
from omni_vehicle.nodes.kinematics_config import KinematicsConfig
from omni_vehicle.pacing import CommandWatchdog
from omni_vehicle.ros._cdr import joint_state_template, twist_from_cdr
from omni_vehicle.ros.conversions import (
    JointLayout,
    MessageError,
    array_to_twist,
    array_to_twist_stamped,
    ns_to_stamp,
    stamp_to_ns,
    twist_to_array,
)
from omni_vehicle.ros.diagnostics import (
    OK,
    WARN,
    ThrottledWarnings,
    diagnostic_array,
    diagnostic_status,
)
from omni_vehicle.ros.outputs import joint_state_output
from omni_vehicle.ros.params import ConfigError, declare_config, load_node_vehicle
from omni_vehicle.ros.runner import run_node
from omni_vehicle.ros.wheel_odometry import JointStateOdometry

__all__ = ["KinematicsConfig", "KinematicsNode", "main"]

STATUS_NAME = "omni_vehicle/kinematics"


class KinematicsNode(Node):
    """cmd_vel -> pod_setpoints through the model's inverse kinematics (see module docstring).

    Parameters
    ----------
    node_name : str
        Node name (default ``kinematics``).
    **kwargs
        Passed to :class:`rclpy.node.Node` (``context``, ``namespace``, ``cli_args``,
        ``parameter_overrides``, ...).

    Raises
    ------
    ConfigError
        Invalid parameters or vehicle file (the message says what to fix).
    """

    def __init__(self, node_name: str = "kinematics", **kwargs):
        super().__init__(node_name, **kwargs)
        try:
            self._config = declare_config(self, KinematicsConfig, on_change=self._on_config)
            self._vehicle = load_node_vehicle(self, self._config.vehicle_file)
        except ConfigError:
            self.destroy_node()
            raise
        n = self._vehicle.n_pods
        self._ik = InverseKinematics(self._vehicle)  # compiled before the first tick
        self._layout = JointLayout(n)
        # Wheel odometry: what a real drive controller computes from its encoders; under slip
        # it drifts from the plant's ground-truth odom.
        self._wheel_odom = JointStateOdometry(self._vehicle, self._config.odom_frame_id,
                                              self._config.base_frame_id,
                                              logger=self.get_logger())
        self._period_s = 1.0 / self._config.rate_hz
        self._limits = self._effective_limits(self._config)

        self._warnings = ThrottledWarnings(self.get_logger())
        self._beta: np.ndarray | None = None
        # Tripped = joint_states stale (plant stopped) / cmd_vel timed out; node clock, ns.
        self._beta_watchdog = CommandWatchdog(self._config.joint_states_timeout_s)
        self._cmd_watchdog = CommandWatchdog(self._config.cmd_vel_timeout_s)
        self._cmd: np.ndarray | None = None
        self._cmd_pending = False  # an unstamped cmd_vel arrived since the last tick
        self._cmd_frame = self._config.base_frame_id
        self._twist = np.zeros(3)
        self._tick: tuple[int, np.ndarray, np.ndarray] | None = None
        self._last = None  # LimitedCommand of the last period
        self._said_waiting = False
        self._nan_wheels = np.full(n, np.nan)
        self._zeros = np.zeros(n)
        self._reported_rejections = 0
        try:  # pod_setpoints as bytes filled into a template (see CdrTemplate)
            setpoint_cdr = joint_state_template(self._layout.names, ("position", "velocity"))
        except ValueError as exc:
            setpoint_cdr = None
            self.get_logger().warning(f"publishing message objects: {exc}")

        twist_type = TwistStamped if self._config.cmd_vel_stamped else Twist
        self._setpoints = joint_state_output(
            self.create_publisher(JointState, "pod_setpoints", 10), self._layout,
            ("position", "velocity"), setpoint_cdr)
        self._limited_pub = self.create_publisher(twist_type, "cmd_vel_limited", 10)
        self._diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self._wheel_odom_pub = self.create_publisher(Odometry, WHEEL_ODOM_TOPIC, 10)
        # Plain Twist is taken raw and read from its CDR bytes (twist_from_cdr): at 1 kHz the
        # Python message objects would be most of this node's CPU.
        self.create_subscription(
            twist_type, "cmd_vel", self._on_cmd_vel, 10, raw=not self._config.cmd_vel_stamped
        )
        self.create_subscription(JointState, "joint_states", self._on_joint_states, 10)
        self.create_timer(self._period_s, self._on_tick)
        self.create_timer(self._config.diagnostics_period_s, self._publish_diagnostics)
        self.get_logger().info(
            f"{n} pods at {self._config.rate_hz:g} Hz; limits: wheel "
            f"{self._limits['max_wheel_speed_radps']:g} rad/s, steer "
            f"{self._limits['max_steer_rate_radps']:g} rad/s, "
            f"{self._config.max_linear_accel_mps2:g} m/s^2, "
            f"{self._config.max_angular_accel_radps2:g} rad/s^2"
        )

    # ---------------------------------------------------------------------------- properties
    @property
    def config(self) -> KinematicsConfig:
        """The validated parameters in force."""
        return self._config

    @property
    def vehicle(self):
        """The model ``Vehicle`` the setpoints are computed for."""
        return self._vehicle

    @property
    def limits(self) -> dict[str, float]:
        """Limits in force (motor limits substituted for 0), keyword arguments of limit_command."""
        return dict(self._limits)

    @property
    def rejected_messages(self) -> dict[str, int]:
        """Counts of ignored messages per topic (``cmd_vel``, ``joint_states``)."""
        return dict(self._warnings.counts)

    @property
    def has_command(self) -> bool:
        """True once a valid cmd_vel has been received."""
        return self._cmd is not None

    # ---------------------------------------------------------------------------- parameters
    def _effective_limits(self, config: KinematicsConfig) -> dict[str, float]:
        limits, warnings = effective_limits(
            self._vehicle,
            max_wheel_speed_radps=config.max_wheel_speed_radps,
            max_steer_rate_radps=config.max_steer_rate_radps,
            max_linear_accel_mps2=config.max_linear_accel_mps2,
            max_angular_accel_radps2=config.max_angular_accel_radps2,
        )
        for line in warnings:
            self.get_logger().warning(line)
        return limits

    def _on_config(self, config: KinematicsConfig) -> None:
        self._config = config
        self._beta_watchdog.timeout_s = config.joint_states_timeout_s
        self._cmd_watchdog.timeout_s = config.cmd_vel_timeout_s
        self._limits = self._effective_limits(config)

    # ---------------------------------------------------------------------------- callbacks
    def _on_cmd_vel(self, msg) -> None:
        try:
            twist = twist_to_array(msg) if self._config.cmd_vel_stamped else twist_from_cdr(msg)
        except MessageError as exc:
            self._warnings.warn(
                "cmd_vel", f"cmd_vel ignored, {exc}; keeping the last valid command"
            )
            return
        if not self._config.cmd_vel_stamped:
            # Receipt time = the next tick's clock (the age is then known to one period, far
            # below any useful timeout); a clock read per message costs more than the rest.
            self._cmd = twist
            self._cmd_pending = True
            if self._cmd_watchdog.release():
                self.get_logger().info("cmd_vel received again")
            return
        now_ns = self.get_clock().now().nanoseconds
        t_ns = now_ns
        if self._config.cmd_vel_stamped:
            stamp_ns = stamp_to_ns(msg.header.stamp)
            if msg.header.frame_id:
                self._cmd_frame = msg.header.frame_id
            ahead_s = (stamp_ns - now_ns) * 1e-9
            if stamp_ns == 0:
                pass  # unstamped: judge by the receipt time
            elif ahead_s > max(self._config.cmd_vel_timeout_s, self._period_s):
                # A stamp from another clock (wall time while this node runs on sim time) would
                # never go stale: judge such commands by their receipt time instead.
                self._warnings.warn(
                    "cmd_vel_stamp",
                    f"cmd_vel stamped {ahead_s:.3f} s ahead of this node's clock (use_sim_time "
                    "mismatch?): using the receipt time for the timeout",
                )
            else:
                t_ns = stamp_ns
        self._cmd = twist
        if self._cmd_watchdog.feed(t_ns):
            self.get_logger().info("cmd_vel received again")

    def _on_joint_states(self, msg: JointState) -> None:
        try:
            beta, _ = self._layout.read(msg, "position", joints="steer")
        except MessageError as exc:
            self._warnings.warn("joint_states", f"joint_states ignored: {exc}")
            return
        try:
            # Integrated always (right for a late subscriber), built only while subscribed.
            odom = self._wheel_odom.update(
                msg, build=self._wheel_odom_pub.get_subscription_count() > 0)
            if odom is not None:
                self._wheel_odom_pub.publish(odom)
        except MessageError as exc:
            self._warnings.warn("wheel_odom", f"wheel_odom: joint_states not integrated: {exc}")
        stamp_ns = stamp_to_ns(msg.header.stamp)
        self._beta = beta
        if self._beta_watchdog.feed(self.get_clock().now().nanoseconds):
            self.get_logger().info("joint_states resumed: following cmd_vel")
        if self._tick is not None and stamp_ns == self._tick[0]:
            # beta(t) arrived after the period stamped t was computed: compute it again with
            # the right beta (lockstep determinism; see module docstring).
            self._compute(*self._tick)

    def _on_tick(self) -> None:
        now_ns = self.get_clock().now().nanoseconds
        if self._cmd_pending:
            self._cmd_pending = False
            self._cmd_watchdog.stamp(now_ns)
        self._compute(now_ns, self._twist.copy(), self._target(now_ns))

    # ---------------------------------------------------------------------------- the period
    def _target(self, now_ns: int) -> np.ndarray:
        if self._cmd is None:
            return np.zeros(3)
        if self._cmd_watchdog.check(now_ns):
            self.get_logger().info(
                f"no valid cmd_vel for {self._cmd_watchdog.timeout_s:g} s: ramping the twist "
                "to zero"
            )
        return np.zeros(3) if self._cmd_watchdog.expired(now_ns) else self._cmd

    def _compute(self, now_ns: int, previous: np.ndarray, target: np.ndarray) -> None:
        self._tick = (now_ns, previous, target)
        stamp_ns = max(now_ns, 0)
        if self._beta is None:
            if not self._said_waiting:
                self._said_waiting = True
                self.get_logger().info(
                    "no joint_states yet: publishing zero setpoints until the steering angles "
                    "are known (is the plant running?)"
                )
            self._publish(stamp_ns, np.zeros(3), self._zeros, self._zeros, self._nan_wheels)
            return
        if self._beta_watchdog.check(now_ns):
            self.get_logger().warning(
                f"no joint_states for {self._beta_watchdog.timeout_s:g} s (plant stopped?): "
                "waiting for joint_states, zero setpoints until they resume"
            )
        if self._beta_watchdog.expired(now_ns):
            self._twist = np.zeros(3)
            self._publish(stamp_ns, np.zeros(3), self._zeros, self._zeros, self._nan_wheels)
            return
        if self._said_waiting and self._last is None:
            self.get_logger().info("joint_states received: following cmd_vel")
        cmd = limit_command(self._ik, previous, target, self._beta, self._period_s, **self._limits)
        self._last = cmd
        self._twist = cmd.twist_body
        self._publish(stamp_ns, cmd.twist_body, cmd.beta_dot, cmd.phi_dot, self._beta)

    def _publish(self, stamp_ns: int, twist, beta_dot, phi_dot, beta) -> None:
        self._setpoints.publish(stamp_ns, (beta, self._nan_wheels), (beta_dot, phi_dot))
        if self._limited_pub.get_subscription_count() == 0:
            return  # nobody listens: not worth building (a subscriber is counted once matched)
        if self._config.cmd_vel_stamped:
            self._limited_pub.publish(
                array_to_twist_stamped(twist, ns_to_stamp(stamp_ns), self._cmd_frame))
        else:
            self._limited_pub.publish(array_to_twist(twist))

    def _publish_diagnostics(self) -> None:
        now = self.get_clock().now()
        rejected = self._warnings.counts.get("cmd_vel", 0) + self._warnings.counts.get(
            "joint_states", 0
        )
        values = {
            "rejected_cmd_vel": self._warnings.counts.get("cmd_vel", 0),
            "rejected_joint_states": self._warnings.counts.get("joint_states", 0),
            "joint_states_received": self._beta is not None,
            "joint_states_stale": self._beta_watchdog.tripped,
            "command_received": self._cmd is not None,
            "command_age_s": float("nan")
            if self._cmd is None
            else 0.0
            if self._cmd_pending
            else self._cmd_watchdog.age_ns(now.nanoseconds) * 1e-9,
            "timed_out": self._cmd_watchdog.tripped,
            "limit_scale": self._last.scale if self._last is not None else 1.0,
            "limiting": self._last.limiting if self._last is not None else "none",
            **self._limits,
        }
        if self._beta is None:
            level, text = WARN, "waiting for joint_states: zero setpoints"
        elif self._beta_watchdog.tripped:
            level, text = WARN, "joint_states stale, waiting for them: zero setpoints"
        elif rejected > self._reported_rejections:
            level, text = WARN, f"{rejected - self._reported_rejections} message(s) rejected"
        elif self._cmd_watchdog.tripped:
            level, text = OK, "cmd_vel timed out: stopped"
        else:
            level, text = OK, "following cmd_vel"
        self._reported_rejections = rejected
        status = diagnostic_status(
            STATUS_NAME, level, text, values, self.get_fully_qualified_name()
        )
        self._diag_pub.publish(diagnostic_array(now.to_msg(), [status]))


def main(args: list[str] | None = None) -> int:
    """Run the kinematics node (``args``: full argv, program name first)."""
    return run_node(KinematicsNode, args)
