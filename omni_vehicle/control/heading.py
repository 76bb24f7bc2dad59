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

from omni_vehicle.control import kernels

#: Accepted values of ``heading_source``.
HEADING_SOURCES = ("auto", "odom", "open_loop")

#: :meth:`ScenarioHeading.heading` events: nothing to say, switched to odom, no fresh odom.
EVENT_NONE, EVENT_ODOM, EVENT_STALE = "", "odom", "stale"


def scenario_command(scenario, t_s: float, theta: float) -> tuple[float, float, float]:
    """The body twist a scenario commands at scenario time ``t_s`` and heading ``theta``.

    Zero outside [0, duration) and whenever the scenario would give a non-finite value (the
    node logs that case; see :func:`is_finite_twist`). Compiled:
    :func:`omni_vehicle.control.kernels.scenario_command` on :attr:`Scenario.packed`.
    """
    tab, shape, duration = scenario.packed
    return kernels.scenario_command(tab, shape, duration, float(t_s), float(theta))


def is_finite_twist(twist) -> bool:
    """True when every component of ``twist`` is finite."""
    isfinite = math.isfinite
    for v in twist:
        if not isfinite(v):
            return False
    return True


class ScenarioHeading:
    """Heading for world-frame segments, from odometry or open loop (module docstring).

    The state machine is compiled (:mod:`omni_vehicle.control.kernels`, ``heading_*``): this
    class holds its packed state for the maneuver node; the offline closed loop runs the same
    kernels on its own copy.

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
        #: Packed state ``(hs, hstamp)`` of the compiled state machine.
        self.state = kernels.new_heading_state()

    @property
    def theta0(self) -> float:
        """Initial heading of the open-loop integral, rad."""
        return float(self.state[0][kernels.H_THETA0])

    @property
    def odom_yaw(self) -> float | None:
        """Latest odometry yaw taken, rad (None before the first)."""
        hs = self.state[0]
        return float(hs[kernels.H_YAW]) if hs[kernels.H_HAS_ODOM] else None

    @property
    def odom_stamp_ns(self) -> int | None:
        """Node-clock time of :attr:`odom_yaw`, ns (None before the first)."""
        return int(self.state[1][0]) if self.state[0][kernels.H_HAS_ODOM] else None

    @property
    def using_odom(self) -> bool:
        """True while the heading comes from odometry."""
        return bool(self.state[0][kernels.H_USING_ODOM])

    def on_odom(self, yaw: float, now_ns: int) -> bool:
        """Take an odometry yaw (rad) received at ``now_ns``; False (ignored) if not finite."""
        hs, hstamp = self.state
        return bool(kernels.heading_on_odom(hs, hstamp, float(yaw), int(now_ns)))

    def start(self) -> None:
        """The scenario starts: the open-loop heading begins at the latest odometry yaw, if any."""
        kernels.heading_start(self.state[0])

    def heading(self, t_s: float, now_ns: int) -> tuple[float, str]:
        """Heading (rad) at scenario time ``t_s`` and node-clock time ``now_ns``, and an event.

        The event is :data:`EVENT_ODOM` on switching to odometry, :data:`EVENT_STALE` when odom
        is wanted but not fresh (the open-loop heading is used), else :data:`EVENT_NONE`.
        """
        hs, hstamp = self.state
        tab, shape, duration = self.scenario.packed
        theta, event = kernels.heading_at(hs, hstamp, self.uses_odom, self.source == "odom",
                                          self.odom_timeout_ns, tab, shape, duration,
                                          float(t_s), int(now_ns))
        return theta, _EVENTS[event]


#: Event names by :mod:`~omni_vehicle.control.kernels` code (``EV_NONE``, ``EV_ODOM``,
#: ``EV_STALE``).
_EVENTS = (EVENT_NONE, EVENT_ODOM, EVENT_STALE)
