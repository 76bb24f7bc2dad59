"""Re-export of the kinematics node's command shaping, which lives in :mod:`omni_vehicle.control`.

The twist limiter has one owner, :mod:`omni_vehicle.control.limiter` (ROS-free), used by the
``kinematics`` node and by the offline closed-loop runner alike; this module keeps the old
import path working.
"""

from omni_vehicle.control.limiter import (  # noqa: F401
    LimitedCommand,
    effective_limits,
    limit_command,
    ramp_twist,
)
