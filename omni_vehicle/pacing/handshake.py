"""Handshakes between the plant and its controller: lockstep, and sync as fast as possible.

Both match the controller's answer to a control period by its stamp: the controller (a
kinematics node on sim time) stamps its setpoints with the sim time of the period it computed
them for. Times are integer ns of sim time, except the lockstep stall detection (steady time).
"""

from __future__ import annotations

import enum

import numpy as np


class LockstepGate:
    """Lockstep: the plant advances a period only after the controller's answer for it.

    The gate starts open (the first period runs on zero setpoints: a sim-time timer cannot fire
    at t = 0). After each period the plant closes it (:meth:`consumed`); :meth:`offer` opens it
    again with the command stamped with the current sim time, computed for the steering angles
    the plant published then.

    Parameters
    ----------
    stall_ns : int
        Steady time waiting for an answer after which :meth:`stalled` says so, ns (1 s).
    """

    def __init__(self, stall_ns: int = 1_000_000_000):
        self._stall_ns = stall_ns
        self._released = True
        self._pending = None
        self._waiting_since: int | None = None

    @property
    def released(self) -> bool:
        """True while the next period may run (its answer arrived, or it is the first)."""
        return self._released

    @property
    def waiting(self) -> bool:
        """True while the plant waits for the controller's answer."""
        return not self._released

    def offer(self, stamp_ns: int, t_ns: int, command, beta=None, published_beta=None) -> bool:
        """An answer stamped ``stamp_ns`` while the plant stands at ``t_ns``; True if accepted.

        Accepted when it is stamped ``t_ns``, the gate is closed, and ``beta`` (the steering
        angles it was computed for; None = match on the stamp alone) equals
        ``published_beta``: an answer for an older beta is ignored, the controller sends it
        again. The accepted ``command`` is held for :meth:`take`.
        """
        if stamp_ns != t_ns or self._released:
            return False
        if beta is not None and not np.array_equal(beta, published_beta):
            return False
        self._pending = command
        self._released = True
        self._waiting_since = None
        return True

    def take(self):
        """The accepted command to apply as the period starts (None if none), once."""
        command, self._pending = self._pending, None
        return command

    def consumed(self) -> None:
        """A period ran: wait for the answer to the next one."""
        self._released = False

    def rearm(self) -> None:
        """After a reset: drop a held command and wait for an answer to the current state."""
        self._released = False
        self._pending = None

    def stalled(self, now_ns: int) -> bool:
        """Called periodically while waiting: True once ``stall_ns`` of steady time passed.

        The first call while waiting starts the count; an accepted answer clears it.
        """
        if self._released:
            return False
        if self._waiting_since is None:
            self._waiting_since = now_ns
            return False
        return now_ns - self._waiting_since >= self._stall_ns


class SyncAction(enum.Enum):
    """What the plant does with a controller's answer or with the end of a wait for one."""

    NONE = "none"  #: nothing (not an answer to the current period, or not in sync)
    STEP = "step"  #: advance a period now
    START = "start"  #: a controller answers: stop free-running, wait for it (then like NONE)
    START_AND_STEP = "start_and_step"  #: START, and the answer is for now: advance a period
    LOST = "lost"  #: too many missed answers: free-run again


class AnswerSync:
    """As fast as possible without lockstep: step as soon as the controller has answered.

    Free-running, the plant advances one period per executor callback. Once an answer stamped
    within the last two periods arrives, a controller answers every period: the plant steps as
    soon as the answer for the current period arrives, or when the wait for it times out (a
    wall-clock timer of the node); after ``max_missed`` timeouts in a row it free-runs again.

    Parameters
    ----------
    period_ns : int
        One control period of sim time, ns.
    max_missed : int
        Timeouts in a row after which the controller is considered gone (3).
    """

    def __init__(self, period_ns: int, max_missed: int = 3):
        if period_ns <= 0:
            raise ValueError(f"period_ns must be > 0, got {period_ns!r}")
        if max_missed < 1:
            raise ValueError(f"max_missed must be >= 1, got {max_missed!r}")
        self._period_ns = period_ns
        self._max_missed = max_missed
        self._synced = False
        self._missed = 0

    @property
    def synced(self) -> bool:
        """True while a controller answers every period."""
        return self._synced

    @property
    def missed(self) -> int:
        """Timeouts in a row since the last answer for the current period."""
        return self._missed

    def answer(self, stamp_ns: int, t_ns: int) -> SyncAction:
        """A controller's answer stamped ``stamp_ns`` while the plant stands at ``t_ns``."""
        if not t_ns - 2 * self._period_ns <= stamp_ns <= t_ns:
            return SyncAction.NONE  # lagging, or stamped on another clock
        started = not self._synced
        self._synced = True
        if stamp_ns != t_ns:
            return SyncAction.START if started else SyncAction.NONE
        self._missed = 0
        return SyncAction.START_AND_STEP if started else SyncAction.STEP

    def timeout(self) -> SyncAction:
        """The wait for an answer timed out: step on, or after ``max_missed``, free-run."""
        if not self._synced:
            return SyncAction.NONE
        self._missed += 1
        if self._missed >= self._max_missed:
            self._synced = False
            return SyncAction.LOST
        return SyncAction.STEP
