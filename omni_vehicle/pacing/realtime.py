"""Real-time scheduling of the calling thread (SCHED_FIFO), as ros2_control's controller_manager
asks for its update thread, so a busy machine cannot delay the periods of a real-time node."""

from __future__ import annotations

import os


def request_fifo_priority(priority: int) -> bool:
    """Ask for SCHED_FIFO at ``priority`` for the calling thread (and the threads it starts).

    Returns
    -------
    bool
        True if granted; False where the platform has no ``sched_setscheduler``.

    Raises
    ------
    OSError
        Refused (no CAP_SYS_NICE or rtprio limit): the caller says so and runs at normal
        priority. ``ValueError`` for a priority outside 1..99.
    """
    if not 1 <= priority <= 99:
        raise ValueError(f"priority must be in 1..99, got {priority!r}")
    if not hasattr(os, "sched_setscheduler"):
        return False
    os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    return True
