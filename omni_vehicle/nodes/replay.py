"""Replay node: publish a recorded bag with its recorded types, QoS and timing.

Every topic is published on its recorded name (remap with ``--ros-args -r /odom:=/odom_old``)
with its recorded type and the reliability/durability its publishers offered (as
``ros2 bag play`` chooses). The serialized bytes go out unchanged (``Publisher.publish`` takes
``bytes``). A timer ticks every ``tick_period_s`` and publishes every message whose bag time,
scaled by ``rate``, has come; nothing sleeps. ``publish_clock:=true`` also publishes ``/clock``
at ``clock_rate_hz`` with the bag time being played, so nodes with ``use_sim_time:=true`` run on
bag time. The messages to play are read into memory at start-up (the bag's serialized size; fine
for the suite's bags of a few MB per minute).

Pacing: with B the bag start plus ``start_offset_s`` and S the playback start on the pacing
clock, the bag time played at pacing-clock time T is ``B + (T - S) * rate``, and a message
goes out at the first tick at which that has reached its log time, i.e. once
``T >= S + (log_time - B) / rate``. The pacing clock is

- the steady (monotonic wall) clock by default: S is the first tick after the node is added to
  an executor;
- the node clock when following sim time (``use_sim_time:=true`` and ``publish_clock:=false``):
  the replay is then paced by the graph's ``/clock`` (e.g. a lockstep plant's), not by the wall
  clock, and the ticks are a timer on the node clock. **Alignment rule:** S is the node-clock
  time of the first tick at which that clock runs (reads > 0 ns, as the ``maneuver`` node
  starts its scenario), i.e. the first ``/clock`` the node sees when the graph clock advances
  in steps of at least ``tick_period_s``. A bag recorded from the first ``/clock`` of a fresh
  lockstep plant therefore lines up with a fresh plant: with ``rate`` 1 a message logged at sim
  time L goes out in the period stamped L, exactly as the recorded source published it. A
  stopped graph clock stops the replay; ``rate`` scales sim time as it scales wall time;
  ``loop`` restarts with S = the node-clock time of the tick that played the last message.
  ``use_sim_time:=true`` with ``publish_clock:=true`` keeps wall-clock pacing (the replay is
  then the graph's clock source itself).

Usage::

    omni-vehicle replay --ros-args -p bag:=run1 -p rate:=2.0 -p topics:="[/cmd_vel]"
    # into a lockstep plant, paced by its /clock:
    omni-vehicle replay --ros-args -p bag:=run1 -p topics:="[/cmd_vel]" -p use_sim_time:=true

A missing, truncated beyond its header, or corrupt bag ends with one ``replay: error:`` line and
exit status 2; a topic whose message type is not installed is skipped with a warning.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from typing import Any

import rclpy
from builtin_interfaces.msg import Time as TimeMsg
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
)
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import NameValidationException, ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.task import Future
from rosgraph_msgs.msg import Clock as ClockMsg

from omni_vehicle.bag import BagError, BagReader
from omni_vehicle.bag.qos import adapt_offer_to_recorded_offers, parse_qos_profiles
from omni_vehicle.nodes.recorder import import_message_type, qos_from_policies


@dataclass(frozen=True)
class ReplayConfig:
    """The replay's parameters, validated (see :func:`declare_replay_parameters`).

    ``follow_sim_time`` is not a parameter of its own: it is ``use_sim_time and not
    publish_clock``, the mode in which playback is paced by the node clock (module docstring).
    """

    bag: str
    rate: float
    loop: bool
    start_offset_s: float
    topics: tuple[str, ...]
    publish_clock: bool
    clock_rate_hz: float
    tick_period_s: float
    qos_depth: int
    follow_sim_time: bool = False

    def __post_init__(self) -> None:
        if not self.bag:
            raise ValueError("bag must name a bag directory or .mcap file, got ''")
        if not self.rate > 0.0:
            raise ValueError(f"rate must be > 0, got {self.rate}")
        if not self.start_offset_s >= 0.0:
            raise ValueError(f"start_offset_s must be >= 0 s, got {self.start_offset_s}")


def declare_replay_parameters(node: Node) -> ReplayConfig:
    """Declare every replay parameter (with descriptor) and return them validated.

    Raises
    ------
    ValueError
        If a value is invalid; the message names the parameter and the rule.
    """
    def desc(text: str, ptype: int, **kwargs: Any) -> ParameterDescriptor:
        return ParameterDescriptor(description=text, type=ptype, read_only=True, **kwargs)

    double, integer = ParameterType.PARAMETER_DOUBLE, ParameterType.PARAMETER_INTEGER
    specs = {
        "bag": ("", desc("Bag directory or .mcap file to play. Required; a missing or corrupt "
                         "bag stops the node at start-up with one error line.",
                         ParameterType.PARAMETER_STRING)),
        "rate": (1.0, desc("Playback speed factor (2.0: twice as fast), of wall time or, when "
                           "following sim time, of node-clock time. Wrong values make "
                           "everything downstream run faster or slower than recorded.", double,
                           floating_point_range=[FloatingPointRange(from_value=0.001,
                                                                    to_value=1000.0)])),
        "loop": (False, desc("Start again from the beginning after the last message.",
                             ParameterType.PARAMETER_BOOL)),
        "start_offset_s": (0.0, desc("s of bag time skipped at the start.", double,
                                     floating_point_range=[FloatingPointRange(
                                         from_value=0.0, to_value=1e9)])),
        "topics": (Parameter.Type.STRING_ARRAY,
                   desc("Recorded topic names to play (as recorded, e.g. /cmd_vel); empty "
                        "plays all. A name not in the bag plays nothing for it (warning).",
                        ParameterType.PARAMETER_STRING_ARRAY)),
        "publish_clock": (False, desc(
            "Publish /clock from bag time, so use_sim_time nodes run on bag time. false with "
            "use_sim_time:=true: follow the graph's /clock instead of the wall clock; playback "
            "time 0 (bag start + start_offset_s) is the first node-clock time > 0 seen at a "
            "tick, so a bag recorded from a fresh lockstep plant's first /clock lines up with "
            "a fresh plant (message logged at L goes out at node clock L). Wrong: the replay "
            "runs on a clock the rest of the graph does not follow.",
            ParameterType.PARAMETER_BOOL)),
        "clock_rate_hz": (100.0, desc("Hz of /clock messages with publish_clock. Low rates "
                                      "make sim-time timers coarse.", double,
                                      floating_point_range=[FloatingPointRange(
                                          from_value=1.0, to_value=10000.0)])),
        "tick_period_s": (0.001, desc("s between playback timer ticks (wall time; node-clock "
                                      "time when following sim time): messages go out up to "
                                      "this late. Smaller costs CPU; following a /clock that "
                                      "steps by less than this skips ticks.", double,
                                      floating_point_range=[FloatingPointRange(
                                          from_value=0.0001, to_value=0.1)])),
        "qos_depth": (100, desc("Publisher queue depth (messages); too small loses messages "
                                "to slow reliable subscribers.", integer,
                                integer_range=[IntegerRange(from_value=1, to_value=100000,
                                                            step=1)])),
    }
    values = {name: node.declare_parameter(name, default, d).value
              for name, (default, d) in specs.items()}
    use_sim_time = bool(node.get_parameter("use_sim_time").value)
    return ReplayConfig(
        bag=str(values["bag"]),
        rate=float(values["rate"]),
        loop=bool(values["loop"]),
        start_offset_s=float(values["start_offset_s"]),
        topics=tuple(values["topics"] or ()),
        publish_clock=bool(values["publish_clock"]),
        clock_rate_hz=float(values["clock_rate_hz"]),
        tick_period_s=float(values["tick_period_s"]),
        qos_depth=int(values["qos_depth"]),
        follow_sim_time=use_sim_time and not bool(values["publish_clock"]),
    )


def _time_msg(time_ns: int) -> TimeMsg:
    sec, nanosec = divmod(int(time_ns), 1_000_000_000)
    return TimeMsg(sec=sec, nanosec=nanosec)


class ReplayNode(Node):
    """Plays a bag; see the module docstring.

    Attributes
    ----------
    config : ReplayConfig
        The validated parameters.
    finished : rclpy.task.Future
        Completes when the last message is out (never with ``loop``).
    playback_start_ns : int or None
        S of the module docstring: pacing-clock time (monotonic wall ns, or node-clock ns when
        following sim time) at which the current pass through the bag started; None before.
    skipped_topics : list of str
        Topics not played because their type is not installed.
    topic_publishers : dict of str to Publisher
        The publisher of each played topic.
    published : int
        Messages published so far.

    Raises
    ------
    ValueError
        For an invalid parameter.
    omni_vehicle.bag.BagError
        If the bag cannot be read.
    """

    def __init__(self, node_name: str = "replay", **kwargs: Any):
        super().__init__(node_name, **kwargs)
        try:
            self._setup()
        except BaseException:
            self.destroy_node()
            raise

    def _setup(self) -> None:
        self.config = declare_replay_parameters(self)
        reader = BagReader(self.config.bag)
        # Names are matched as recorded (absolute); "cmd_vel" also selects "/cmd_vel".
        wanted = {t if t.startswith("/") or t in reader.topics else f"/{t}"
                  for t in self.config.topics} or set(reader.topics)
        for name in sorted(wanted - set(reader.topics)):
            self.get_logger().warning(f"topic {name} is not in the bag {self.config.bag}")
        self.skipped_topics: list[str] = []
        self.topic_publishers: dict[str, Any] = {}
        for name in sorted(wanted & set(reader.topics)):
            info = reader.topics[name]
            msg_class = import_message_type(info.msgtype)
            if msg_class is None:
                self.skipped_topics.append(name)
                self.get_logger().warning(
                    f"skipping {name}: message type {info.msgtype} is not installed")
                continue
            policies = adapt_offer_to_recorded_offers(
                parse_qos_profiles(info.offered_qos_profiles))
            self.topic_publishers[name] = self.create_publisher(
                msg_class, name, qos_from_policies(policies, self.config.qos_depth))
        start_ns = reader.start_time_ns + int(self.config.start_offset_s * 1e9)
        self._bag_start_ns = start_ns
        self._queue = [
            (m.log_time_ns, self.topic_publishers[m.topic], m.data)
            for m in reader.messages(list(self.topic_publishers))
            if m.log_time_ns >= start_ns
        ]
        self._clock_pub = (self.create_publisher(ClockMsg, "/clock", 10)
                           if self.config.publish_clock else None)
        self._clock_period_ns = int(1e9 / self.config.clock_rate_hz)
        self._next_clock_ns = 0
        self._index = 0
        self.playback_start_ns: int | None = None
        self.published = 0
        self.finished = Future()
        pacing = ("following the node clock (sim time)" if self.config.follow_sim_time
                  else "on the wall clock")
        self.get_logger().info(
            f"playing {len(self._queue)} messages on {len(self.topic_publishers)} topics from "
            f"{self.config.bag} at rate {self.config.rate}, {pacing}")
        # Following sim time, the timer runs on the node clock: it fires when /clock advances
        # (once per advance of at least tick_period_s), in the same executor pass as the other
        # sim-time timers, so a lockstep simulation sees the commands in the same periods as a
        # sim-time source publishing them would have (deterministic, whatever the CPU load).
        clock = None if self.config.follow_sim_time else Clock(clock_type=ClockType.STEADY_TIME)
        self._timer = self.create_timer(self.config.tick_period_s, self._tick, clock=clock)

    def _pacing_now_ns(self) -> int:
        if self.config.follow_sim_time:
            return self.get_clock().now().nanoseconds
        return time.monotonic_ns()

    def bag_time_ns(self, now_ns: int | None = None) -> int:
        """The bag time being played at pacing-clock time ``now_ns`` (now by default).

        The pacing clock is the monotonic wall clock, or the node clock when following sim
        time; before playback has started this is the bag start (plus ``start_offset_s``).
        """
        if self.playback_start_ns is None:
            return self._bag_start_ns
        now_ns = self._pacing_now_ns() if now_ns is None else now_ns
        return self._bag_start_ns + int((now_ns - self.playback_start_ns) * self.config.rate)

    def _tick(self) -> None:
        try:
            now_ns = self._pacing_now_ns()
            if self.config.follow_sim_time and now_ns <= 0:
                return  # sim time before the first /clock: the graph clock has not started
            self._play(now_ns)
        except Exception as err:  # noqa: BLE001 - a timer callback never raises
            self.get_logger().error(f"replay tick failed: {err}", throttle_duration_sec=5.0)

    def _play(self, now_ns: int) -> None:
        if self.playback_start_ns is None:
            self.playback_start_ns = now_ns
        now_bag_ns = self.bag_time_ns(now_ns)
        if self._clock_pub is not None and now_ns >= self._next_clock_ns:
            self._clock_pub.publish(ClockMsg(clock=_time_msg(now_bag_ns)))
            self._next_clock_ns = now_ns + self._clock_period_ns
        queue = self._queue
        while self._index < len(queue) and queue[self._index][0] <= now_bag_ns:
            _, publisher, data = queue[self._index]
            publisher.publish(data)
            self._index += 1
            self.published += 1
        if self._index >= len(queue):
            if self.config.loop and queue:
                self._index = 0
                self.playback_start_ns = now_ns
            else:
                self._timer.cancel()
                if not self.finished.done():
                    self.get_logger().info(f"replay finished: {self.published} messages")
                    self.finished.set_result(self.published)


def main(args: list[str] | None = None) -> int:
    """Play the bag until it ends (or forever with ``loop``); return the exit status.

    0 when the bag has been played or on SIGINT/SIGTERM, 2 if it could not start (missing,
    corrupt bag or bad parameter: one ``replay: error:`` line on stderr).
    """
    rclpy.init(args=args)
    node = None
    status = 0
    try:
        node = ReplayNode()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        executor.spin_until_future_complete(node.finished)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (BagError, ValueError, ParameterException, NameValidationException) as err:
        print(f"replay: error: {err}", file=sys.stderr)
        status = 2
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return status


if __name__ == "__main__":
    sys.exit(main())
