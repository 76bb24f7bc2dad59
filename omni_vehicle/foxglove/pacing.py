"""Which of the bridge's periodic tasks are due on a tick of its one timer: a ROS-free pacer.

The bridge wakes once per tick (:func:`tick_rate_hz`: the ``/tf`` rate, at least
:data:`MIN_TICK_RATE_HZ` so the subscription queues are taken often enough): it takes the queued
messages every tick and draws ``/tf``, ``/scene`` and reconciles its subscriptions when each is
due (:class:`Every`). One wake-up instead of one per task also hands the SDK the drained
messages and the frames together. The clock is injected (``time.monotonic`` by default), so the
rates are tested without waiting.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

#: Slowest tick, Hz: a 100 Hz topic queues at most 5 messages between ticks, a 1 kHz /clock 50
#: (the bridge's subscription queues hold 100).
MIN_TICK_RATE_HZ = 20.0


def tick_rate_hz(tf_rate_hz: float) -> float:
    """Rate of the bridge's timer: ``tf_rate_hz``, at least :data:`MIN_TICK_RATE_HZ`."""
    return max(float(tf_rate_hz), MIN_TICK_RATE_HZ)


class Every:
    """A task run every ``1 / rate_hz`` seconds on the ticks of a timer at ``tick_hz``.

    :meth:`due` is asked on every tick. A tick up to half a tick period early still counts (timer
    jitter must not skip a period), the schedule advances by whole periods (so the rate is
    ``rate_hz`` on average even when it is not a divisor of ``tick_hz``), and after a stall of
    more than a period it restarts from the present instead of catching up in a burst.

    Parameters
    ----------
    rate_hz : float
        Rate of the task, > 0 (at most ``tick_hz``: faster is run every tick).
    tick_hz : float
        Rate of the ticks, > 0.
    clock : callable, optional
        Monotonic seconds (``time.monotonic`` by default).
    """

    def __init__(self, rate_hz: float, tick_hz: float,
                 clock: Callable[[], float] = time.monotonic):
        for name, value in (("rate_hz", rate_hz), ("tick_hz", tick_hz)):
            if not math.isfinite(value) or value <= 0.0:
                raise ValueError(f"{name} must be > 0, got {value!r}")
        self.period_s = 1.0 / float(rate_hz)
        self._slack_s = 0.5 / float(tick_hz)
        self._clock = clock
        self._next_s = -math.inf

    def due(self) -> bool:
        """Whether the task is due on this tick (then the next one is scheduled)."""
        now = self._clock()
        if now < self._next_s - self._slack_s:
            return False
        self._next_s += self.period_s
        if self._next_s < now - self._slack_s:  # first tick, or behind by a period: no burst
            self._next_s = now + self.period_s
        return True
