"""Command watchdog: no valid command for a timeout -> a safe reaction, said once.

The plant brakes its motors when no ``pod_setpoints`` came for ``setpoint_timeout_s`` of sim
time; the kinematics node ramps its twist to zero when ``cmd_vel`` is older than
``cmd_vel_timeout_s``. Both are this class: :meth:`feed` with each valid command,
:meth:`check` every period. Times are integer ns on the caller's clock.
"""

from __future__ import annotations

import math


class CommandWatchdog:
    """Trips once when the last command is older than ``timeout_s``; a new command releases it.

    Parameters
    ----------
    timeout_s : float
        Age beyond which the command is lost, s; 0 disables the watchdog. Settable (a node
        parameter that may change at run time).
    start_ns : int
        Time the age counts from before the first command, ns.

    Notes
    -----
    "Older than" is strict, on integer ns: ``now_ns - last_ns > timeout_s * 1e9``.
    """

    def __init__(self, timeout_s: float, start_ns: int = 0):
        self.timeout_s = timeout_s
        self._last_ns = start_ns
        self._tripped = False

    @property
    def timeout_s(self) -> float:
        """Age beyond which the command is lost, s (0 = never)."""
        return self._timeout_s

    @timeout_s.setter
    def timeout_s(self, value: float) -> None:
        if not math.isfinite(value) or value < 0.0:
            raise ValueError(f"timeout_s must be >= 0, got {value!r}")
        self._timeout_s = value

    @property
    def tripped(self) -> bool:
        """True from the trip (or :meth:`trip`) until the next command."""
        return self._tripped

    @property
    def last_ns(self) -> int:
        """Time of the last command (or of the start, or of the last reset), ns."""
        return self._last_ns

    def age_ns(self, now_ns: int) -> int:
        """Age of the last command at ``now_ns``, ns."""
        return now_ns - self._last_ns

    def expired(self, now_ns: int) -> bool:
        """True if the timeout is enabled and the last command is older than it at ``now_ns``."""
        return self._timeout_s > 0.0 and now_ns - self._last_ns > self._timeout_s * 1e9

    def check(self, now_ns: int) -> bool:
        """True once, on the call that finds the command lost (the caller reacts and says so)."""
        if self._tripped or not self.expired(now_ns):
            return False
        self._tripped = True
        return True

    def feed(self, now_ns: int) -> bool:
        """A valid command at ``now_ns``; True if it releases a tripped watchdog."""
        self._last_ns = now_ns
        return self.release()

    def stamp(self, now_ns: int) -> None:
        """Set the time of the last command without releasing (its time known only later)."""
        self._last_ns = now_ns

    def release(self) -> bool:
        """A command arrived (its time given by :meth:`stamp`); True if it was tripped."""
        was, self._tripped = self._tripped, False
        return was

    def trip(self) -> None:
        """Trip without a timeout (another fault asks for the same safe reaction)."""
        self._tripped = True

    def reset(self, now_ns: int) -> None:
        """Start again at ``now_ns``: untripped, age zero."""
        self._last_ns = now_ns
        self._tripped = False
