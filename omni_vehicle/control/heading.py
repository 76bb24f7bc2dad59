"""The maneuver node's command logic: which heading turns world-frame segments into body axes.

ROS-free, with explicit times (integer nanoseconds of the node clock), so the ``maneuver`` node
and the offline closed-loop runner (:mod:`omni_vehicle.study.runner`) issue the same command for
the same inputs. Semantics (``heading_source``; the node's docstring repeats them):

- ``odom``: the yaw of the latest odometry while it is at most ``odom_timeout_ns`` old, else the
  open-loop heading (the node warns);
- ``open_loop``: the initial heading plus the closed-form integral of the scenario's yaw rate;
- ``auto``: ``odom`` when the scenario has world-frame translations and odometry has arrived,
  else ``open_loop`` (the same code path as ``odom``).

A scenario without world-frame translations never needs odometry (:attr:`uses_odom` False).
"""

from __future__ import annotations

import math

#: Accepted values of ``heading_source``.
HEADING_SOURCES = ("auto", "odom", "open_loop")

#: :meth:`ScenarioHeading.heading` events: nothing to say, switched to odom, no fresh odom.
EVENT_NONE, EVENT_ODOM, EVENT_STALE = "", "odom", "stale"


def scenario_command(scenario, t_s: float, theta: float) -> tuple[float, float, float]:
    """The body twist a scenario commands at scenario time ``t_s`` and heading ``theta``.

    Zero outside [0, duration) and whenever the scenario would give a non-finite value (the
    node logs that case; see :func:`is_finite_twist`).
    """
    if 0.0 <= t_s < scenario.duration_s:
        twist = scenario.twist_body(t_s, theta)
        if is_finite_twist(twist):
            return twist
    return (0.0, 0.0, 0.0)


def is_finite_twist(twist) -> bool:
    """True when every component of ``twist`` is finite."""
    isfinite = math.isfinite
    for v in twist:
        if not isfinite(v):
            return False
    return True


class ScenarioHeading:
    """Heading for world-frame segments, from odometry or open loop (module docstring).

    Parameters
    ----------
    scenario : omni_vehicle.scenario.Scenario
    source : {"auto", "odom", "open_loop"}
    odom_timeout_ns : int
        Age (node clock) after which an odometry yaw is stale, ns.

    Raises
    ------
    ValueError
        For an unknown ``source``.
    """

    def __init__(self, scenario, source: str = "auto", odom_timeout_ns: int = 500_000_000):
        if source not in HEADING_SOURCES:
            raise ValueError(f"heading_source must be one of {HEADING_SOURCES}, got {source!r}")
        self.scenario = scenario
        self.source = source
        self.odom_timeout_ns = int(odom_timeout_ns)
        #: True when odometry is wanted at all (subscribe to it only then).
        self.uses_odom = scenario.has_world_segments and source != "open_loop"
        self.theta0 = 0.0
        self.odom_yaw: float | None = None
        self.odom_stamp_ns: int | None = None
        self.using_odom = False

    def on_odom(self, yaw: float, now_ns: int) -> bool:
        """Take an odometry yaw (rad) received at ``now_ns``; False (ignored) if not finite."""
        if not math.isfinite(yaw):
            return False
        self.odom_yaw = float(yaw)
        self.odom_stamp_ns = int(now_ns)
        return True

    def start(self) -> None:
        """The scenario starts: the open-loop heading begins at the latest odometry yaw, if any."""
        if self.odom_yaw is not None:
            self.theta0 = self.odom_yaw

    def heading(self, t_s: float, now_ns: int) -> tuple[float, str]:
        """Heading (rad) at scenario time ``t_s`` and node-clock time ``now_ns``, and an event.

        The event is :data:`EVENT_ODOM` on switching to odometry, :data:`EVENT_STALE` when odom
        is wanted but not fresh (the open-loop heading is used), else :data:`EVENT_NONE`.
        """
        if not self.uses_odom:
            return self.scenario.heading(t_s, self.theta0), EVENT_NONE
        fresh = (
            self.odom_yaw is not None
            and self.odom_stamp_ns is not None
            and now_ns - self.odom_stamp_ns <= self.odom_timeout_ns
        )
        if fresh:
            event = EVENT_NONE if self.using_odom else EVENT_ODOM
            self.using_odom = True
            return self.odom_yaw, event
        event = EVENT_STALE if (self.using_odom or self.source == "odom") else EVENT_NONE
        self.using_odom = False
        return self.scenario.heading(t_s, self.theta0), event
