"""The control loop's pieces without ROS: one owner each, used by the nodes and offline runners.

- :mod:`omni_vehicle.control.limiter`: the kinematics node's twist limiter (acceleration ramp,
  joint-limit scaling) and its effective limits;
- :mod:`omni_vehicle.control.heading`: the maneuver node's choice of heading for world-frame
  segments (odom or open loop) and its command per tick.

The plant's controllers are the model's own (:class:`omni_vehicle.model.Simulator`).
"""

from omni_vehicle.control.heading import HEADING_SOURCES, ScenarioHeading, scenario_command
from omni_vehicle.control.limiter import (
    LimitedCommand,
    effective_limits,
    limit_command,
    ramp_twist,
)

__all__ = [
    "HEADING_SOURCES",
    "LimitedCommand",
    "ScenarioHeading",
    "effective_limits",
    "limit_command",
    "ramp_twist",
    "scenario_command",
]
