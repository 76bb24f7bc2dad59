"""Sim time at the receipt of a message: the value of the last ``/clock`` received before it.

With ``use_sim_time`` the recorder logs each message at the sim time at which DDS received it:
the value of the last ``/clock`` whose receipt came before the message's. Both receipt times are
DDS receive stamps on one (system) clock, so the result does not depend on when the recorder's
callbacks ran. Messages received before the first ``/clock`` are held and logged at that first
clock: the recording's time starts with its clock. If no ``/clock`` comes (none published), the
holder gives up after ``early_timeout_s`` on the injected monotonic clock, or when
``early_limit`` messages are held, and the caller logs them at its own clock.

ROS-free: receipts and values are integers (ns); the node feeds it and takes the held messages.
"""

from __future__ import annotations

import bisect
import time
from collections.abc import Callable

#: /clock receipts kept to date messages with, s of receipt time.
CLOCK_HISTORY_S = 30.0
#: Most messages held while waiting for the first /clock.
EARLY_LIMIT = 10000
#: s (monotonic) after the first held message before giving up waiting for a /clock.
EARLY_TIMEOUT_S = 1.0


class ReceiptClock:
    """The sim time at each receipt, from the receipts and values of ``/clock``.

    Parameters
    ----------
    history_s : float
        Receipts older than twice this (before the newest) are forgotten, in blocks.
    early_limit : int
        Most messages :meth:`hold` keeps before :meth:`give_up_due` says to stop waiting.
    early_timeout_s : float
        s on ``monotonic`` from the first :meth:`give_up_due` check with messages held until it
        says to stop waiting for a first ``/clock``.
    monotonic : callable
        Injected clock in s (default :func:`time.monotonic`).

    Attributes
    ----------
    known_ns : int
        Every ``/clock`` received before this receipt time (ns) has been added; the caller
        takes the clock queue again (and sets it, :meth:`mark_known`) for later messages.
    gave_up : bool
        True once waiting for a first ``/clock`` has been given up.
    """

    def __init__(self, history_s: float = CLOCK_HISTORY_S, early_limit: int = EARLY_LIMIT,
                 early_timeout_s: float = EARLY_TIMEOUT_S,
                 monotonic: Callable[[], float] = time.monotonic) -> None:
        if not history_s > 0.0:
            raise ValueError(f"history_s must be > 0 s, got {history_s}")
        if early_limit < 1:
            raise ValueError(f"early_limit must be >= 1, got {early_limit}")
        if not early_timeout_s >= 0.0:
            raise ValueError(f"early_timeout_s must be >= 0 s, got {early_timeout_s}")
        self._history_ns = int(history_s * 1e9)
        self._early_limit = early_limit
        self._early_timeout_s = early_timeout_s
        self._monotonic = monotonic
        self._wall: list[int] = []  # receipt times (ns) of /clock, sorted
        self._sim: list[int] = []  # their values (sim time, ns)
        self._early: list = []  # messages held before the first /clock (opaque items)
        self._early_since: float | None = None
        self.known_ns = 0
        self.gave_up = False

    def __len__(self) -> int:
        """Receipts remembered."""
        return len(self._wall)

    @property
    def started(self) -> bool:
        """True once a ``/clock`` has been received."""
        return bool(self._sim)

    def add(self, received_ns: int, sim_ns: int) -> bool:
        """Add one ``/clock`` receipt; True if it is the first (the held messages are due).

        Receipts out of order (several clock publishers) are inserted in receipt order.
        """
        first = not self._sim
        if not self._wall or received_ns >= self._wall[-1]:
            self._wall.append(received_ns)
            self._sim.append(sim_ns)
        else:
            k = bisect.bisect_right(self._wall, received_ns)
            self._wall.insert(k, received_ns)
            self._sim.insert(k, sim_ns)
        horizon = received_ns - self._history_ns
        if self._wall[0] < horizon - self._history_ns:  # forget in blocks, not per message
            k = bisect.bisect_left(self._wall, horizon)
            del self._wall[:k], self._sim[:k]
        return first and bool(self._early)

    def mark_known(self, received_ns: int) -> None:
        """Every ``/clock`` received before ``received_ns`` has been added."""
        self.known_ns = received_ns

    def needs_update(self, received_ns: int) -> bool:
        """True if a ``/clock`` received before ``received_ns`` may not have been added yet."""
        return received_ns > self.known_ns

    def sim_at(self, received_ns: int) -> int | None:
        """Sim time (ns) at receipt time ``received_ns``; None before any ``/clock``.

        A receipt before the first remembered ``/clock`` gets that first clock's value.
        """
        k = bisect.bisect_right(self._wall, received_ns)
        if k > 0:
            return self._sim[k - 1]
        if self._sim:
            return self._sim[0]
        return None

    # ------------------------------------------------------------------ held messages
    @property
    def held(self) -> int:
        """Messages held for the first ``/clock``."""
        return len(self._early)

    def hold(self, item) -> None:
        """Hold ``item`` (a message) until the first ``/clock`` or until giving up."""
        self._early.append(item)

    def take_held(self) -> list:
        """The held messages, in arrival order; none are held afterwards."""
        early, self._early = self._early, []
        return early

    def give_up_due(self) -> bool:
        """True (and :attr:`gave_up` set) when waiting for a first ``/clock`` should stop.

        The first call with messages held starts the timeout.
        """
        if not self._early:
            return False
        now = self._monotonic()
        if self._early_since is None:
            self._early_since = now
        if len(self._early) >= self._early_limit or now - self._early_since > self._early_timeout_s:
            self.gave_up = True
        return self.gave_up
