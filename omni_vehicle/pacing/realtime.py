"""Real-time scheduling of the calling thread (SCHED_FIFO), as ros2_control's controller_manager
asks for its update thread, so a busy machine cannot delay the periods of a real-time node."""

from __future__ import annotations

import os


def request_fifo_priority(priority: int, logger) -> bool:
    """Ask for SCHED_FIFO at ``priority`` for the calling thread (and the threads it starts).

    Parameters
    ----------
    priority : int
        1..99; 0 (or less) = do not ask.
    logger : logger
        ``info(str)`` / ``warning(str)``: says that it was granted, or why not and how to
        allow it (no CAP_SYS_NICE or rtprio limit: the thread keeps its normal priority).

    Returns
    -------
    bool
        True if granted.
    """
    if priority <= 0 or not hasattr(os, "sched_setscheduler"):
        return False
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (PermissionError, OSError) as exc:
        logger.warning(
            f"could not enable SCHED_FIFO priority {priority} ({exc.strerror}): running at "
            "normal priority, so a busy machine can delay periods (step overruns). Allow "
            "it with an rtprio limit (limits.conf) or CAP_SYS_NICE, or set thread_priority "
            "to 0 to stop asking"
        )
        return False
    logger.info(f"SCHED_FIFO priority {priority}")
    return True
