"""Pacing protocols of the nodes, ROS-free: a real-time schedule, handshakes, watchdogs.

Each is a small class that takes times as integer nanoseconds passed in by its caller (the node
reads its clock once and hands the value over), so a test drives it with exact times and no ROS
graph, the way nav2_loopback_sim's ``ClockPublisher`` is tested apart from its node. Nothing
here imports rclpy.

- :class:`RealTimeSchedule`: which control periods are due on a wall-clock timer grid,
  overruns, lost time, restarts.
- :class:`LockstepGate`: advance a period only once the controller's answer for it arrived.
- :class:`AnswerSync`: as fast as possible, step as soon as a controller answers each period,
  free-run again after missed answers.
- :class:`CommandWatchdog`: no valid command for a timeout -> a safe reaction, once.
- :class:`RateMeter`: the measured real-time factor over a wall-clock window.
- :class:`ControlLoop`: a model simulator advanced in control periods under the plant's
  command policy (lockstep gate or watchdog, brake on a model failure).
- :func:`~omni_vehicle.pacing.realtime.request_fifo_priority`: SCHED_FIFO for a real-time
  node's threads.
"""

from omni_vehicle.pacing.handshake import AnswerSync, LockstepGate, SyncAction
from omni_vehicle.pacing.loop import ControlLoop
from omni_vehicle.pacing.schedule import Due, RateMeter, RealTimeSchedule
from omni_vehicle.pacing.watchdog import CommandWatchdog

__all__ = [
    "AnswerSync",
    "CommandWatchdog",
    "ControlLoop",
    "Due",
    "LockstepGate",
    "RateMeter",
    "RealTimeSchedule",
    "SyncAction",
]
