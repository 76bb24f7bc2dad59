"""``maneuver``: publish a scripted ``cmd_vel`` scenario on the node clock, hold zero, finish.

The scenario (segments of body- or world-frame twists with smooth blends) is read from the YAML
file named by the ``scenario_file`` parameter (empty: the shipped Fig. 14 manoeuvre,
``config/maneuver_fig14.yaml``); its semantics live in :mod:`omni_vehicle.scenario`. This node
only samples it at ``rate_hz`` and publishes.

Time: scenario time 0 is the first timer tick at which the node clock is running (with
``use_sim_time`` the clock reads zero until the first ``/clock`` message, so the scenario starts
when the clock starts), plus ``start_delay_s``. After the last segment the node keeps publishing
zero for ``hold_s`` seconds, then completes :attr:`ManeuverNode.done` (an rclpy ``Future`` a demo
can spin on). ``main()`` returns 0 then when ``exit_when_done`` is true; otherwise the node keeps
publishing zero until it is stopped.

Heading for world-frame segments (``heading_source``):
- ``odom``: the yaw of the latest ``odom`` message (closed loop: the commanded world velocity is
  kept even if the vehicle's heading drifts from the plan); until the first message and when it
  is older than ``odom_timeout_s``, it falls back to the open-loop heading with a throttled
  warning.
- ``open_loop``: the initial heading (the first ``odom`` yaw received before the start, else 0)
  plus the integral of the scenario's own yaw rate (closed form, exact).
- ``auto`` (default): ``odom`` when the scenario has world-frame translations and an ``odom``
  message has arrived, else ``open_loop``; the same code path as ``odom``.
Scenarios without world-frame translations never subscribe to ``odom``.
"""

from __future__ import annotations

import dataclasses
import math
import sys

from geometry_msgs.msg import Twist, TwistStamped
from nav_msgs.msg import Odometry
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.task import Future
from rclpy.time import Time

from omni_vehicle.config_files import default_scenario_path
from omni_vehicle.control.heading import (
    EVENT_ODOM,
    EVENT_STALE,
    HEADING_SOURCES,
    ScenarioHeading,
    is_finite_twist,
    scenario_command,
)
from omni_vehicle.ros._cdr import odometry_pose_from_cdr
from omni_vehicle.ros.conversions import MessageError, array_to_twist, array_to_twist_stamped
from omni_vehicle.ros.params import declare_config, ros_param
from omni_vehicle.ros.runner import run_node
from omni_vehicle.scenario import Scenario, load_scenario


@dataclasses.dataclass(frozen=True)
class ManeuverConfig:
    """The maneuver's parameters, validated (declared through ``ros.params.declare_config``)."""

    scenario_file: str = ros_param(
        "",
        "Scenario YAML file (layout: omni_vehicle/scenario.py). Empty: the shipped Fig. 14 "
        "manoeuvre config/maneuver_fig14.yaml. A wrong path or an invalid segment stops the "
        "node at start-up with the offending field named.",
    )
    rate_hz: float = ros_param(
        100.0,
        "cmd_vel publication rate (node clock). Too low makes the blends steppy and delays the "
        "start; the kinematics node holds the last command between.",
        unit="Hz", low=1.0, high=1000.0,
    )
    cmd_vel_stamped: bool = ros_param(
        False,
        "Publish geometry_msgs/TwistStamped instead of Twist. Must match the kinematics node's "
        "cmd_vel_stamped, or the command is never received.",
    )
    frame_id: str = ros_param(
        "base_link", "header.frame_id of TwistStamped commands (body frame, REP 105).",
    )
    heading_source: str = ros_param(
        "auto",
        "Heading used to rotate world-frame segments into body axes: odom, open_loop or auto "
        "(odom once received, else open loop). With open_loop a heading error of the vehicle "
        "turns the world-frame path by that error.",
    )
    odom_timeout_s: float = ros_param(
        0.5,
        "Age (node clock) after which an odom heading is stale and the open-loop heading is "
        "used instead. Too small flips between the two on a busy system.",
        unit="s", low=0.0, high=60.0,
    )
    start_delay_s: float = ros_param(
        0.0,
        "Zero twist published for this long after the clock starts, before the scenario: time "
        "for subscribers to connect.",
        unit="s", low=0.0, high=3600.0,
    )
    hold_s: float = ros_param(
        0.5,
        "Zero twist published after the last segment before the node reports done: lets the "
        "vehicle settle into the recording.",
        unit="s", low=0.0, high=3600.0,
    )
    wait_for_subscribers: int = ros_param(
        0,
        "The scenario clock starts only once cmd_vel has at least this many matched "
        "subscriptions (zero twist until then, said once): across processes DDS discovery can "
        "take longer than start_delay_s, and a scenario started before the controller hears it "
        "loses its first segment. 0 = start with the clock.",
        low=0, high=100,
    )
    exit_when_done: bool = ros_param(
        True, "main() returns 0 once done; false keeps publishing zero until stopped.",
    )

    def __post_init__(self) -> None:
        if self.heading_source not in HEADING_SOURCES:
            raise ValueError(
                f"heading_source must be one of {HEADING_SOURCES}, got {self.heading_source!r}"
            )


class ManeuverNode(Node):
    """Publishes ``cmd_vel`` from a :class:`~omni_vehicle.scenario.Scenario` on the node clock.

    Parameters
    ----------
    scenario : Scenario, optional
        Use this scenario instead of reading ``scenario_file`` (for the demo and tests).
    node_name : str
        ROS node name.
    **kwargs
        Passed to :class:`rclpy.node.Node` (``context``, ``parameter_overrides``, ...).

    Raises
    ------
    ValueError
        At construction, for an invalid parameter or scenario (the message says what to fix).
    """

    def __init__(self, scenario: Scenario | None = None, node_name: str = "maneuver", **kwargs):
        super().__init__(node_name, **kwargs)
        self.config = p = declare_config(self, ManeuverConfig)
        if scenario is None:
            path = p.scenario_file or str(default_scenario_path())
            scenario = load_scenario(path)
            self.get_logger().info(f"scenario {scenario.name!r} from {path}")
        self.scenario: Scenario = scenario
        self._stamped = bool(p.cmd_vel_stamped)
        self._frame_id = str(p.frame_id)
        self._heading_source = str(p.heading_source)
        # the heading logic has one owner, shared with the offline runner (control.heading)
        self._headings = ScenarioHeading(
            scenario, self._heading_source, int(p.odom_timeout_s * 1e9)
        )
        self._start_delay_s = float(p.start_delay_s)
        self._hold_s = float(p.hold_s)
        self.exit_when_done = bool(p.exit_when_done)
        self._wait_for_subscribers = int(p.wait_for_subscribers)
        self._said_waiting = False

        self._t0: Time | None = None  # clock time of scenario t = -start_delay_s
        self._twist_msg = None  # filled again for every unstamped command
        self._last_time_s = -math.inf
        self.done: Future = Future()

        msg_type = TwistStamped if self._stamped else Twist
        self._pub = self.create_publisher(msg_type, "cmd_vel", QoSProfile(depth=10))
        self._odom_sub = None
        if self._headings.uses_odom:
            # raw: only the yaw is needed, read from the CDR bytes (see odometry_pose_from_cdr)
            self._odom_sub = self.create_subscription(
                Odometry, "odom", self._on_odom, QoSProfile(depth=10), raw=True
            )
        self._timer = self.create_timer(1.0 / float(p.rate_hz), self._on_timer)
        self.get_logger().info(
            f"{len(scenario.segments)} segments, {scenario.duration_s:.1f} s, peak "
            f"{scenario.peak_speed_mps:.3f} m/s and {scenario.peak_yaw_rate_radps:.3f} rad/s, "
            f"heading {self._heading_source}, {float(p.rate_hz):g} Hz"
        )

    # ------------------------------------------------------------------ state for the demo
    @property
    def started(self) -> bool:
        """True once the clock has started and scenario time runs."""
        return self._t0 is not None

    @property
    def start_time(self) -> Time | None:
        """Node-clock time of scenario t = 0 (None before the clock starts)."""
        if self._t0 is None:
            return None
        return self._t0 + Duration(nanoseconds=int(self._start_delay_s * 1e9))

    @property
    def scenario_time_s(self) -> float:
        """Scenario time of the last published command, s (-inf before the start)."""
        return self._last_time_s

    @property
    def progress(self) -> float:
        """Fraction of scenario plus hold completed, in [0, 1] (for progress bars)."""
        total = self.scenario.duration_s + self._hold_s
        if not math.isfinite(self._last_time_s) or total <= 0.0:
            return 0.0
        return min(max(self._last_time_s / total, 0.0), 1.0)

    @property
    def is_done(self) -> bool:
        """True once the scenario and the hold are over."""
        return self.done.done()

    @property
    def _odom_yaw(self) -> float | None:
        """Yaw of the latest valid odom message, rad (None before the first)."""
        return self._headings.odom_yaw

    # ------------------------------------------------------------------ callbacks
    def _on_odom(self, data: bytes) -> None:
        try:
            yaw = odometry_pose_from_cdr(data)[2]
        except MessageError as exc:
            self.get_logger().warning(f"odom ignored: {exc}", throttle_duration_sec=5.0)
            return
        if not self._headings.on_odom(yaw, self.get_clock().now().nanoseconds):
            self.get_logger().warning(
                "odom orientation is not finite; ignored", throttle_duration_sec=5.0
            )

    def _heading(self, t_s: float, now: Time) -> float:
        """Heading used for world-frame segments at scenario time ``t_s``."""
        theta, event = self._headings.heading(t_s, now.nanoseconds)
        if event == EVENT_ODOM:
            self.get_logger().info("heading from odom")
        elif event == EVENT_STALE:
            self.get_logger().warning(
                "no fresh odom: open-loop heading for world-frame segments",
                throttle_duration_sec=5.0,
            )
        return theta

    def _on_timer(self) -> None:
        try:
            self._tick()
        except Exception as exc:  # a callback never raises: report, publish zero
            self.get_logger().error(f"maneuver tick failed: {exc!r}", throttle_duration_sec=5.0)
            self._publish((0.0, 0.0, 0.0), self.get_clock().now())

    def _tick(self) -> None:
        now = self.get_clock().now()
        if now.nanoseconds == 0:  # sim time before the first /clock: not started yet
            return
        if self._t0 is None and self._pub.get_subscription_count() < self._wait_for_subscribers:
            if not self._said_waiting:
                self._said_waiting = True
                self.get_logger().info(
                    f"waiting for {self._wait_for_subscribers} subscriber(s) on cmd_vel before "
                    f"the scenario starts ({self._pub.get_subscription_count()} so far)"
                )
            self._publish((0.0, 0.0, 0.0), now)
            return
        if self._t0 is None:
            self._t0 = now
            self._headings.start()
            self.get_logger().info("clock running: scenario starts")
        t_s = (now.nanoseconds - self._t0.nanoseconds) * 1e-9 - self._start_delay_s
        self._last_time_s = t_s
        if 0.0 <= t_s < self.scenario.duration_s:
            theta = self._heading(t_s, now)
            if not is_finite_twist(self.scenario.twist_body(t_s, theta)):
                self.get_logger().error("non-finite scenario twist; publishing zero")
            twist = scenario_command(self.scenario, t_s, theta)
        else:
            twist = (0.0, 0.0, 0.0)
        self._publish(twist, now)
        if t_s >= self.scenario.duration_s + self._hold_s and not self.done.done():
            self.get_logger().info(f"scenario {self.scenario.name!r} done")
            self.done.set_result(True)

    def _publish(self, twist: tuple[float, float, float], now: Time) -> None:
        if self._stamped:
            self._pub.publish(array_to_twist_stamped(twist, now.to_msg(), self._frame_id))
        else:
            self._twist_msg = array_to_twist(twist, out=self._twist_msg)
            self._pub.publish(self._twist_msg)


def main(args: list[str] | None = None) -> int:
    """Run the node; returns 0 when done (``exit_when_done``) or stopped, 2 on bad set-up."""
    return run_node(
        ManeuverNode,
        args,
        done=lambda node: node.done if node.exit_when_done else None,
        executor="single",
        start_errors=(ValueError,),  # a bad scenario file: the field named, one line
        error_prefix="[ERROR] maneuver: ",
    )


if __name__ == "__main__":
    sys.exit(main(sys.argv))
