"""Real-time pacing: the control periods due on a wall-clock timer grid, and the measured rate.

A real-time node fires a steady-clock timer every ``wall_period_ns`` (one control period of
simulated time divided by the real-time factor). rcl fires such a timer at whole periods from
its creation, skipping missed ones and never drifting, so the schedule *is* that grid: one
control period is due per grid point passed since the schedule started, counted from the grid,
not from the lateness of the previous call. A call that finds more than one period due came a
whole timer period late (an overrun); a backlog beyond ``max_catch_up_s`` is dropped and counted
as lost time, never silently.
"""

from __future__ import annotations

import dataclasses
import math


@dataclasses.dataclass(frozen=True)
class Due:
    """What one timer call has to do.

    Attributes
    ----------
    periods : int
        Control periods to advance now (0: nothing is due yet).
    behind_ns : int
        How far the simulation was behind the wall clock before any backlog was dropped, ns.
    dropped_ns : int
        Simulated time dropped from the schedule by this call (beyond ``max_catch_up_s``), ns.
    """

    periods: int
    behind_ns: int = 0
    dropped_ns: int = 0


class RealTimeSchedule:
    """Control periods due at a steady time, on the grid of a timer started at ``anchor_ns``.

    Parameters
    ----------
    wall_period_ns : int
        The timer's period in wall time, ns (``period_ns / real_time_factor``, as rclpy
        converts it: ``int(seconds * 1e9)``).
    period_ns : int
        One control period of simulated time, ns.
    max_catch_up_s : float
        Largest backlog caught up in one call, s; at least one period is always done.
    anchor_ns : int
        Steady time at (or just before) the timer's creation: the grid's origin, ns.

    Raises
    ------
    ValueError
        A period that is not a positive integer, or a negative or non-finite catch-up.
    """

    def __init__(self, wall_period_ns: int, period_ns: int, max_catch_up_s: float,
                 anchor_ns: int = 0):
        for name, value in (("wall_period_ns", wall_period_ns), ("period_ns", period_ns)):
            if int(value) != value or value <= 0:
                raise ValueError(f"{name} must be a positive whole number of ns, got {value!r}")
        if not math.isfinite(max_catch_up_s) or max_catch_up_s < 0.0:
            raise ValueError(f"max_catch_up_s must be >= 0, got {max_catch_up_s!r}")
        self._wall_period_ns = int(wall_period_ns)
        self._period_ns = int(period_ns)
        self._max_periods = max(1, int(max_catch_up_s * 1e9) // self._period_ns)
        self._anchor_ns = int(anchor_ns)
        self._wall_ref_ns: int | None = None  # None: started by the first call
        self._sim_ref_ns = 0
        self._overruns = 0
        self._lost_ns = 0

    @property
    def wall_period_ns(self) -> int:
        """The timer's period in wall time, ns."""
        return self._wall_period_ns

    @property
    def overruns(self) -> int:
        """Calls that found more than one period due (they came a whole timer period late)."""
        return self._overruns

    @property
    def lost_ns(self) -> int:
        """Simulated time dropped because the backlog exceeded ``max_catch_up_s``, ns."""
        return self._lost_ns

    def restart(self, now_ns: int, t_ns: int) -> None:
        """Start the schedule at the grid point at or before ``now_ns``, with sim time ``t_ns``.

        Nothing is due until the next grid point. A caller that could not advance for a reason
        that is not lag (a lockstep controller not answering yet) restarts from there.
        """
        grid = (now_ns - self._anchor_ns) // self._wall_period_ns
        self._wall_ref_ns = self._anchor_ns + grid * self._wall_period_ns
        self._sim_ref_ns = t_ns

    def due(self, now_ns: int, t_ns: int) -> Due:
        """The periods due at steady time ``now_ns`` when the simulation stands at ``t_ns``.

        The first call starts the schedule (nothing is due before it). Counts an overrun when
        more than one period is due, and drops (and counts as lost) a backlog beyond
        ``max_catch_up_s``: the schedule moves on by the dropped time.
        """
        if self._wall_ref_ns is None:
            self.restart(now_ns, t_ns)
        due_ns = self._sim_ref_ns + (
            (now_ns - self._wall_ref_ns) // self._wall_period_ns
        ) * self._period_ns
        periods = (due_ns - t_ns) // self._period_ns
        if periods <= 0:
            return Due(0)
        if periods > 1:
            self._overruns += 1
        behind_ns = periods * self._period_ns
        if periods <= self._max_periods:
            return Due(periods, behind_ns)
        dropped = (periods - self._max_periods) * self._period_ns
        self._lost_ns += dropped
        self._sim_ref_ns -= dropped
        return Due(self._max_periods, behind_ns, dropped)


class RateMeter:
    """Simulated seconds per wall second, measured over windows of at least ``window_ns``.

    Parameters
    ----------
    now_ns : int
        Steady time at the start of the first window, ns.
    window_ns : int
        Shortest window, ns (default 0.5 s): a shorter one keeps the last value.
    """

    def __init__(self, now_ns: int, window_ns: int = 500_000_000):
        if window_ns <= 0:
            raise ValueError(f"window_ns must be > 0, got {window_ns!r}")
        self._window_ns = window_ns
        self._start = (now_ns, 0)
        self._value = float("nan")

    def measure(self, now_ns: int, t_ns: int) -> float:
        """The real-time factor at steady time ``now_ns`` and sim time ``t_ns`` (NaN at first)."""
        wall0, sim0 = self._start
        if now_ns - wall0 >= self._window_ns:
            self._value = (t_ns - sim0) / (now_ns - wall0)
            self._start = (now_ns, t_ns)
        return self._value
