"""Vehicle process: the plant and the kinematics node in one process, on one executor.

``ros2 run omni_vehicle vehicle`` is what the separate ``plant`` and ``kinematics`` processes do
together, without DDS between them (same-process delivery, one EventsExecutor): the way to run
the plant as fast as possible with its controller keeping up (``real_time_factor:=0.0
publish_clock:=true``, about 35x real time on the paper's manoeuvre here), or faster than real
time for a ``cmd_vel`` source in another process that follows ``/clock``.

Parameters: each node declares its own (tables in docs/reference.md); ``-p name:=value``
reaches both
nodes (a name only one of them declares is ignored by the other), a ``--params-file`` can give
each its own section (``plant:`` / ``kinematics:``). Two are set for the kinematics node from
the plant's, so that the pair is consistent: ``use_sim_time`` = the plant's ``publish_clock``
and ``rate_hz`` = the plant's ``publish_rate_hz`` (one setpoint message per control period, as
lockstep needs).
"""

from __future__ import annotations

from rclpy.parameter import Parameter

from omni_vehicle.ros.params import ConfigError
from omni_vehicle.ros.runner import run_node


def build_vehicle(**kwargs) -> list:
    """``[plant, kinematics]``: the two nodes, the kinematics configured from the plant.

    ``kwargs`` go to both node constructors (``context``, ``namespace``,
    ``parameter_overrides``, ...); the two kinematics parameters above are set last.

    Raises
    ------
    ConfigError
        Invalid parameters of either node (the message says which and what to fix).
    """
    from omni_vehicle.nodes.kinematics import KinematicsNode
    from omni_vehicle.nodes.plant import PlantNode

    overrides = list(kwargs.pop("parameter_overrides", None) or [])
    plant = PlantNode(parameter_overrides=overrides, **kwargs)
    try:
        kinematics = KinematicsNode(
            parameter_overrides=[
                *overrides,
                Parameter("use_sim_time", value=plant.config.publish_clock),
                Parameter("rate_hz", value=plant.config.publish_rate_hz),
            ],
            **kwargs,
        )
    except ConfigError:
        plant.destroy_node()
        raise
    return [plant, kinematics]


def _process_nodes() -> list:
    nodes = build_vehicle()
    nodes[0].configure_realtime_scheduling()  # the plant's thread_priority, as in its process
    return nodes


def main(args: list[str] | None = None) -> int:
    """Run plant and kinematics in one process (``args``: full argv, program name first)."""
    return run_node(_process_nodes, args)
